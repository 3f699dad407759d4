"""``python -m symsweep``: the Hydra entry point, the edge where a job's config becomes a cell.

    python -m symsweep +experiment=quick -m        # the quick billiard sweep
    python -m symsweep transform=c4 env=billiard   # one cell
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from symsweep.sweep.callbacks import sweep_info
from symsweep.sweep.cell import Where, run_cell
from symsweep.sweep.grid import config_dir
from symsweep.sweep.systems import cell_key, cell_name, pool_key, resolve_cell
from symsweep.tracking.runs import PARENT_TAG, Tracker, cell_tags, tracking_uri
from symsweep.util.errors import SymsweepError

log = logging.getLogger("symsweep")


@hydra.main(version_base="1.3", config_path=str(config_dir()), config_name="config")
def app(cfg: DictConfig) -> dict:
    hc = HydraConfig.get()
    multirun = hc.mode == RunMode.MULTIRUN
    try:
        # The cell is resolved (and so checked) before MLflow is touched: a bad transform, schema
        # or device fails here without creating a tracking store or an experiment for it.
        spec = resolve_cell(cfg)
        info = sweep_info(hc.sweep.dir) if multirun else {}
        if info:
            where = Where(Tracker(info["tracking_uri"]), info["experiment_id"], info["parent_run_id"],
                          int(info.get("n_cells", 1)))
        else:
            tracker = Tracker(tracking_uri(cfg.mlflow.tracking_uri))
            where = Where(tracker, tracker.ensure_experiment(cfg.experiment_name, Path(cfg.mlflow.artifact_root)), None)
        summaries = run_cell(spec, where)
        for s in summaries:
            acc = f"{100 * s.accuracy:.1f}%" if s.accuracy is not None else "n/a"
            print(f"[symsweep] {s.name}: {s.verdict} ({acc}, {s.status})", flush=True)
        return {"status": "ok", "cells": [s.__dict__ for s in summaries]}
    except Exception as e:
        known = isinstance(e, SymsweepError)
        if known:
            log.error("%s: %s", cell_name(cfg), e)
        else:
            log.exception("%s failed", cell_name(cfg))
        if not multirun:
            if known:
                sys.exit(2)
            raise
        # In a multirun the other cells carry on; the callback fails the sweep at the end.
        _record_failure(cfg, e)
        return {"status": "failed", "error": str(e)}


def _record_failure(cfg: DictConfig, error: Exception) -> None:
    """Make sure a failure before the cell's run existed still shows up in MLflow."""
    info = sweep_info(HydraConfig.get().sweep.dir)
    if not info:
        return
    tracker = Tracker(info["tracking_uri"])
    key = cell_key(cfg)
    runs = [r for r in tracker.find_cell(info["experiment_id"], key)
            if r.data.tags.get(PARENT_TAG) == info["parent_run_id"]]
    if any(r.info.status == "FAILED" for r in runs):
        return  # the cell's own run already says why
    tags = cell_tags(str(cfg.env.name), str(cfg.policy.name), str(cfg.transform.spec), int(cfg.seed), key, pool_key(cfg))
    tracker.record_failure(info["experiment_id"], info["parent_run_id"], cell_name(cfg), tags, error)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
