"""A sweeper that, after Hydra's basic sweep, launches the cells the found groups predict.

A group predicts more than it was told: if c4 and reflect_x are symmetric, so are rot270 and
both diagonal mirrors. With ``report.closure=true`` this sweeper collates the finished sweep,
asks :func:`symsweep.sweep.closure.closure_batch` for the predicted elements no cell ran, and
launches them as one more batch **through the configured launcher** (joblib, submitit), under
the same MLflow parent, so the report's table and ``groups.md`` include them. One round is
enough: every predicted element already lies in the group, so a symmetric one cannot grow it
and an asymmetric one is a contradiction the report flags.

Subclassing :class:`BasicSweeper` keeps every behaviour of a plain sweep (``range()``,
``max_batch_size``, the order of jobs) when closure is off. symsweep is imported lazily:
Hydra imports every plugin module at start-up, and a plain ``--help`` must stay quick.
"""

from __future__ import annotations

import logging
from typing import Any

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from omegaconf import OmegaConf

log = logging.getLogger(__name__)


class ClosureSweeper(BasicSweeper):
    def sweep(self, arguments: list[str]) -> Any:
        returns = super().sweep(arguments)
        if not OmegaConf.select(self.config, "report.closure", default=False):
            return returns
        from symsweep.sweep.closure import closure_batch

        batch = closure_batch(self.config, [r for batch in returns for r in batch])
        if not batch:
            log.info("closure: the groups predict no element that was not run")
            return returns
        log.info("closure: running %d predicted element(s): %s", len(batch),
                 ", ".join(next(o for o in b if o.startswith("transform.spec=")).split("=", 1)[1] for b in batch))
        self.validate_batch_is_legal(batch)
        results = self.launcher.launch(batch, initial_job_idx=sum(len(b) for b in returns))
        for r in results:
            _ = r.return_value  # a job that raised fails the sweep, as in the basic sweep
        returns.append(results)
        return returns
