"""Closure checks: the jobs that test what a sweep's groups predict but no cell ran.

Run by the closure sweeper (``hydra_plugins.symsweep_closure_sweeper``) after the sweep's own
jobs, with ``report.closure=true``. Each predicted element becomes a job with the overrides
of a finished job of the same env and policy, its transform replaced by
``transform=custom transform.spec=<element>``, so it runs on the same data and settings.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

from hydra.core.utils import JobReturn
from omegaconf import DictConfig

from symsweep.stages.group_summary import closure_cells, frames_of
from symsweep.stages.report import collate_runs
from symsweep.sweep.callbacks import sweep_info
from symsweep.sweep.systems import mode_of
from symsweep.tracking.runs import Tracker

log = logging.getLogger(__name__)


def _key(override: str) -> str:
    return override.split("=", 1)[0].lstrip("+~")


def closure_batch(config: DictConfig, finished: Sequence[JobReturn]) -> list[list[str]]:
    """The override lists of the closure jobs (empty if the groups predict nothing new)."""
    info = sweep_info(config.hydra.sweep.dir)
    if not info:
        return []
    children = Tracker(info["tracking_uri"]).children(info["parent_run_id"])
    margin = float(children[0].data.params.get("verdict.margin", 0.05)) if children else 0.05
    predicted = closure_cells(collate_runs(children), frames_of(children), margin)
    templates: dict[tuple[str, str, str], list[str]] = {}
    for job in finished:
        cell = (str(job.cfg.env.name), str(job.cfg.policy.name), mode_of(job.cfg))
        templates.setdefault(cell, [o for o in job.overrides if not (_key(o) == "transform" or _key(o).startswith("transform."))])
    batch = []
    for env, policy, mode, spec in predicted:
        base = templates.get((env, policy, mode))
        if base is None:
            log.warning("closure: no finished %s job of %s/%s to copy settings from; %s not run", mode, env, policy, spec)
            continue
        batch.append([*base, "transform=custom", f"transform.spec={spec}"])
    return batch
