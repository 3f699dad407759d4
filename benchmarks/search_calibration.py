"""Calibration of the search and its certificate on systems whose group is known.

For each seed it runs ``python -m symsweep.search +experiment=<name>`` as a user would (the
search on its own rollout, then every proposal certified on the experiment's rollout, Holm
over all of them), each seed in a fresh directory with its own MLflow store, and reads each
transform's best answer. It prints, per seed and over the seeds:

* **outside**: how many seeds certified ("symmetric") an element outside the system's true
  group, with its exact 95% interval. The issue's bar is at most 1 in 20;
* **whole**: how many seeds' exact group (``groups.md``'s, from the certified cells) is the
  true group itself;
* what each seed certified and broke, and its wall time.

The true groups, by the physics (and each simulator's exact-symmetry tests):

* ``search_billiard_turned``: D4 with mirror lines at 30 + k*45 degrees;
* ``search_billiard_gravity``: D1, the mirror at 90 degrees (``reflect_x``) that keeps gravity;
* ``search_pusher``: D4 of the pen, mirror lines at 0 + k*45;
* ``search_uav``: O(2) about gravity (z) and the translations; any element that tilts z is
  outside.

Usage::

    python benchmarks/search_calibration.py --experiment search_billiard_gravity --seeds 20 [--jobs 2] [overrides]

It reports; it does not gate. Each seed is a whole search and certificate (10-25 minutes of
one core at the experiments' sizes), so 20 seeds of four systems are a day of this machine:
pass smaller sizes (``data.n_traj=4000 search.n_traj=3000``) to see the rates sooner, and
say so beside them.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from fractions import Fraction
from multiprocessing import get_context
from pathlib import Path

from scipy.stats import binomtest

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "src"), str(ROOT)]

from hydra import compose, initialize_config_dir  # noqa: E402

from symsweep.groups.algebra import INF, OTHER, TRANSLATION, Group, element  # noqa: E402
from symsweep.groups.summary import summarise_group  # noqa: E402
from symsweep.search.run import search  # noqa: E402
from symsweep.sweep.grid import config_dir  # noqa: E402
from symsweep.sweep.systems import make_schema  # noqa: E402
from symsweep.verdicts.rule import SYMMETRIC  # noqa: E402

#: Each system's true group about its frame's rotation axis, and whether translations are in it.
TRUE_GROUPS = {
    "search_billiard_turned": (Group(4, Fraction(1, 12)), False),
    "search_billiard_gravity": (Group(1, Fraction(1, 4)), False),
    "search_pusher": (Group(4, Fraction(0)), False),
    "search_uav": (Group(INF, Fraction(0)), True),
}


def inside(name: str, frame, group: Group, translations: bool) -> bool:
    """Whether the transform ``name`` is an element (or a family) of the true group."""
    e = element(name, frame)
    if e.kind == TRANSLATION:
        return translations
    if e.kind == OTHER:  # composed translations are translations; anything else that moves the axis is out
        return translations and all(part.startswith(("translate", "shift")) for part in name.split("+"))
    return group.contains(e)


def run_seed(experiment: str, seed: int, overrides: list[str]) -> tuple[int, bool, bool, str]:
    """One seed's whole command in a fresh directory: (seed, outside, whole, the line to print).

    A module-level function, so that ``--jobs`` can run seeds in separate processes: each seed
    is one process's work (its cells train with one torch thread), and the seeds share nothing."""
    group, translations = TRUE_GROUPS[experiment]
    with tempfile.TemporaryDirectory() as tmp, initialize_config_dir(str(config_dir()), version_base="1.3"):
        cfg = compose("search", [f"+experiment={experiment}", f"seed={seed}", f"paths.data={tmp}/data",
                                 f"paths.outputs={tmp}/outputs", f"mlflow.tracking_uri=sqlite:///{tmp}/mlflow.db",
                                 f"mlflow.artifact_root={tmp}/mlartifacts", *overrides])
        start = time.perf_counter()
        outcome = search(cfg)
        wall = time.perf_counter() - start
    frame = make_schema(cfg.env, cfg.policy).frame
    best = [r for r in outcome.rows or [] if r.best_answer]
    certified = [r.transform.partition("@")[0] for r in best if r.verdict == SYMMETRIC]
    out = [t for t in certified if not inside(t, frame, group, translations)]
    summary = summarise_group(str(cfg.env.name), str(cfg.policy.name), "observational", frame,
                              [(r.transform, r.verdict, max(r.accuracy, r.trees_accuracy)) for r in best])
    broken = [f"{r.transform} ({r.verdict})" for r in best if r.verdict != SYMMETRIC]
    line = (f"seed {seed}: exact group {summary.description}; certified {', '.join(certified) or 'none'}; "
            f"outside the true group: {', '.join(out) or 'none'}; not certified: {', '.join(broken) or 'none'}; "
            f"{wall:.0f} s")
    return seed, bool(out), summary.exact == group, line


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--experiment", default="search_billiard_gravity", choices=sorted(TRUE_GROUPS))
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=1,
                        help="seeds run at once, each in its own process (one core each)")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. data.n_traj=4000")
    args = parser.parse_args()
    if args.jobs < 1:
        parser.error(f"--jobs must be at least 1, got {args.jobs}")
    group, _ = TRUE_GROUPS[args.experiment]
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    results = []
    with ProcessPoolExecutor(args.jobs, mp_context=get_context("spawn")) as pool:
        futures = [pool.submit(run_seed, args.experiment, seed, args.overrides) for seed in seeds]
        for future in as_completed(futures):
            results.append(future.result())
            print(results[-1][3], flush=True)
    n = args.seeds
    outside_seeds = sum(r[1] for r in results)
    whole_seeds = sum(r[2] for r in results)
    ci = binomtest(outside_seeds, n).proportion_ci(0.95, method="exact")
    print(f"{args.experiment}, {n} seeds ({seeds.start} to {seeds.stop - 1}): certified an element outside "
          f"{group.name}: {outside_seeds}/{n} (exact 95% interval [{ci.low:.3f}, {ci.high:.3f}]); "
          f"exact group is the true group: {whole_seeds}/{n}")


if __name__ == "__main__":
    main()
