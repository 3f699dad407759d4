"""A symsweep sweep in a subprocess, from its own directory, timed to its own exit.

The sweep benchmarks (``sweep.py``, ``modes.py``) run two sides at the same time, one core
each, so that a shared machine's load falls on both alike: so the sweep side is a subprocess,
watched by a thread that stamps its exit, while the caller runs the other side.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import threading
import time
from pathlib import Path


class TimedSweep:
    """``python -m symsweep <overrides> -m`` in ``workdir`` with its own MLflow sqlite store.

    ``src`` goes first on PYTHONPATH (the working tree's code, or an older commit's checkout);
    ``env`` adds variables to the subprocess's environment.
    """

    def __init__(self, workdir: Path, src: Path, overrides: list[str], log: str = "sweep.log",
                 env: dict[str, str] | None = None) -> None:
        self.workdir = workdir
        workdir.mkdir(parents=True, exist_ok=True)
        environ = {**os.environ, "PYTHONPATH": os.pathsep.join([str(src), os.environ.get("PYTHONPATH", "")]),
                   **(env or {})}
        environ.pop("MLFLOW_TRACKING_URI", None)
        cmd = [sys.executable, "-m", "symsweep", *overrides, f"mlflow.tracking_uri=sqlite:///{workdir / 'mlflow.db'}",
               "-m"]
        self.command = " ".join(cmd[1:])
        self.log = open(workdir / log, "w")  # noqa: SIM115 (closed in wait)
        self.t0 = time.perf_counter()
        self.proc = subprocess.Popen(cmd, cwd=workdir, env=environ, stdout=self.log, stderr=subprocess.STDOUT)
        self.seconds = math.nan
        self.watcher = threading.Thread(target=self._watch)
        self.watcher.start()

    def _watch(self) -> None:
        self.proc.wait()
        self.seconds = time.perf_counter() - self.t0

    def wait(self) -> float:
        """The sweep's wall time in seconds, once it has exited; a failed sweep stops the benchmark."""
        self.watcher.join()
        self.log.close()
        if self.proc.returncode != 0:
            raise SystemExit(f"the sweep in {self.workdir} failed ({self.proc.returncode}); see {self.log.name}")
        return self.seconds
