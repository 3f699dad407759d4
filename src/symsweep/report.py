"""``python -m symsweep.report <experiment>``: rebuild a sweep's tables from MLflow on demand."""

import sys

from symsweep.cli import run
from symsweep.stages.report import main

if __name__ == "__main__":
    run(main, sys.argv[1:])
