"""Run symsweep's real command lines in a scratch directory, and read the tables they write.

Every end-to-end test runs the actual CLI in a subprocess, with its own working directory, so
each gets a fresh ``mlflow.db``, ``data/`` and ``outputs/`` and nothing leaks between them.
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]  # the repository

#: For sweeps whose test is about plumbing (tracking, resuming, launchers, re-runs, reports), at
#: sizes far too small to decide a symmetric cell: the single split and one size, so that a
#: tiny identity cell is not cross-fitted (data.folds: auto) or rolled out again at 2n and 4n
#: (the experiments' data.max_traj: auto). Both are tested where they are the subject:
#: tests/test_crossfit.py, tests/test_looks.py, tests/test_calibration.py.
ONE_SPLIT = ["data.folds=1", "data.max_traj=null"]


def run_cli(args: list[str], cwd: Path, timeout: int = 600, env: dict[str, str] | None = None
            ) -> subprocess.CompletedProcess:
    """``python <args>`` in ``cwd``, with ``env`` added to this process's environment."""
    env = {**os.environ, "HYDRA_FULL_ERROR": "0", "CI": "true", **(env or {})}
    env.pop("MLFLOW_TRACKING_URI", None)
    return subprocess.run(
        [sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout
    )


def read_table(path: Path) -> dict[tuple[str, str, str], dict[str, str]]:
    with open(path) as fh:
        return {(r["env"], r["policy"], r["transform"]): r for r in csv.DictReader(fh)}
