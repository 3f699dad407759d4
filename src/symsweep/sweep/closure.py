"""Closure checks: the jobs that test what a sweep's groups predict but no cell ran.

Run by the closure sweeper (``hydra_plugins.symsweep_closure_sweeper``) after the sweep's own
jobs, with ``report.closure=true``. Each predicted element becomes a job with the overrides
of a finished job of the same env and policy, its transform replaced by
``transform=custom transform.spec=<element>``, so it runs on the same data and settings.
The search runs the same round in its own process (:func:`symsweep.search.certify.certify`).

A group of more than :data:`MAX_CLOSURE` elements is not closed: two certified mirror lines
half a degree apart generate D360, whose 719 other elements would each be a cell. No group a
candidate list names is that large (D8, the largest, has 16), so such a group is a finding to
read (``groups.md`` names it), not a list to run.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

from hydra.core.utils import JobReturn
from omegaconf import DictConfig

from symsweep.stages.group_summary import closure_cells, frames_of, group_axis
from symsweep.stages.report import collate_runs
from symsweep.sweep.callbacks import sweep_info
from symsweep.sweep.systems import mode_of
from symsweep.tracking.runs import Tracker

log = logging.getLogger(__name__)

#: The most predicted elements one (env, policy, mode)'s closure round runs: D8's order.
MAX_CLOSURE = 16


def _key(override: str) -> str:
    return override.split("=", 1)[0].lstrip("+~")


def closure_batch(config: DictConfig, finished: Sequence[JobReturn]) -> list[list[str]]:
    """The override lists of the closure jobs (empty if the groups predict nothing new)."""
    info = sweep_info(config.hydra.sweep.dir)
    if not info:
        return []
    predicted = predicted_cells(Tracker(info["tracking_uri"]), info["parent_run_id"])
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


def predicted_cells(tracker: Tracker, parent_id: str) -> list[tuple[str, str, str, str]]:
    """The (env, policy, mode, element) cells the groups of ``parent_id``'s cells predict and
    none of them ran, about the parent's group axis; none for a (env, policy, mode) whose
    generated group has more than :data:`MAX_CLOSURE` elements (logged)."""
    parent, children = tracker.client.get_run(parent_id), tracker.children(parent_id)
    margin = float(children[0].data.params.get("verdict.margin", 0.05)) if children else 0.05
    about = group_axis(parent)
    cells = closure_cells(collate_runs(children, about=about), frames_of(children), margin, about)
    groups: dict[tuple[str, str, str], list[tuple[str, str, str, str]]] = {}
    for cell in cells:
        groups.setdefault(cell[:3], []).append(cell)
    out = []
    for (env, policy, mode), predicted in groups.items():
        if len(predicted) > MAX_CLOSURE:
            log.warning("closure: %s/%s (%s): the certified cells generate %d untested elements, more than the "
                        "%d a closure round runs; groups.md names the group, and no closure cell runs for it",
                        env, policy, mode, len(predicted), MAX_CLOSURE)
            continue
        out += predicted
    return out
