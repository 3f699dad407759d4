"""Two-sample statistics on a discriminator's held-out scores, and the corrections across them.

Accuracy (the paper's number) thresholds each score at zero and so throws most of what the
discriminator learnt away. Two statistics of the same held-out scores use more of it, at no
extra training, and both are exact permutation tests under the null "the labels are
exchangeable", which is what a symmetry means for the test split:

* **AUC** (the Mann-Whitney rank sum). A broad, small difference moves every score a little;
  the rank sum sees that where a threshold at zero does not.
* **Tail count**: how many transformed trajectories are among the top ``fraction`` of all
  test scores. A rare, blatant violation (a few trajectories no original could produce) puts
  those few at the very top, where the count is sensitive and accuracy is not: 2% impossible
  trajectories move accuracy by at most one point. Under the null the count is exactly
  hypergeometric (a permutation of labels over fixed ranks), so its p-value is exact.

Ties in the scores (the trees give few distinct values) are broken at random from the cell's
seed; a tie-break independent of the labels keeps both tests exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.stats import binom, hypergeom, mannwhitneyu


@dataclass(frozen=True)
class ScoreTests:
    """The permutation statistics of one discriminator's test scores."""

    auc: float
    auc_p: float
    tail_count: int  # transformed trajectories among the top-scored
    tail_draws: int  # how many top-scored trajectories were counted
    tail_expected: float  # the count's mean under the null
    tail_p: float


def _ranks(scores: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Ranks 0..n-1 with ties broken at random (so that every statistic below is exact)."""
    order = np.lexsort((rng.random(len(scores)), scores))
    ranks = np.empty(len(scores), dtype=np.int64)
    ranks[order] = np.arange(len(scores))
    return ranks


def auc_test(scores: np.ndarray, labels: np.ndarray, rng: np.random.Generator) -> tuple[float, float]:
    """AUC of ``scores`` for label 1 over label 0, and its one-sided rank-sum p-value."""
    y = np.asarray(labels).astype(bool)
    if y.all() or not y.any():
        return math.nan, 1.0
    ranks = _ranks(np.asarray(scores, dtype=float), rng).astype(float)
    res = mannwhitneyu(ranks[y], ranks[~y], alternative="greater", method="asymptotic", use_continuity=True)
    auc = float(res.statistic) / (y.sum() * (~y).sum())
    return auc, float(res.pvalue)


def tail_test(scores: np.ndarray, labels: np.ndarray, fraction: float, rng: np.random.Generator,
              min_draws: int = 10) -> tuple[int, int, float, float]:
    """Transformed trajectories among the top ``fraction`` of scores: (count, draws, expected, p)."""
    y = np.asarray(labels).astype(bool)
    n, n1 = len(y), int(y.sum())
    if n == 0 or n1 == 0 or n1 == n:
        return 0, 0, 0.0, 1.0
    draws = min(n, max(min_draws, int(math.ceil(fraction * n))))
    top = np.argsort(_ranks(np.asarray(scores, dtype=float), rng))[n - draws:]
    count = int(y[top].sum())
    p = float(hypergeom.sf(count - 1, n, n1, draws))
    return count, draws, draws * n1 / n, min(1.0, p)


def score_tests(scores: np.ndarray, labels: np.ndarray, tail_fraction: float, rng: np.random.Generator) -> ScoreTests:
    auc, auc_p = auc_test(scores, labels, rng)
    count, draws, expected, tail_p = tail_test(scores, labels, tail_fraction, rng)
    return ScoreTests(auc, auc_p, count, draws, expected, tail_p)


def equivalence_p(correct: int, n: int, margin: float) -> float:
    """The p-value for "accuracy lies below 0.5 + margin": the exact one-sided binomial test of
    H0 accuracy >= 0.5 + margin. Small means "shown equivalent".

    Only the upper end bounds what the discriminator found (a balanced classifier's accuracy
    is at most (1 + TV) / 2). A held-out accuracy below chance is noise or overfitting, not a
    difference the discriminator learnt, so it is no reason to withhold "symmetric": the old
    two-sided rule ("the 95% interval lies inside 0.5 +- margin") turned a symmetric pusher
    cell inconclusive when the trees scored 47.4%."""
    if n <= 0:
        return 1.0
    return min(1.0, float(binom.cdf(correct, n, 0.5 + margin)))  # P(X <= correct | p = 0.5 + margin)


def holm(p_values: list[float]) -> list[float]:
    """Holm's step-down adjustment: valid under any dependence between the tests, and never
    less powerful than Bonferroni. NaN (no test) stays NaN and does not count in the family."""
    p = np.asarray(p_values, dtype=float)
    out = np.full(len(p), np.nan)
    idx = np.flatnonzero(np.isfinite(p))
    m = len(idx)
    running = 0.0
    for rank, i in enumerate(idx[np.argsort(p[idx], kind="stable")]):
        running = max(running, min(1.0, (m - rank) * p[i]))
        out[i] = running
    return out.tolist()


def bonferroni_min(p_values: list[float]) -> float:
    """One p-value for "any of these tests fired": the smallest, times how many there are."""
    finite = [p for p in p_values if math.isfinite(p)]
    return min(1.0, len(finite) * min(finite)) if finite else math.nan
