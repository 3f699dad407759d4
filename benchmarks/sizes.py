"""The quick sweep at two sizes, side by side: does a smaller default save time?

Issue 31 asks for the smallest ``n_traj`` that decides every cell, if it is cheaper. Both
sweeps run at once from fresh directories, one joblib job each (one core each on a 2-core
machine), so that a shared machine's load falls on both alike; each is timed to its own exit
(``timed_sweep.TimedSweep``). It prints both wall times, their ratio, and each sweep's verdicts
from its ``table.csv``, so a faster size that decides fewer cells is seen as such.

Usage::

    python benchmarks/sizes.py [--small 2000] [--large 10000] [extra overrides, e.g. data.folds=1]
"""

from __future__ import annotations

import argparse
import csv
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

from timed_sweep import TimedSweep  # noqa: E402


def verdicts(workdir: Path) -> dict[str, str]:
    with open(workdir / "outputs/quick/table.csv") as fh:
        return {r["transform"]: f"{r['verdict']} at {r['n_traj']}" for r in csv.DictReader(fh)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--small", type=int, default=2000)
    ap.add_argument("--large", type=int, default=10000)
    ap.add_argument("overrides", nargs="*", help="added to both sweeps")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        runs = {n: TimedSweep(Path(tmp) / str(n), ROOT / "src",
                              ["+experiment=quick", f"data.n_traj={n}", "hydra.launcher.n_jobs=1", *args.overrides])
                for n in (args.small, args.large)}
        seconds = {n: run.wait() for n, run in runs.items()}
        for n, run in runs.items():
            print(f"n_traj={n}: {seconds[n]:.1f} s  ({run.command})")
            for transform, verdict in verdicts(run.workdir).items():
                print(f"    {transform:26s} {verdict}")
        print(f"ratio {args.small} / {args.large}: {seconds[args.small] / seconds[args.large]:.2f}")


if __name__ == "__main__":
    main()
