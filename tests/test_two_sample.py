"""The statistics behind a verdict: exact under the null, powerful where accuracy is not."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import binom

from symsweep.verdicts.rule import ASYMMETRIC, INCONCLUSIVE, SYMMETRIC, UNDERPOWERED, cell_verdict
from symsweep.verdicts.summary_discriminator import summarise
from symsweep.verdicts.two_sample import auc_test, bonferroni_min, equivalence_p, holm, tail_test


def _null(rng, n=400):
    return rng.normal(size=n), rng.permutation(np.repeat([0, 1], n // 2))


@pytest.mark.parametrize("test", ["auc", "tail"])
def test_null_p_values_are_uniform_enough(test):
    """Under exchangeable labels P(p <= a) <= a (up to Monte-Carlo error) at a = 0.05 and 0.2."""
    rng = np.random.default_rng(0)
    ps = []
    for _ in range(600):
        s, y = _null(rng)
        ps.append(auc_test(s, y, rng)[1] if test == "auc" else tail_test(s, y, 0.05, rng)[3])
    ps = np.array(ps)
    for a in (0.05, 0.2):
        # 3 binomial standard errors above a: fails if the test is anti-conservative.
        assert (ps <= a).mean() <= a + 3 * math.sqrt(a * (1 - a) / len(ps)), (a, (ps <= a).mean())


def test_tail_finds_a_rare_blatant_difference_that_accuracy_cannot():
    """2% of the transformed class scored far above everything: accuracy barely moves, the
    tail count is overwhelming."""
    rng = np.random.default_rng(1)
    n = 2000
    y = rng.permutation(np.repeat([0, 1], n // 2))
    s = rng.normal(size=n)
    planted = rng.choice(np.flatnonzero(y == 1), 20, replace=False)
    s[planted] += 10
    acc = ((s > 0) == y).mean()
    assert abs(acc - 0.5) < 0.04
    count, draws, expected, p = tail_test(s, y, 0.01, rng)
    assert draws == 20 and count == 20 and expected == 10 and p < 1e-5


def test_ties_are_broken_at_random_not_by_label():
    """Constant scores carry no information: neither test may fire, however the labels sort."""
    rng = np.random.default_rng(2)
    y = np.repeat([0, 1], 500)  # sorted labels: a stable sort would put all 1s on top
    s = np.zeros(1000)
    assert auc_test(s, y, rng)[1] > 0.01
    assert tail_test(s, y, 0.02, rng)[3] > 0.01


def test_auc_matches_its_definition():
    rng = np.random.default_rng(3)
    s, y = rng.normal(size=300), rng.integers(0, 2, 300)
    s = s + y  # shift the transformed class
    auc, p = auc_test(s, y, rng)
    pos, neg = s[y == 1], s[y == 0]
    assert auc == pytest.approx((pos[:, None] > neg[None, :]).mean(), abs=1e-9)
    assert p < 1e-6


def test_equivalence_p_bounds_the_accuracy_from_above():
    assert equivalence_p(1000, 2000, 0.05) == pytest.approx(binom.cdf(1000, 2000, 0.55))
    assert equivalence_p(1000, 2000, 0.05) < 1e-4   # exactly at chance, n large: shown equivalent
    assert equivalence_p(948, 2000, 0.05) < 1e-4    # below chance (47.4%): nothing was found either
    assert equivalence_p(1100, 2000, 0.05) > 0.4    # at the margin's edge: not
    assert equivalence_p(55, 100, 0.05) > 0.4       # few trajectories: nothing can be shown


def test_holm_adjusts_step_down_and_keeps_nan_out_of_the_family():
    adj = holm([0.01, 0.04, math.nan, 0.03])
    assert adj[0] == pytest.approx(0.03) and adj[3] == pytest.approx(0.06) and adj[1] == pytest.approx(0.06)
    assert math.isnan(adj[2])
    assert bonferroni_min([0.01, 0.5, math.nan]) == pytest.approx(0.02)


def test_the_decision_rule():
    assert cell_verdict(0.001, 0.5, True, True, 0.01, 0.025) == ASYMMETRIC
    assert cell_verdict(0.5, 0.001, True, True, 0.01, 0.025) == SYMMETRIC
    assert cell_verdict(0.5, 0.001, True, False, 0.01, 0.025) == UNDERPOWERED  # no planted detection
    assert cell_verdict(0.5, 0.001, False, True, 0.01, 0.025) == UNDERPOWERED  # never learnt
    assert cell_verdict(0.5, 0.3, True, True, 0.01, 0.025) == INCONCLUSIVE


def test_summaries_use_real_steps_only():
    x = np.zeros((2, 4, 1), dtype=np.float32)
    x[0, :, 0] = [1, 2, 3, 99]  # 99 is padding: length 3
    x[1, :, 0] = [5, 5, 5, 5]
    out = summarise(x, np.array([3, 4]))
    assert out[0].tolist() == pytest.approx([1, 3, 2, math.sqrt(2 / 3), 1, 3])
    assert out[1].tolist() == pytest.approx([5, 5, 5, 0, 5, 4])
