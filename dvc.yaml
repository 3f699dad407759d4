# train_policy -> rollout -> transform -> discriminate -> report, as real DVC stages over the
# Hydra configs. Every stage depends on the whole of src/symsweep: a stage script resolves its
# config through systems.py, which reaches schema, transforms, envs, policies and the stages,
# so a narrower list would miss edits that change the outputs.
#   dvc repro                                   # the quick experiment
#   dvc exp run -S 'overrides=data.n_traj=2000'  # an experiment with a changed parameter
#   dvc exp run -S experiment=uav_wind -S 'policies=[uav_rl]'
vars:
  - params.yaml

stages:
  # One stage per training recipe the experiment needs (params.yaml: policies).
  train_policy:
    foreach: ${policies}
    do:
      cmd: python pipeline/train_policy.py +train=${item}
      deps:
        - pipeline/train_policy.py
        - src/symsweep
        - conf/train/${item}.yaml
      outs:
        - data/policies/${item}.zip
        - data/policies/${item}.vecnormalize.pkl
        - data/policies/${item}.json:
            cache: false

  rollout:
    cmd: python pipeline/rollout.py +experiment=${experiment} ${overrides}
    deps:
      - pipeline/rollout.py
      - data/policies
      - src/symsweep
      - conf/env
      - conf/policy
    params:
      - experiment
      - overrides
      - conf/experiment/${experiment}.yaml:
    outs:
      - data/rollouts:
          persist: true

  transform:
    cmd: python pipeline/transform.py +experiment=${experiment} ${overrides}
    deps:
      - pipeline/transform.py
      - data/rollouts
      - src/symsweep
      - conf/transform
    params:
      - experiment
      - overrides
      - conf/experiment/${experiment}.yaml:
    outs:
      - data/labelled:
          persist: true

  discriminate:
    cmd: python pipeline/discriminate.py +experiment=${experiment} ${overrides} report.on_multirun_end=false
    deps:
      - pipeline/discriminate.py
      - data/labelled
      - src/symsweep
      - conf/discriminator
    params:
      - experiment
      - overrides
      - conf/experiment/${experiment}.yaml:
      - conf/config.yaml:
          - verdict
          - control
          - trees
          - sensitivity
    outs:
      - outputs/${experiment}/sweep.json:
          cache: false

  report:
    cmd: python pipeline/report.py ${experiment}
    deps:
      - pipeline/report.py
      - src/symsweep
      - outputs/${experiment}/sweep.json
    outs:
      - outputs/${experiment}/table.md:
          cache: false
      - outputs/${experiment}/table.csv:
          cache: false
      - outputs/${experiment}/table.tex:
          cache: false
      - outputs/${experiment}/table.png:
          cache: false
      - outputs/${experiment}/groups.md:
          cache: false
      - outputs/${experiment}/groups.csv:
          cache: false
