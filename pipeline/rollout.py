"""DVC stage: rollout. Makes every rollout (or imported dataset) the experiment's sweep grid needs.

    python pipeline/rollout.py +experiment=quick [hydra overrides...]

The config is resolved here, at the edge; the stage functions take the typed specs.
"""

import sys

from symsweep.stages.rollout import ensure_trajectories
from symsweep.sweep.grid import expand
from symsweep.sweep.systems import resolve_source
from symsweep.util.cli import run


def main(argv: list[str]) -> int:
    sources = {s.path: s for s in (resolve_source(cfg) for cfg in expand(argv))}
    for _, source in sorted(sources.items()):
        made = ensure_trajectories(source)
        print(f"rollout: {made}")
    return 0


if __name__ == "__main__":
    run(main, sys.argv[1:])
