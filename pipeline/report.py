"""DVC stage: report. Collates the latest sweep of an experiment from MLflow into tables.

    python pipeline/report.py quick
"""

import sys

from symsweep.report import main
from symsweep.util.cli import run

if __name__ == "__main__":
    run(main, sys.argv[1:])
