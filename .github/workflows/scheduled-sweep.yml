# Nightly: rerun an experiment's sweep, then compare it with the previous sweep.
# The MLflow store, the cached rollouts and labelled datasets, and the policies are kept between
# runs with actions/cache, so a night with unchanged inputs reuses every finished cell, and a
# retrained policy (a new file under data/policies/) redoes exactly the cells that depend on it.
# `symsweep.compare` exits 1 when a verdict changed, which fails the job and notifies.
name: scheduled-sweep

on:
  schedule:
    - cron: "17 3 * * *"          # 03:17 UTC every night
  workflow_dispatch:
    inputs:
      experiment:
        description: "experiment to rerun (conf/experiment/<name>.yaml)"
        default: uav_wind

jobs:
  sweep:
    runs-on: ubuntu-latest
    timeout-minutes: 120
    env:
      EXPERIMENT: ${{ github.event.inputs.experiment || 'uav_wind' }}
      MLFLOW_TRACKING_URI: sqlite:///mlflow.db
      CI: "true"
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: Restore the store, data and policies of earlier nights
        uses: actions/cache@v4
        with:
          path: |
            mlflow.db
            mlartifacts
            data
          key: symsweep-${{ env.EXPERIMENT }}-${{ github.run_id }}
          restore-keys: symsweep-${{ env.EXPERIMENT }}-
      - name: Install
        run: make install
      - name: Sweep
        run: .venv/bin/python -m symsweep +experiment=${EXPERIMENT} -m
      - name: Compare with the previous sweep
        run: .venv/bin/python -m symsweep.compare ${EXPERIMENT}
      - name: Keep the tables
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: symsweep-${{ env.EXPERIMENT }}
          path: outputs/${{ env.EXPERIMENT }}
