"""Calibration and power of the decision rule at full size, through the real stages.

For each seed it rolls out billiard (the quick sweep's settings unless overridden), labels it
with the identity (the null holds exactly) and runs both discriminators and every statistic,
as a sweep cell would, then the cell's own planted-violation control (the sensitivity stage's
rarities, smallest first). It prints:

* the identity cells' false-"asymmetric" rate at alpha, with its exact 95% interval;
* how often identity reads asymmetric, symmetric, underpowered and inconclusive: on its own
  (a job's verdict), and with both p-values multiplied by ``--family`` (Bonferroni over a
  sweep of that many cells: never less strict than the Holm the report applies, so a
  conservative stand-in for "each seed its own sweep");
* how often the planted control found its smallest rarity: the power "symmetric" rests on;
* how often each statistic alone fired on the identity cells (each should be near alpha);
* with ``--control c2`` (any transform that leaves the starts' law unchanged), how often the
  initial-state control reads that cell confounded: a false alarm, at most alpha;
* each discriminator's pooled accuracy spread over the seeds against Binomial(n, 1/2): the
  variance ratio and its chi-square p-value (a ratio above 1 is what dependent folds do);
* with ``data.max_traj`` set, how many trajectories decided each identity cell: it is tested
  at each larger size while it stays undecided among ``--family`` cells, as a sweep's job does;
* the wall time per identity cell, trained and tested (all its sizes, and its planted controls).

Usage::

    python benchmarks/calibration.py --seeds 20 [--control c2] [hydra overrides, e.g. data.n_traj=2000]

It reports; it does not gate (``tests/test_calibration.py`` gates, at small sizes).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

from scipy.stats import binomtest, chi2

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "src"), str(ROOT)]

from symsweep.stages.discriminate import initial_state_control, run_tests, score_cell  # noqa: E402
from symsweep.stages.rollout import ensure_trajectories  # noqa: E402
from symsweep.stages.sensitivity import plant, planted_control  # noqa: E402
from symsweep.stages.spec import with_folds  # noqa: E402
from symsweep.stages.transform import ensure_labelled, read_labelled  # noqa: E402
from symsweep.sweep.systems import resolve_cell  # noqa: E402
from symsweep.util.seeding import rng_for  # noqa: E402
from symsweep.verdicts.inputs import padded_features  # noqa: E402
from symsweep.verdicts.rule import ASYMMETRIC  # noqa: E402
from tests.helpers.config import compose_config  # noqa: E402


def _rates(counts: Counter, seeds: int) -> str:
    return ", ".join(f"{v} {counts.get(v, 0)}/{seeds}" for v in ("asymmetric", "symmetric", "underpowered", "inconclusive"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--family", type=int, default=10, help="cells in the sweep each seed stands for (the quick sweep: 10)")
    ap.add_argument("--control", default="", help="a transform whose starts are invariant: count false 'confounded'")
    ap.add_argument("--rarities", type=float, nargs="*", default=[],
                    help="extra planted rarities to try on every seed (each costs one more cell's training)")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    with tempfile.TemporaryDirectory() as tmp:
        fired, per_stat, detected, times = 0, Counter(), Counter(), []
        alone, family, smallest, confounded = Counter(), Counter(), Counter(), 0
        spread: dict[str, list[float]] = {}
        sizes: Counter = Counter()
        alpha = 0.01
        for seed in seeds:
            cfg = compose_config("transform=identity", f"seed={seed}", f"paths.data={tmp}", "control.initial_state=false",
                                 *args.overrides)
            spec = resolve_cell(cfg)
            alpha = spec.test.verdict.alpha
            schema = spec.labels.schema
            t0 = time.perf_counter()
            # The cell at its first size, then (data.max_traj) at each larger one while it stays
            # undecided among --family cells, as a sweep's job does (sweep/cell.py).
            for look in (spec, *spec.looks):
                rollout = ensure_trajectories(look.source)
                data = read_labelled(ensure_labelled(look.labels, rollout, look.source.key), schema)
                result = run_tests(data, schema, look.test)
                result.sensitivity = sens = planted_control(data, schema, look.test, look.sensitivity)
                if not result.undecided_among(args.family):
                    break
            sizes[data.trajs.n_traj] += 1
            times.append(time.perf_counter() - t0)
            fired += result.p_asymmetry < alpha
            for d in result.discriminators:  # (correct - n/2)^2 / (n/4): chi-square(1) under Binomial(n, 1/2)
                spread.setdefault(d.name, []).append((d.result.correct - d.result.n / 2) ** 2 / (d.result.n / 4))
            for k, p in result.p_values.items():
                per_stat[k] += p < alpha
            smallest[f"{sens.detected:g}"] += 1
            v1, vf = result.verdict, result.verdict_among(args.family)
            alone[v1] += 1
            family[vf] += 1
            x, lengths = padded_features(data.trajs, schema)
            for rarity in args.rarities:
                planted = plant(x, lengths, data, rarity, seed % x.shape[-1], rng_for(seed, "bench", str(rarity)))
                detected[rarity] += score_cell(planted, lengths, data, with_folds(spec.test, len(data.label))).p_asymmetry < alpha
            line = (f"seed {seed}: identity p={result.p_asymmetry:.3g} p_eq={result.p_equivalence:.3g} "
                    f"(gru {100 * result.test.accuracy:.1f}%, trees {100 * result.discriminators[-1].result.accuracy:.1f}%, "
                    f"n={result.test.n} of {data.trajs.n_traj}, learned {result.learned}), planted found at {sens.detected:g}, "
                    f"alone {v1}, in {args.family} {vf}, {times[-1]:.1f} s")
            if args.control:
                ccfg = compose_config(f"transform={args.control}", f"seed={seed}", f"paths.data={tmp}", *args.overrides)
                cspec = resolve_cell(ccfg)
                cdata = read_labelled(ensure_labelled(cspec.labels, ensure_trajectories(cspec.source), cspec.source.key), schema)
                cx, clen = padded_features(cdata.trajs, schema)
                ctest = with_folds(cspec.test, len(cdata.label))
                init, field = initial_state_control(cx, clen, cdata, schema, ctest.discriminator, ctest.verdict,
                                                    seed, ctest.folds, ctest.fold_val, ctest.trees)
                confounded += init.verdict == ASYMMETRIC
                line += f"; {args.control} starts {100 * init.accuracy:.1f}% on {field}, p={init.p_value:.3g} ({init.verdict})"
            print(line, flush=True)
        n = args.seeds
        ci = binomtest(fired, n).proportion_ci(0.95, method="exact")
        print(f"\nidentity false 'asymmetric' at alpha={alpha}: {fired}/{n} = {fired / n:.3f} "
              f"(exact 95% CI [{ci.low:.3f}, {ci.high:.3f}])")
        print(f"identity verdicts, each alone: {_rates(alone, n)}")
        print(f"identity verdicts, Bonferroni over {args.family} cells: {_rates(family, n)}")
        print("trajectories that decided identity: " + ", ".join(f"{k}: {v}/{n}" for k, v in sorted(sizes.items())))
        print("planted control, smallest rarity found: " + ", ".join(f"{r}: {c}/{n}" for r, c in sorted(smallest.items())))
        print("each statistic alone fired: " + ", ".join(f"{k} {v}/{n}" for k, v in per_stat.items()))
        if args.rarities:
            print("planted detected: " + ", ".join(f"rarity {r:g}: {detected[r]}/{n}" for r in args.rarities))
        if args.control:
            cc = binomtest(confounded, n).proportion_ci(0.95, method="exact")
            print(f"{args.control} read confounded by the initial-state control: {confounded}/{n} "
                  f"(exact 95% CI [{cc.low:.3f}, {cc.high:.3f}])")
        for name, z2 in spread.items():
            print(f"{name} pooled accuracy: variance {sum(z2) / n:.2f} times Binomial(n, 1/2)'s "
                  f"(chi-square on {n} seeds, p={chi2.sf(sum(z2), n):.3g})")
        print(f"median seconds per identity cell (both discriminators): {sorted(times)[len(times) // 2]:.1f}")


if __name__ == "__main__":
    main()
