"""Certify what the search proposed: each element a cell, on trajectories the search never saw.

What an optimiser found is a hypothesis. Each proposed element becomes an ordinary sweep cell
(``transform.spec`` set to its name, ``mirror30``, ``rot90``), so it is rolled out, labelled,
discriminated and decided by the full verdict rule (both discriminators, the initial-state
control, the planted control), on the experiment's own rollout (``data.n_traj`` at
``seed``), while the search read a rollout of its own (``search.n_traj`` at a seed derived
from ``seed`` under the name "search": an independent random stream); on a recorded dataset,
the cells read its certificate part and the search its search part (:mod:`symsweep.search.split`).
All cells run under one MLflow parent, as a sweep's do, so the report's Holm correction covers
every element proposed together with the identity control and the families tested whole, and
``groups.md``, the closure check and the tables come out exactly as for a sweep.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from symsweep.search.split import certificate_config
from symsweep.stages.report import failed_cells, write_report
from symsweep.stages.spec import CellSpec
from symsweep.sweep.cell import CellSummary, Where, run_cell
from symsweep.sweep.systems import resolve_cell
from symsweep.tracking.results import Row
from symsweep.tracking.runs import CellRun, Tracker, tracking_uri
from symsweep.train import ensure_policies
from symsweep.util.errors import SymsweepError
from symsweep.util.seeding import content_hash

log = logging.getLogger(__name__)


def cell_config(cfg: DictConfig, spec: str) -> DictConfig:
    """``cfg`` with the transform set to ``spec``, as ``transform=custom transform.spec=<spec>``
    would compose it: the cell's key is then the one a sweep of that transform computes, and a
    cell already run by a sweep (or an earlier search) is reused, not retrained."""
    cell = OmegaConf.create(OmegaConf.to_container(cfg, resolve=False))
    cell.transform = OmegaConf.create({"spec": spec})
    return cell


def certify(cfg: DictConfig, transforms: list[str], params: dict, files: list[Path]) -> tuple[str, list[Row]]:
    """Run ``transforms`` as cells of one parent run and write the sweep's report for them.

    Every cell is resolved (validated) before any runs. Returns the parent run's id and the
    report's rows (Holm-corrected over all of them). ``files`` (the search's own table and
    plot) are logged on the parent. On a recorded dataset the cells read its certificate part."""
    cfg = certificate_config(cfg)
    cfgs = [cell_config(cfg, t) for t in transforms]
    specs: list[CellSpec] = []
    for t, c in zip(transforms, cfgs, strict=True):
        try:
            specs.append(resolve_cell(c))
        except SymsweepError as e:
            raise SymsweepError(f"search: proposed cell {t!r}: {e}") from None
    ensure_policies(cfgs)
    tracker = Tracker(tracking_uri(cfg.mlflow.tracking_uri))
    experiment_id = tracker.ensure_experiment(cfg.experiment_name, Path(cfg.mlflow.artifact_root))
    key = content_hash({"experiment": cfg.experiment_name, "search": params, "transforms": transforms})
    parent = tracker.open_parent(experiment_id, key, f"search {cfg.experiment_name}",
                                 {"experiment": cfg.experiment_name, "n_cells": len(transforms),
                                  "transforms": ",".join(transforms), **params},
                                 command=" ".join(["python -m symsweep.search", *sys.argv[1:]]))
    where = Where(tracker, experiment_id, parent, len(transforms))
    summaries: list[CellSummary] = []
    for spec in specs:
        try:
            summaries += run_cell(spec, where)
        except SymsweepError as e:  # recorded by the cell's run; the others carry on, as in a sweep
            log.error("%s: %s", spec.transform, e)
    failed = failed_cells(tracker, parent)
    tracker.close_parent(parent, failed=bool(failed))
    rows = write_report(tracker, cfg.experiment_name, Path(cfg.paths.outputs), parent)
    run = CellRun(tracker, parent)
    for f in files:
        run.artifact(f)
    if failed:
        raise SymsweepError(f"search: {len(failed)} cell(s) failed: {'; '.join(failed)}; see their runs in MLflow")
    return parent, rows
