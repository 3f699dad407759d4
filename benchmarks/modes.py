"""The cost of the interventional tests: a sweep in all three test modes against the same sweep observational only.

Issue 13 asks that a paper-row sweep run with ``test=observational,interventional,replay``
stay within 2x the wall time of today's sweep. The two sweeps run here side by side, each
from a fresh directory with its own MLflow store, each a subprocess timed to its own exit:

(a) ``python -m symsweep +experiment=E -m`` (the observational sweep; with ``--baseline-ref``
    the code of that git ref, checked out into a temporary worktree, for "today's" code as
    it stood when the issue was filed);
(b) ``python -m symsweep +experiment=E test=observational,interventional,replay -m`` with the
    working tree's code.

Both get the same overrides (``--override``, e.g. ``policy=random_uav``), the same seed and
``--jobs`` joblib jobs of one torch thread each. With ``--jobs 1`` on two or more cores they
run at the same time, one core each, so that a shared machine's load falls on both alike.
Each includes everything from nothing: rollouts, labelled files, re-simulation, every
discriminator and control, the matched re-runs of confounded cells, MLflow and the report.

It prints both wall times, the cells each ran, the verdicts of (b) by mode (and whether (a)'s
observational verdicts are the same as (b)'s, as they must be when both run the same code),
and last ``ratio: x.xx (target <= 2)``. It reports; it does not gate.

Usage::

    python benchmarks/modes.py                                    # the quick billiard sweep
    python benchmarks/modes.py --experiment uav_wind --override policy=random_uav
    python benchmarks/modes.py --baseline-ref dd65919             # (a) from an older commit
"""

from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

from timed_sweep import TimedSweep  # beside this script

ROOT = Path(__file__).resolve().parents[1]
MODES = ("observational", "interventional", "replay")
TARGET = 2.0
ONE_THREAD = {"OMP_NUM_THREADS": "1"}


def rows(sweep: TimedSweep, experiment: str) -> list[dict[str, str]]:
    with open(sweep.workdir / "outputs" / experiment / "table.csv") as f:
        return list(csv.DictReader(f))


def worktree(ref: str, into: Path) -> Path:
    """A detached checkout of ``ref``, for running older code from the same virtual environment."""
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(into), ref], check=True)
    return into


def key(row: dict[str, str]) -> tuple[str, str, str]:
    return row["env"], row["policy"], row["transform"]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--experiment", default="quick")
    p.add_argument("--override", action="append", default=[], help="a Hydra override for both sweeps (repeatable)")
    p.add_argument("--jobs", type=int, default=1, help="joblib jobs (one torch thread each) per sweep")
    p.add_argument("--baseline-ref", help="run the observational sweep from this git ref instead of the working tree")
    p.add_argument("--workdir", type=Path, help="run here (kept) instead of a temporary directory")
    args = p.parse_args(argv)
    tmp = None if args.workdir else tempfile.TemporaryDirectory(prefix="symsweep-modes-")
    workdir = (args.workdir or Path(tmp.name)).resolve()
    workdir.mkdir(parents=True, exist_ok=True)
    common = [f"+experiment={args.experiment}", f"hydra.launcher.n_jobs={args.jobs}",
              f"data.rollout_workers={args.jobs}", *args.override]
    base_src = ROOT / "src"
    tree = None
    if args.baseline_ref:
        tree = worktree(args.baseline_ref, workdir / "baseline-code")
        base_src = tree / "src"
    print(f"workdir {workdir}, jobs {args.jobs} per sweep, {os.cpu_count()} CPUs, "
          f"observational code: {args.baseline_ref or 'working tree'}", flush=True)
    side_by_side = args.jobs * 2 <= (os.cpu_count() or 1)
    try:
        one = TimedSweep(workdir / "observational", base_src, common, env=ONE_THREAD)
        if not side_by_side:
            one.wait()
        three = TimedSweep(workdir / "modes", ROOT / "src", [*common, "test=" + ",".join(MODES)], env=ONE_THREAD)
        t_one, t_three = one.wait(), three.wait()
    finally:
        if tree is not None:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)], check=False)

    rows_one, rows_three = rows(one, args.experiment), rows(three, args.experiment)
    by_mode: dict[str, dict[tuple, dict]] = defaultdict(dict)
    for r in rows_three:
        by_mode[r.get("test") or "observational"][key(r)] = r
    print(f"(a) {one.command}\n    {t_one:.1f} s, {len(rows_one)} rows")
    print(f"(b) {three.command}\n    {t_three:.1f} s, {len(rows_three)} rows "
          f"({', '.join(f'{m} {len(by_mode[m])}' for m in MODES)})")
    cells = sorted({key(r) for r in rows_three})
    print(f"{'env/policy/transform':<44}" + "".join(f"{m:>22}" for m in MODES))
    for k in cells:
        line = "".join(
            f"{100 * float(by_mode[m][k]['accuracy']):>8.1f} {by_mode[m][k]['verdict'][:12]:<13}" if k in by_mode[m]
            else f"{'':>22}" for m in MODES)
        print(f"{'/'.join(k):<44}{line}")
    observed = {key(r): r["verdict"] for r in rows_one}
    same = all(observed.get(k) == r["verdict"] for k, r in by_mode["observational"].items())
    note = "" if args.baseline_ref is None else " (different code: may differ)"
    print(f"(a)'s verdicts equal (b)'s observational ones: {'yes' if same else 'NO'}{note}")
    print(f"ratio: {t_three / t_one:.2f} (target <= {TARGET:g})")
    if tmp is not None:
        tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
