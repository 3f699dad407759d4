"""The classifier two-sample test (Lopez-Paz & Oquab, 2017) turned into a verdict.

Under the null hypothesis that original and transformed trajectories come from the same
distribution, no classifier can beat chance, so the number of correct test predictions is
Binomial(n, 1/2). We report the accuracy with a Wilson 95% interval and the exact one-sided
binomial p-value, then decide with an equivalence margin eps:

* ``symmetric``    the whole interval lies inside 0.5 +- eps (a positive claim of
                   indistinguishability, not merely a failure to reject);
* ``asymmetric``   otherwise, if p < alpha;
* ``inconclusive`` otherwise: more test data is needed.

``confounded`` is decided upstream, by the same test on initial states alone.

The default eps = 0.05 is the smallest departure from chance the paper treats as real: its
RL policy #1 breaks the reflections at 55-56% accuracy. At the quick sweep's 2,000 test
trajectories the interval's half-width is about 0.022, so a symmetric cell whose accuracy
lands within 0.028 of chance (about 2.5 standard errors, ~99% of the time) is called
symmetric.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

SYMMETRIC, ASYMMETRIC, INCONCLUSIVE, CONFOUNDED, FAILED = (
    "symmetric",
    "asymmetric",
    "inconclusive",
    "confounded",
    "failed",
)


@dataclass(frozen=True)
class TestResult:
    n: int
    correct: int
    accuracy: float
    ci_low: float
    ci_high: float
    p_value: float
    verdict: str

    def to_dict(self) -> dict:
        return asdict(self)


def wilson_interval(correct: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval: well-behaved near 0 and 1, unlike the normal approximation."""
    if n <= 0:
        return 0.0, 1.0
    z = _z(confidence)
    p = correct / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def binomial_sf(correct: int, n: int) -> float:
    """Exact P(X >= correct) for X ~ Binomial(n, 1/2), summed in log space."""
    if correct <= 0:
        return 1.0
    if correct > n:
        return 0.0
    k = np.arange(correct, n + 1)
    logs = (
        math.lgamma(n + 1)
        - np.array([math.lgamma(i + 1) + math.lgamma(n - i + 1) for i in k])
        - n * math.log(2.0)
    )
    m = logs.max()
    return float(min(1.0, math.exp(m) * np.exp(logs - m).sum()))


def _z(confidence: float) -> float:
    # Inverse normal CDF via bisection on erf: avoids a scipy dependency for one number.
    target = 0.5 + confidence / 2
    lo, hi = 0.0, 10.0
    for _ in range(100):
        mid = (lo + hi) / 2
        if 0.5 * (1 + math.erf(mid / math.sqrt(2))) < target:
            lo = mid
        else:
            hi = mid
    return (lo + hi) / 2


def inside_margin(lo: float, hi: float, margin: float) -> bool:
    """Whether an interval lies inside 0.5 +- margin: the positive claim of symmetry."""
    return 0.5 - margin <= lo and hi <= 0.5 + margin


def decide(correct: int, n: int, margin: float = 0.05, alpha: float = 0.01, confidence: float = 0.95) -> TestResult:
    lo, hi = wilson_interval(correct, n, confidence)
    p = binomial_sf(correct, n)
    if inside_margin(lo, hi, margin):
        verdict = SYMMETRIC
    elif p < alpha:
        verdict = ASYMMETRIC
    else:
        verdict = INCONCLUSIVE
    return TestResult(n=n, correct=correct, accuracy=correct / n if n else float("nan"), ci_low=lo, ci_high=hi, p_value=p, verdict=verdict)
