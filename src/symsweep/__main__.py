"""``python -m symsweep``: the Hydra entry point. Thin: it only wires config to a cell.

    python -m symsweep +experiment=quick -m        # the quick billiard sweep
    python -m symsweep transform=c4 env=billiard   # one cell
"""

from __future__ import annotations

import logging
import sys

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from symsweep.sweep import config_dir

log = logging.getLogger("symsweep")


@hydra.main(version_base="1.3", config_path=str(config_dir()), config_name="config")
def app(cfg: DictConfig) -> dict:
    from pathlib import Path

    from symsweep.callbacks import sweep_info
    from symsweep.cell import cell_name, run_cell
    from symsweep.errors import SymsweepError
    from symsweep.tracking import Tracker, tracking_uri

    hc = HydraConfig.get()
    multirun = hc.mode == RunMode.MULTIRUN
    try:
        info = sweep_info(hc.sweep.dir) if multirun else {}
        if info:
            experiment_id, parent = info["experiment_id"], info["parent_run_id"]
        else:
            tracker = Tracker(tracking_uri(cfg.mlflow.tracking_uri))
            experiment_id = tracker.ensure_experiment(cfg.experiment_name, Path(cfg.mlflow.artifact_root))
            parent = None
        summaries = run_cell(cfg, experiment_id, parent)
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
    from symsweep.callbacks import sweep_info
    from symsweep.cell import cell_key, cell_name, cell_tags
    from symsweep.tracking import PARENT_TAG, Tracker

    info = sweep_info(HydraConfig.get().sweep.dir)
    if not info:
        return
    tracker = Tracker(info["tracking_uri"])
    key = cell_key(cfg)
    runs = [r for r in tracker.find_cell(info["experiment_id"], key)
            if r.data.tags.get(PARENT_TAG) == info["parent_run_id"]]
    if any(r.info.status == "FAILED" for r in runs):
        return  # the cell's own run already says why
    tracker.record_failure(info["experiment_id"], info["parent_run_id"], cell_name(cfg), cell_tags(cfg, key), error)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
