"""``python -m symsweep.train +train=<recipe> [overrides]``: train a policy (see stages/train_policy)."""

import sys

from symsweep.cli import run
from symsweep.stages.train_policy import main

if __name__ == "__main__":
    run(main, sys.argv[1:])
