"""The classifier two-sample test (Lopez-Paz & Oquab, 2017) turned into a verdict.

Under the null hypothesis that original and transformed trajectories come from the same
distribution, no classifier can beat chance: the number of correct test predictions is
Binomial(n, 1/2), and the labels of the held-out scores are exchangeable. A cell is decided
on two discriminators (the paper's GRU, and gradient-boosted trees on per-trajectory
summaries) and three statistics of each one's held-out scores (accuracy, AUC, tail count;
see :mod:`symsweep.verdicts.two_sample`):

* ``asymmetric``   some statistic beats chance: the smallest of the six p-values, times six
                   (Bonferroni), is below alpha, after Holm's correction across the sweep;
* ``symmetric``    every discriminator's accuracy is shown to lie below 0.5 + eps (an exact
                   one-sided binomial test at (1 - confidence) / 2, Holm-corrected across the
                   sweep), the GRU's training left chance, and the same pipeline detected a
                   planted violation of at most the required rarity on this dataset
                   (:mod:`symsweep.stages.sensitivity`): a positive claim, with its power shown;
* ``underpowered`` equivalence was shown, but the power was not: the planted violation went
                   undetected, or the GRU never learnt;
* ``inconclusive`` neither: more test data is needed.

``confounded`` is decided upstream, by the same test on initial states alone.

What eps rules out: a balanced classifier's accuracy is at most (1 + TV) / 2, where TV is the
total-variation distance between the two classes. Equivalence at eps = 0.05 therefore says
that neither discriminator separates the classes by more than TV = 0.1. That alone would let
one trajectory in ten be impossible under the transform, which is why "symmetric" also needs
the planted control: it shows that a violation confined to a fraction rho (default at most 5%)
of the trajectories is found by the tail statistic, where accuracy could never see it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from scipy.stats import binomtest

SYMMETRIC, ASYMMETRIC, INCONCLUSIVE, CONFOUNDED, FAILED, UNDERPOWERED = (
    "symmetric",
    "asymmetric",
    "inconclusive",
    "confounded",
    "failed",
    "underpowered",
)

#: Each verdict as a number, so that MLflow can sort and chart cells by it (a tag cannot be
#: charted). Ordered by how much difference the cell showed: 0 none within the margin, then
#: not enough data to say, then a difference already in the starts, then a difference in the
#: dynamics; a failed cell (no verdict at all) sorts last. ``underpowered`` (no difference
#: shown, but no power shown either) sorts between symmetric and inconclusive at 0.5, so the
#: codes of runs recorded before it existed keep their meaning.
VERDICT_CODES = {SYMMETRIC: 0, UNDERPOWERED: 0.5, INCONCLUSIVE: 1, CONFOUNDED: 2, ASYMMETRIC: 3, FAILED: 4}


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


def lower_bound(correct: int, n: int, level: float) -> float:
    """The exact (Clopper-Pearson) one-sided lower confidence bound on an accuracy at ``level``:
    the true accuracy lies below it with probability at most ``level``."""
    if n <= 0:
        return 0.0
    ci = binomtest(int(correct), int(n), 0.5, alternative="greater").proportion_ci(
        confidence_level=1.0 - level, method="exact")
    return float(ci.low)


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


def cell_verdict(p_asymmetry: float, p_equivalence: float, learned: bool, sensitive: bool,
                 alpha: float, equivalence_alpha: float) -> str:
    """The decision rule above, on p-values already corrected as the caller requires
    (per cell in a job; Holm across the sweep in the report). Confounding is decided apart."""
    if p_asymmetry < alpha:
        return ASYMMETRIC
    if p_equivalence < equivalence_alpha:
        return SYMMETRIC if learned and sensitive else UNDERPOWERED
    return INCONCLUSIVE


def equivalence_alpha(confidence: float) -> float:
    """The equivalence test's level that matches a two-sided interval at ``confidence``: the
    old rule read "the 95% interval's upper end lies below 0.5 + margin" at 2.5%."""
    return (1.0 - confidence) / 2.0
