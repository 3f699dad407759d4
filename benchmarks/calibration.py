"""Calibration and power of the decision rule at full size, through the real stages.

For each seed it rolls out billiard (the quick sweep's settings unless overridden), labels it
with the identity (the null holds exactly) and runs both discriminators and every statistic,
as a sweep cell would, then runs the planted-violation control at each rarity. It prints:

* the identity cells' false-"asymmetric" rate at alpha, with its exact 95% interval;
* how often each planted rarity (``--rarities``) was detected: the power "symmetric" rests on;
* how often each statistic alone fired on the identity cells (each should be near alpha);
* the wall time per cell, trained and tested.

Usage::

    python benchmarks/calibration.py --seeds 20 [--rarities 0.02 0.05] [hydra overrides, e.g. data.n_traj=2000]

It reports; it does not gate (``tests/test_calibration.py`` gates, at small sizes).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from scipy.stats import binomtest

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "src"), str(ROOT)]

from symsweep.stages.discriminate import run_tests, score_cell  # noqa: E402
from symsweep.stages.rollout import ensure_trajectories  # noqa: E402
from symsweep.stages.sensitivity import plant  # noqa: E402
from symsweep.stages.transform import ensure_labelled, read_labelled  # noqa: E402
from symsweep.sweep.systems import resolve_cell  # noqa: E402
from symsweep.util.seeding import rng_for  # noqa: E402
from symsweep.verdicts.inputs import padded_features  # noqa: E402
from tests.helpers.config import compose_config  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--rarities", type=float, nargs="*", default=[0.02],
                    help="planted rarities to try on every seed (each costs one more training)")
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        fired, per_stat, detected, times = 0, {}, {}, []
        rarities: tuple[float, ...] = ()
        for seed in range(args.seeds):
            cfg = compose_config("transform=identity", f"seed={seed}", f"paths.data={tmp}", "control.initial_state=false",
                                 *args.overrides)
            spec = resolve_cell(cfg)
            rarities, alpha = tuple(args.rarities), spec.test.verdict.alpha
            data = read_labelled(ensure_labelled(spec.labels, ensure_trajectories(spec.source), spec.source.key),
                                 spec.labels.schema)
            t0 = time.perf_counter()
            result = run_tests(data, spec.labels.schema, spec.test)
            times.append(time.perf_counter() - t0)
            fired += result.p_asymmetry < alpha
            for k, p in result.p_values.items():
                per_stat[k] = per_stat.get(k, 0) + (p < alpha)
            x, lengths = padded_features(data.trajs, spec.labels.schema)
            for rarity in rarities:
                planted = plant(x, lengths, data, rarity, seed % x.shape[-1], rng_for(seed, "bench", str(rarity)))
                hit = score_cell(planted, lengths, data, spec.test).p_asymmetry < alpha
                detected[rarity] = detected.get(rarity, 0) + hit
            print(f"seed {seed}: identity p={result.p_asymmetry:.3g} (gru {100 * result.test.accuracy:.1f}%), "
                  f"planted detected at {[r for r in rarities if detected.get(r)]} so far, {times[-1]:.1f} s", flush=True)
        ci = binomtest(fired, args.seeds).proportion_ci(0.95, method="exact")
        print(f"\nidentity false 'asymmetric' at alpha={alpha}: {fired}/{args.seeds} = {fired / args.seeds:.3f} "
              f"(exact 95% CI [{ci.low:.3f}, {ci.high:.3f}])")
        print("each statistic alone fired: " + ", ".join(f"{k} {v}/{args.seeds}" for k, v in per_stat.items()))
        print("planted detected: " + ", ".join(f"rarity {r:g}: {detected[r]}/{args.seeds}" for r in rarities))
        print(f"median seconds per identity cell (both discriminators): {sorted(times)[len(times) // 2]:.1f}")


if __name__ == "__main__":
    main()
