"""DVC stage: train_policy. A thin wrapper; the work is in symsweep.stages.train_policy.

    python pipeline/train_policy.py +train=uav_rl [hydra overrides...]
"""

import sys

from symsweep.cli import run
from symsweep.stages.train_policy import main

if __name__ == "__main__":
    run(main, sys.argv[1:])
