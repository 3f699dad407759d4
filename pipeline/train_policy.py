"""DVC stage: train_policy. The same entry point as ``python -m symsweep.train``.

    python pipeline/train_policy.py +train=uav_rl [hydra overrides...]
"""

import sys

from symsweep.train import main
from symsweep.util.cli import run

if __name__ == "__main__":
    run(main, sys.argv[1:])
