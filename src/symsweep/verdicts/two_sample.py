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

**Cross-fitted scores** (``data.folds`` > 1) come from one model per scored fold, on scales
of their own, and each fold holds a fixed count of each label. So every statistic is taken
within folds and summed: the rank sums of the folds (a stratified Mann-Whitney test), the tail
counts of each fold's own top scores, and the correct counts. The folds are chained: fold k's
model trained on folds 0..k-1 alone. Under the null a fold's labels are then uniform given its
scores *and everything scored before it*, so each fold's count is exactly hypergeometric given
the past (the accuracy's too: :func:`fold_correct_pmf`), and the pooled null is exactly the
convolution of those laws, whatever the models learnt. (Training each fold's model on all the
other folds breaks that: the counts then covary, and the GRU's pooled accuracy was measured
spreading 2.1 times the binomial variance over 10 null seeds.)

For "symmetric" the pooled count is read as binomial at 0.5 + margin (:func:`equivalence_p`).
Given the past, fold k's count is a sum of independent Bernoulli trials whose mean a_k the
earlier folds fixed; the summed conditional variance is at most N a(1 - a) for the mean
accuracy a (concavity), which is at most the binomial's at 0.5 + margin whenever a lies above
it. That is the single split's own approximation (a Poisson-binomial read as binomial); the
planted control and the calibration in ``benchmarks/calibration.py`` check it in use.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.stats import binom, hypergeom, mannwhitneyu, norm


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


def score_tests(scores: np.ndarray, labels: np.ndarray, tail_fraction: float, rng: np.random.Generator,
                folds: np.ndarray | None = None) -> ScoreTests:
    """AUC and tail count; with ``folds`` (cross-fitted scores) both within folds and pooled."""
    if folds is not None and len(np.unique(folds)) > 1:
        auc, auc_p = stratified_auc_test(scores, labels, folds, rng)
        count, draws, expected, tail_p = stratified_tail_test(scores, labels, folds, tail_fraction, rng)
        return ScoreTests(auc, auc_p, count, draws, expected, tail_p)
    auc, auc_p = auc_test(scores, labels, rng)
    count, draws, expected, tail_p = tail_test(scores, labels, tail_fraction, rng)
    return ScoreTests(auc, auc_p, count, draws, expected, tail_p)


def _strata(folds: np.ndarray) -> list[np.ndarray]:
    return [np.flatnonzero(folds == f) for f in np.unique(folds)]


def _upper_tail(pmfs: list[np.ndarray], observed: int) -> float:
    """P(sum >= observed) for independent counts with the given pmfs (each indexed from 0)."""
    total = np.ones(1)
    for pmf in pmfs:
        total = np.convolve(total, pmf)
    return float(min(1.0, total[max(0, observed):].sum()))


def _hypergeom_pmf(n: int, n1: int, draws: int) -> np.ndarray:
    """The pmf of how many of ``draws`` are label 1, indexed 0..draws."""
    return hypergeom.pmf(np.arange(draws + 1), n, n1, draws)


def fold_correct_pmf(n: int, n1: int, predicted: int) -> np.ndarray:
    """The exact null pmf (indexed 0..n) of one fold's correct count, given its predictions.

    With ``predicted`` of the fold's n trajectories called transformed and its n1 transformed
    ones placed uniformly, the hits among the called are H ~ Hypergeom(n, n1, predicted), and
    the correct count is H + (n - predicted - (n1 - H)) = 2H + n - predicted - n1: not
    Binomial(n, 1/2) (its support has steps of 2, and its spread depends on ``predicted``)."""
    pmf = np.zeros(n + 1)
    h = np.arange(max(0, predicted + n1 - n), min(predicted, n1) + 1)
    np.add.at(pmf, 2 * h + n - predicted - n1, hypergeom.pmf(h, n, n1, predicted))
    return pmf


def pooled_accuracy_p(scores: np.ndarray, labels: np.ndarray, folds: np.ndarray) -> float:
    """The one-sided p-value of the pooled correct count of cross-fitted scores (threshold at
    0): the convolution of the folds' exact conditional laws (:func:`fold_correct_pmf`)."""
    y, pred = np.asarray(labels).astype(bool), np.asarray(scores) > 0
    correct = int((pred == y).sum())
    pmfs = [fold_correct_pmf(len(i), int(y[i].sum()), int(pred[i].sum())) for i in _strata(folds)]
    return _upper_tail(pmfs, correct)


def stratified_auc_test(scores: np.ndarray, labels: np.ndarray, folds: np.ndarray,
                        rng: np.random.Generator) -> tuple[float, float]:
    """The folds' Mann-Whitney U statistics summed, with the mean and variance of their
    within-fold permutation laws (normal, with continuity, as :func:`auc_test`), and the
    pooled AUC: the summed U over the summed pair counts."""
    y = np.asarray(labels).astype(bool)
    u = mean = var = pairs = 0.0
    for idx in _strata(folds):
        yk, n1 = y[idx], int(y[idx].sum())
        n0 = len(idx) - n1
        if n1 == 0 or n0 == 0:
            continue
        ranks = _ranks(np.asarray(scores, dtype=float)[idx], rng).astype(float) + 1.0
        u += ranks[yk].sum() - n1 * (n1 + 1) / 2
        mean += n1 * n0 / 2
        var += n1 * n0 * (len(idx) + 1) / 12
        pairs += n1 * n0
    if pairs == 0:
        return math.nan, 1.0
    return u / pairs, float(norm.sf((u - mean - 0.5) / math.sqrt(var)))


def stratified_tail_test(scores: np.ndarray, labels: np.ndarray, folds: np.ndarray, fraction: float,
                         rng: np.random.Generator, min_draws: int = 10) -> tuple[int, int, float, float]:
    """Transformed trajectories among each fold's own top ``fraction`` (the folds together
    count at least ``min_draws``), summed; the null is the convolution of the folds'
    hypergeometric laws. Returns (count, draws, expected, p)."""
    y = np.asarray(labels).astype(bool)
    strata = _strata(folds)
    per_fold = int(math.ceil(min_draws / len(strata)))
    count = draws = 0
    expected, pmfs = 0.0, []
    for idx in strata:
        n, n1 = len(idx), int(y[idx].sum())
        d = min(n, max(per_fold, int(math.ceil(fraction * n))))
        top = idx[np.argsort(_ranks(np.asarray(scores, dtype=float)[idx], rng))[n - d:]]
        count, draws = count + int(y[top].sum()), draws + d
        expected += d * n1 / n if n else 0.0
        pmfs.append(_hypergeom_pmf(n, n1, d))
    return count, draws, expected, _upper_tail(pmfs, count)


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
