"""DVC stage: train_policy. The same entry point as ``python -m symsweep.train``.

    python pipeline/train_policy.py +train=uav_rl [hydra overrides...]
"""

import sys

from symsweep.cli import run
from symsweep.train import main

if __name__ == "__main__":
    run(main, sys.argv[1:])
