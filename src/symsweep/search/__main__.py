"""``python -m symsweep.search +experiment=<name>``: search the frame's isometries, then certify.

    python -m symsweep.search +experiment=search_billiard_turned
    python -m symsweep.search +experiment=search_billiard_turned search.certify=false   # the search alone

The primary config ``conf/search.yaml`` is ``conf/config.yaml`` plus a ``search`` node, so any
experiment that names a system for a sweep names it for a search too; the search's own
settings (families, grid, starts, sizes) are that node. A single job, not a multirun: the
search decides which cells exist, so they cannot be a grid Hydra expands beforehand.
"""

from __future__ import annotations

import logging
import sys

import hydra
from omegaconf import DictConfig

from symsweep.search.run import search
from symsweep.sweep.grid import config_dir
from symsweep.util.errors import SymsweepError

log = logging.getLogger("symsweep")


@hydra.main(version_base="1.3", config_path=str(config_dir()), config_name="search")
def app(cfg: DictConfig) -> None:
    try:
        outcome = search(cfg)
    except SymsweepError as e:
        log.error("%s", e)
        sys.exit(2)
    # report.closure=true: the elements the certified groups predicted ran after the proposals
    closure = list(dict.fromkeys(r.transform for r in outcome.rows or []
                                 if r.transform not in outcome.transforms and "@" not in r.transform))
    print(f"[symsweep.search] certified as cells: {', '.join(outcome.transforms)}"
          + (f"; closure cells: {', '.join(closure)}" if closure else "")
          + (f" (MLflow parent run {outcome.parent_id})" if outcome.parent_id else ""), flush=True)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
