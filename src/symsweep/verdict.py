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

from dataclasses import asdict, dataclass

from scipy.stats import binomtest

SYMMETRIC, ASYMMETRIC, INCONCLUSIVE, CONFOUNDED, FAILED = (
    "symmetric",
    "asymmetric",
    "inconclusive",
    "confounded",
    "failed",
)

#: Each verdict as a number, so that MLflow can sort and chart cells by it (a tag cannot be
#: charted). Ordered by how much difference the cell showed: 0 none within the margin, then
#: not enough data to say, then a difference already in the starts, then a difference in the
#: dynamics; a failed cell (no verdict at all) sorts last.
VERDICT_CODES = {SYMMETRIC: 0, INCONCLUSIVE: 1, CONFOUNDED: 2, ASYMMETRIC: 3, FAILED: 4}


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
    """The two-sided Wilson score interval: well-behaved near 0 and 1, unlike the normal one."""
    if n <= 0:
        return 0.0, 1.0
    ci = binomtest(int(correct), int(n), 0.5).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


def binomial_sf(correct: int, n: int) -> float:
    """Exact P(X >= correct) for X ~ Binomial(n, 1/2): the one-sided p-value of a win."""
    if correct <= 0:
        return 1.0
    if correct > n:
        return 0.0
    return float(binomtest(int(correct), int(n), 0.5, alternative="greater").pvalue)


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
