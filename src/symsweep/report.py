"""``python -m symsweep.report <experiment>``: rebuild a sweep's tables from MLflow on demand."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from symsweep.stages.report import write_report
from symsweep.tracking.runs import Tracker, tracking_uri
from symsweep.util.cli import run


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m symsweep.report", description="Collate a sweep's MLflow runs into tables.")
    ap.add_argument("experiment", help="the experiment name, e.g. quick")
    ap.add_argument("--run", help="parent run id of the sweep (default: the latest sweep)")
    ap.add_argument("--tracking-uri", default=os.environ.get("MLFLOW_TRACKING_URI", "sqlite:///mlflow.db"))
    ap.add_argument("--outputs", default="outputs")
    args = ap.parse_args(argv)
    write_report(Tracker(tracking_uri(args.tracking_uri)), args.experiment, Path(args.outputs), args.run)
    return 0


if __name__ == "__main__":
    run(main, sys.argv[1:])
