"""DVC stage: transform. A thin wrapper; the work is in symsweep.stages.transform.

    python pipeline/transform.py +experiment=quick [hydra overrides...]
"""

import sys

from symsweep.cli import run
from symsweep.stages.transform import main

if __name__ == "__main__":
    run(main, sys.argv[1:])
