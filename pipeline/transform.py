"""DVC stage: transform. Makes every labelled dataset of the experiment's sweep grid.

    python pipeline/transform.py +experiment=quick [hydra overrides...]

The rollouts come from the rollout stage (this stage's DVC dependency); a missing one is made.
"""

import sys

from symsweep.stages.rollout import ensure_trajectories
from symsweep.stages.transform import ensure_labelled
from symsweep.sweep.grid import expand
from symsweep.sweep.systems import resolve_cell
from symsweep.util.cli import run


def main(argv: list[str]) -> int:
    for cfg in expand(argv):
        spec = resolve_cell(cfg)
        source = spec.source
        rollout_file = ensure_trajectories(source)
        print(f"labelled: {ensure_labelled(spec.labels, rollout_file, source.key)}")
    return 0


if __name__ == "__main__":
    run(main, sys.argv[1:])
