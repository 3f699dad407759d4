"""Calibration of the search and its certificate on systems whose group is known.

For each seed it runs ``python -m symsweep.search +experiment=<name>`` as a user would (the
search on its own rollout, then every proposal certified on the experiment's rollout, Holm
over all of them), each seed in a fresh directory with its own MLflow store, and reads each
transform's best answer. It prints, per seed and over the seeds:

* **outside**: how many seeds certified ("symmetric") an element outside the system's true
  group, with its exact 95% interval. The issue's bar is at most 1 in 20;
* **whole**: how many seeds' exact group (``groups.md``'s, from the certified cells) is the
  true group itself, and, where the true group holds translations (the UAV's), how many also
  certified each of them;
* what each seed certified and broke, and its wall time.

The true groups, by the physics (and each simulator's exact-symmetry tests):

* ``search_billiard_turned``: D4 with mirror lines at 30 + k*45 degrees;
* ``search_billiard_gravity``: D1, the mirror at 90 degrees (``reflect_x``) that keeps gravity;
* ``search_pusher``: D4 of the pen, mirror lines at 0 + k*45;
* ``search_uav``: O(2) about gravity (z) and the translations; any element that tilts z is
  outside;
* ``search_pendulum``: gymnasium's Pendulum-v1 by its ID: D1, the vertical line at 0 degrees
  (``reflect_y``: theta -> -theta), the one mirror gravity keeps.

Usage::

    python benchmarks/search_calibration.py --experiment search_billiard_gravity --seeds 20 [--jobs 2] [overrides]

It reports; it does not gate. Each seed is a whole search and certificate (10-40 minutes of
one core), so 20 seeds of four systems are a day of this machine: pass smaller sizes
(``data.n_traj=4000 search.n_traj=3000``) to see the rates sooner, and say so beside them.

**The record.** Such a run outlives a session, so every finished seed is appended to a JSON
lines record (``--record``, by default ``benchmarks/records/search_calibration.jsonl``, kept in
the repository), rewritten through a temporary file and a rename. Each entry is keyed by the
procedure: a hash of the composed config less its seed and paths, so a changed default (say
``data.max_traj``) or override starts a new row instead of mixing two procedures. A rerun
skips the seeds the record already holds for that procedure and counts them in the rates
(``--fresh`` runs them again); ``--report`` runs nothing and prints the rates over every seed
recorded for it, or, with ``--procedure KEY``, for a procedure recorded under an older scheme.
"""

from __future__ import annotations

import argparse
import json
import subprocess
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
from omegaconf import OmegaConf  # noqa: E402

from symsweep.data.cache import file_lock  # noqa: E402
from symsweep.data.store import atomic_path  # noqa: E402
from symsweep.groups.algebra import INF, OTHER, TRANSLATION, Group, element  # noqa: E402
from symsweep.groups.summary import summarise_group  # noqa: E402
from symsweep.search.run import SEARCH_SCHEME, search  # noqa: E402
from symsweep.sweep.cell import CELL_SCHEME  # noqa: E402
from symsweep.sweep.grid import config_dir  # noqa: E402
from symsweep.sweep.systems import make_schema  # noqa: E402
from symsweep.util.seeding import content_hash  # noqa: E402
from symsweep.verdicts.rule import SYMMETRIC  # noqa: E402

#: Each system's true group about its frame's rotation axis, and whether translations are in it.
TRUE_GROUPS = {
    "search_billiard_turned": (Group(4, Fraction(1, 12)), False),
    "search_billiard_gravity": (Group(1, Fraction(1, 4)), False),
    "search_pusher": (Group(4, Fraction(0)), False),
    "search_uav": (Group(INF, Fraction(0)), True),
    "search_pendulum": (Group(1, Fraction(0)), False),
}


#: The translations each system's true group holds, one per frame axis: the exact group of
#: ``groups.md`` is the group about the rotation axis and does not see them, so "whole" with its
#: translations also asks that each of these be certified (a confounded one by its re-run).
TRUE_TRANSLATIONS = {"search_uav": ("translate_x", "translate_y", "translate_z")}


