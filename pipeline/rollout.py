"""DVC stage: rollout. A thin wrapper; the work is in symsweep.stages.rollout.

    python pipeline/rollout.py +experiment=quick [hydra overrides...]
"""

import sys

from symsweep.cli import run
from symsweep.stages.rollout import main

if __name__ == "__main__":
    run(main, sys.argv[1:])
