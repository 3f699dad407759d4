"""The Hydra callback that brackets a multirun: set up before the jobs, report after them.

Before any job starts it validates every cell of the grid (a bad transform or schema fails
here, before any work), trains any policy the grid names by recipe whose file is missing, creates the MLflow experiment once (parallel jobs racing to create
it, or to migrate the sqlite schema, is a known MLflow failure), and opens the sweep's parent
run. After the last job it closes the parent, collates the report, and fails the command if
any cell failed, so a scheduled job notices.

Hydra turns any ``Exception`` raised by a callback into a warning and carries on, so a
callback that must stop the command prints its reason and raises ``SystemExit`` instead.
"""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path
from typing import Any

from hydra import compose
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from symsweep.data.store import atomic_path
from symsweep.stages.report import failed_cells, write_report
from symsweep.sweep.grid import job_overrides
from symsweep.sweep.systems import validate
from symsweep.tracking.runs import Tracker, tracking_uri
from symsweep.train import ensure_policies
from symsweep.util.errors import SymsweepError
from symsweep.util.seeding import content_hash

log = logging.getLogger(__name__)

SWEEP_FILE = ".symsweep_sweep.json"


def sweep_info(sweep_dir: str | Path) -> dict[str, Any]:
    """The experiment and parent run ids the callback recorded for the jobs of this sweep."""
    path = Path(sweep_dir) / SWEEP_FILE
    return json.loads(path.read_text()) if path.exists() else {}


class SweepCallback(Callback):
    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        try:
            self._start(config)
        except SymsweepError as e:
            _stop(f"error: {e}", 2)
        except Exception as e:  # e.g. a config group option that does not exist
            _stop(f"error: the sweep cannot start: {type(e).__name__}: {e}", 2)

    def _start(self, config: DictConfig) -> None:
        params = OmegaConf.to_container(config.hydra.sweeper.params, resolve=True) if config.hydra.sweeper.get("params") else {}
        jobs = job_overrides(params, list(config.hydra.overrides.task))
        controls, cfgs = False, []
        for overrides in jobs:
            cfg = compose("config", overrides=overrides)
            try:
                _, transform = validate(cfg)
            except SymsweepError as e:
                raise SymsweepError(f"cell [{' '.join(overrides)}]: {e}") from None
            controls |= transform.is_identity  # identity itself, or a scan's zero (rot0, shift0)
            cfgs.append(cfg)
        if not controls:
            raise SymsweepError(
                "this sweep has no identity control; add identity to the transform sweep (or 0 to a "
                "scan's range) (the control is what shows the discriminator cannot win on chance alone)"
            )
        ensure_policies(cfgs)  # before the jobs, so parallel jobs never race to train one
        tracker = Tracker(tracking_uri(config.mlflow.tracking_uri))
        experiment_id = tracker.ensure_experiment(config.experiment_name, Path(config.mlflow.artifact_root))
        sweep_key = content_hash({"experiment": config.experiment_name, "params": params,
                                  "overrides": sorted(config.hydra.overrides.task)})
        parent = tracker.open_parent(
            experiment_id, sweep_key, f"sweep {config.experiment_name}",
            {"experiment": config.experiment_name, "overrides": " ".join(config.hydra.overrides.task),
             "n_cells": len(jobs), **{f"sweep.{k}": v for k, v in params.items()}},
            command=" ".join(["python -m symsweep", *sys.argv[1:]]),
        )
        sweep_dir = Path(config.hydra.sweep.dir)
        sweep_dir.mkdir(parents=True, exist_ok=True)
        info = {"experiment_id": experiment_id, "parent_run_id": parent, "tracking_uri": tracker.uri, "n_cells": len(jobs)}
        (sweep_dir / SWEEP_FILE).write_text(json.dumps(info))
        log.info("sweep %s: %d cells, MLflow experiment %r, parent run %s", config.experiment_name, len(jobs), config.experiment_name, parent)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        info = sweep_info(config.hydra.sweep.dir)
        if not info:
            return
        tracker = Tracker(info["tracking_uri"])
        failed = failed_cells(tracker, info["parent_run_id"])
        tracker.close_parent(info["parent_run_id"], failed=bool(failed))
        out = Path(config.paths.outputs) / config.experiment_name
        with atomic_path(out / "sweep.json") as tmp:
            tmp.write_text(json.dumps({**info, "experiment": config.experiment_name, "failed": failed}, indent=2))
        if config.report.on_multirun_end:
            write_report(tracker, config.experiment_name, Path(config.paths.outputs), info["parent_run_id"])
        if failed:
            _stop(f"error: {len(failed)} cell(s) failed: " + "; ".join(failed) + ". See their runs in MLflow.", 1)


def _stop(message: str, code: int) -> None:
    print(message, file=sys.stderr, flush=True)
    raise SystemExit(code)