def inside(name: str, frame, group: Group, translations: bool) -> bool:
    """Whether the transform ``name`` is an element (or a family) of the true group."""
    e = element(name, frame)
    if e.kind == TRANSLATION:
        return translations
    if e.kind == OTHER:  # composed translations are translations; anything else that moves the axis is out
        return translations and all(part.startswith(("translate", "shift")) for part in name.split("+"))
    return group.contains(e)


#: Where finished seeds are kept, so that a calibration can run over several sessions.
RECORD = ROOT / "benchmarks" / "records" / "search_calibration.jsonl"


def procedure(experiment: str, overrides: list[str]) -> str:
    """The hash that names what is calibrated: the composed search config, less its seed, its
    paths and its MLflow store (which a seed's run sets), with the search's scheme version
    (``SEARCH_SCHEME``, bumped when what the search computes changes) and the cells' (``CELL_SCHEME``,
    bumped when what a cell or its re-runs decide changes), so two seeds of one procedure share it
    and any change to a default, an override, the search or the certificate gives another."""
    with initialize_config_dir(str(config_dir()), version_base="1.3"):
        cfg = compose("search", [f"+experiment={experiment}", *overrides])
    tree = OmegaConf.to_container(cfg, resolve=False)
    for key in ("seed", "paths", "mlflow", "hydra"):
        tree.pop(key, None)
    return content_hash({"config": tree, "search_scheme": SEARCH_SCHEME, "cell_scheme": CELL_SCHEME})


def read_record(path: Path) -> list[dict]:
    """Every entry of the record (none if it does not exist yet)."""
    if not path.exists():
        return []
    entries = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if line.strip():
            try:
                entries.append(json.loads(line))
            except ValueError as e:
                raise SystemExit(f"{path}:{n}: not a JSON line ({e}): repair or remove that line") from None
    return entries


def append_record(path: Path, entry: dict) -> None:
    """Add ``entry`` to the record: the whole file rewritten to a temporary and renamed, so an
    interrupted write leaves the record as it was, under a lock, so that two calibrations (of
    two systems, say) writing one record at once both keep their seeds."""
    with file_lock(path):
        text = "".join(json.dumps(e, sort_keys=True) + "\n" for e in [*read_record(path), entry])
        with atomic_path(path) as tmp:
            tmp.write_text(text)


def recorded(entries: list[dict], key: str) -> dict[int, dict]:
    """The last entry of each seed calibrated under the procedure ``key``."""
    return {int(e["seed"]): e for e in entries if e["procedure"] == key}


def plan(seeds: list[int], done: dict[int, dict]) -> tuple[list[dict], list[int]]:
    """The entries the record already holds for ``seeds``, and the seeds still to run."""
    return [done[s] for s in seeds if s in done], [s for s in seeds if s not in done]


def commit() -> str:
    """The checkout's commit (with ``+dirty`` for uncommitted changes to the code), beside each entry."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                              text=True, check=True).stdout.strip()
        # the record itself changes with every seed: it does not make the code dirty
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", ".",
                                f":!{RECORD.parent.relative_to(ROOT)}"], cwd=ROOT,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")


def run_seed(experiment: str, seed: int, overrides: list[str]) -> dict:
    """One seed's whole command in a fresh directory: its record entry (seed, outside, whole,
    what it certified, the line to print, wall seconds, what the search proposed and the kept
    minima it proposed from).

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
                              [(r.transform, r.verdict, max(r.accuracy, r.trees_accuracy)) for r in best],
                              about=outcome.about)
    broken = [f"{r.transform} ({r.verdict})" for r in best if r.verdict != SYMMETRIC]
    # cells decided on more trajectories than data.n_traj (data.max_traj): what power cost
    grown = [f"{r.transform} ({r.n_traj} trajectories)" for r in best if r.n_traj > int(cfg.data.n_traj)]
    line = (f"seed {seed}: exact group {summary.description}; certified {', '.join(certified) or 'none'}; "
            f"outside the true group: {', '.join(out) or 'none'}; not certified: {', '.join(broken) or 'none'}; "
            f"decided on more trajectories: {', '.join(grown) or 'none'}; {wall:.0f} s")
    return {"experiment": experiment, "overrides": list(overrides), "seed": seed, "outside": bool(out),
            "whole": summary.exact == group, "certified": certified, "out": out, "line": line,
            "wall_s": round(wall, 1), "proposed": list(outcome.transforms), "kept_minima": kept_minima(outcome.results)}


