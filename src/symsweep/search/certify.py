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
``groups.md`` and the tables come out exactly as for a sweep. With ``report.closure=true`` the
elements the certified groups predict and no cell ran (say, the turns two certified mirror
lines generate where the search ran only the mirror family) are run as one more round of cells
under the same parent, as a sweep's closure round (:mod:`symsweep.sweep.closure`) runs them,
and the report then covers them too.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from symsweep.search.split import certificate_config
from symsweep.stages.report import failed_cells, write_report
from symsweep.stages.spec import CellSpec
from symsweep.sweep.cell import Where, run_cell
from symsweep.sweep.closure import predicted_cells
from symsweep.sweep.systems import mode_of, resolve_cell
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
    specs = resolve_cells(cfg, transforms, "proposed")
    tracker = Tracker(tracking_uri(cfg.mlflow.tracking_uri))
    experiment_id = tracker.ensure_experiment(cfg.experiment_name, Path(cfg.mlflow.artifact_root))
    key = content_hash({"experiment": cfg.experiment_name, "search": params, "transforms": transforms})
    parent = tracker.open_parent(experiment_id, key, f"search {cfg.experiment_name}",
                                 {"experiment": cfg.experiment_name, "n_cells": len(transforms),
                                  "transforms": ",".join(transforms), **params},
                                 command=" ".join(["python -m symsweep.search", *sys.argv[1:]]))
    run_cells(specs, Where(tracker, experiment_id, parent, len(transforms)))
    if bool(cfg.report.closure):
        mode = mode_of(cfg)
        closure = list(dict.fromkeys(name for _, _, m, name in predicted_cells(tracker, parent)
                                     if m == mode and name not in transforms))
        if closure:
            log.info("closure: %d element(s) the certified groups predict and no cell ran: %s",
                     len(closure), ", ".join(closure))
            run_cells(resolve_cells(cfg, closure, "closure"),
                      Where(tracker, experiment_id, parent, len(transforms) + len(closure)))
    failed = failed_cells(tracker, parent)
    tracker.close_parent(parent, failed=bool(failed))
    rows = write_report(tracker, cfg.experiment_name, Path(cfg.paths.outputs), parent)
    run = CellRun(tracker, parent)
    for f in files:
        run.artifact(f)
    if failed:
        raise SymsweepError(f"search: {len(failed)} cell(s) failed: {'; '.join(failed)}; see their runs in MLflow")
    return parent, rows


def resolve_cells(cfg: DictConfig, transforms: list[str], what: str) -> list[CellSpec]:
    """Each transform's cell, resolved (validated) before any runs; a bad one names itself."""
    cfgs = [cell_config(cfg, t) for t in transforms]
    specs: list[CellSpec] = []
    for t, c in zip(transforms, cfgs, strict=True):
        try:
            specs.append(resolve_cell(c))
        except SymsweepError as e:
            raise SymsweepError(f"search: {what} cell {t!r}: {e}") from None
    ensure_policies(cfgs)
    return specs


def run_cells(specs: list[CellSpec], where: Where) -> None:
    """Run each cell under ``where``'s parent; a failed cell is recorded by its own run and
    the others carry on, as in a sweep."""
    for spec in specs:
        try:
            run_cell(spec, where)
        except SymsweepError as e:
            log.error("%s: %s", spec.transform, e)
