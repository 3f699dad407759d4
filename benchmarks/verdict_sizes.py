"""What "symmetric" can claim at a given number of trajectories, from the equivalence test alone.

For each N it prints, for the single split (40% tested) and for chained cross-fitting at
``--folds`` (K - 1 of K folds tested; ``data.folds: auto`` picks 3 below 5,000 trajectories),
and for the ceiling of every trajectory tested:

* the smallest total-variation distance a verdict can rule out when a discriminator scores
  exactly 50%: TV = 2 eps, where eps solves "the exact binomial P(X <= n/2 | 0.5 + eps) equals
  the equivalence level" (2.5%, alone or divided by the sweep's cells as Bonferroni);
* the chance that a discriminator at true chance passes equivalence at ``--margin`` (0.05):
  the power of one discriminator's "symmetric" (a cell needs both, and its planted control).

No training: this is arithmetic on the binomial the verdict uses. Usage::

    python benchmarks/verdict_sizes.py [--sizes 1000 2000 5000 10000] [--family 10]
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.optimize import brentq
from scipy.stats import binom


def smallest_tv(n: int, level: float) -> float:
    """2 eps for which an accuracy of exactly n/2 correct is just shown below 0.5 + eps."""
    return 2 * brentq(lambda e: binom.cdf(n // 2, n, 0.5 + e) - level, 1e-9, 0.49)


def pass_rate(n: int, margin: float, level: float) -> float:
    """P(equivalence shown) for a discriminator at true chance: the count is Binomial(n, 1/2)."""
    k = np.arange(n + 1)
    return float(binom.pmf(k, n, 0.5)[binom.cdf(k, n, 0.5 + margin) < level].sum())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[1000, 2000, 5000, 10000])
    ap.add_argument("--family", type=int, default=10, help="cells in the sweep (Bonferroni over them)")
    ap.add_argument("--margin", type=float, default=0.05)
    ap.add_argument("--test-share", type=float, default=0.4, help="the single split's test fraction")
    ap.add_argument("--folds", type=int, default=3, help="chained cross-fitting's K")
    args = ap.parse_args()
    level = 0.025
    print(f"| N | tested | TV ruled out, alone | in {args.family} cells | P(pass at eps={args.margin:g}), alone "
          f"| in {args.family} cells |")
    print("|---|---|---|---|---|---|")
    for N in args.sizes:
        for name, n in (("single split", int(args.test_share * N)),
                        (f"chained, {args.folds} folds", (args.folds - 1) * N // args.folds), ("every one", N)):
            print(f"| {N:,} | {n:,} ({name}) | {smallest_tv(n, level):.3f} | {smallest_tv(n, level / args.family):.3f} "
                  f"| {pass_rate(n, args.margin, level):.3f} | {pass_rate(n, args.margin, level / args.family):.3f} |")


if __name__ == "__main__":
    main()