def kept_minima(results: list) -> dict[str, list]:
    """Each family's kept minima: degrees on a circle, a unit vector on the sphere. With the
    proposals beside them in the record, a later change to the read-off (optimise.read_lattice,
    sphere.read_sphere) can be checked seed by seed against what each search found."""
    return {r.family.name: [round(float(m.deg), 3) if hasattr(m, "deg") else [round(float(c), 4) for c in m.u]
                            for m in r.kept] for r in results}


def rates(experiment: str, entries: list[dict]) -> str:
    """The two rates over ``entries``, the outside rate with its exact 95% interval."""
    group, _ = TRUE_GROUPS[experiment]
    n = len(entries)
    if n == 0:
        return f"{experiment}: no seeds"
    outside = sum(e["outside"] for e in entries)
    whole = sum(e["whole"] for e in entries)
    ci = binomtest(outside, n).proportion_ci(0.95, method="exact")
    seeds = ", ".join(str(e["seed"]) for e in sorted(entries, key=lambda e: e["seed"]))
    row = (f"{experiment}, {n} seeds ({seeds}): certified an element outside {group.name}: {outside}/{n} "
           f"(exact 95% interval [{ci.low:.3f}, {ci.high:.3f}]); exact group is the true group: {whole}/{n}")
    needed = TRUE_TRANSLATIONS.get(experiment)
    if needed:  # read from what each seed certified, so the seeds recorded before this count too
        complete = [e for e in entries if e["whole"] and set(needed) <= set(e["certified"])]
        missed = {e["seed"]: [t for t in needed if t not in e["certified"]] for e in entries if e not in complete}
        row += (f"; and every translation ({', '.join(needed)}) certified too: {len(complete)}/{n}"
                + "".join(f"; seed {seed} missed {', '.join(m) or 'the exact group'}" for seed, m in sorted(missed.items())))
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--experiment", default="search_billiard_gravity", choices=sorted(TRUE_GROUPS))
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--seed-list", default="",
                        help="comma-separated seeds, in place of --seeds and --first-seed (e.g. a seed to re-run)")
    parser.add_argument("--jobs", type=int, default=1,
                        help="seeds run at once, each in its own process (one core each)")
    parser.add_argument("--record", type=Path, default=RECORD,
                        help="the JSON lines file finished seeds are kept in, and skipped from")
    # --report runs nothing and --fresh runs every seed: together they would contradict each other
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--fresh", action="store_true", help="run every seed, even those already recorded")
    mode.add_argument("--report", action="store_true",
                        help="run nothing: the rates over every seed recorded for this procedure")
    parser.add_argument("--procedure", default="",
                        help="with --report: a recorded procedure's key, in place of the one the current code and "
                             "overrides hash to (a row measured before a scheme changed)")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. data.n_traj=4000")
    args = parser.parse_args()
    if args.jobs < 1:
        parser.error(f"--jobs must be at least 1, got {args.jobs}")
    try:
        seeds = ([int(s) for s in args.seed_list.split(",")] if args.seed_list
                 else list(range(args.first_seed, args.first_seed + args.seeds)))
    except ValueError:
        parser.error(f"--seed-list must be whole numbers separated by commas, got {args.seed_list!r}")
    if args.procedure and not args.report:
        parser.error("--procedure names a recorded row to report: use it with --report")
    key = args.procedure or procedure(args.experiment, args.overrides)
    done = recorded([e for e in read_record(args.record) if e["experiment"] == args.experiment], key)
    if args.report and not done:
        raise SystemExit(f"{args.record}: no seed of {args.experiment} is recorded under these overrides "
                         f"(procedure {key}): run without --report first")
    results, todo = plan(sorted(done) if args.report else seeds, {} if args.fresh else done)
    for e in results:
        print(f"{e['line']} (recorded at {e['commit']})", flush=True)
    if todo:
        version = commit()
        with ProcessPoolExecutor(args.jobs, mp_context=get_context("spawn")) as pool:
            futures = [pool.submit(run_seed, args.experiment, seed, args.overrides) for seed in todo]
            for future in as_completed(futures):
                entry = {**future.result(), "procedure": key, "commit": version}
                append_record(args.record, entry)
                results.append(entry)
                print(entry["line"], flush=True)
    print(rates(args.experiment, results))


if __name__ == "__main__":
    main()
