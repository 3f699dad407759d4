"""Wilson interval, exact binomial tail, and the three-way verdict."""

from __future__ import annotations

import math
from fractions import Fraction
from statistics import NormalDist

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from symsweep.verdicts.rule import (
    ASYMMETRIC,
    INCONCLUSIVE,
    SYMMETRIC,
    binomial_sf,
    decide,
    wilson_interval,
)

SETTINGS = settings(max_examples=80, deadline=None)


def _z(confidence: float) -> float:
    return NormalDist().inv_cdf(0.5 + confidence / 2)


@pytest.mark.parametrize(
    "correct,n,lo,hi",
    [
        (50, 100, 0.4038, 0.5962),
        (1000, 2000, 0.4781, 0.5219),
        (8, 10, 0.4902, 0.9433),
        (55, 100, 0.4524, 0.6438),
        (1, 10, 0.0179, 0.4042),
    ],
)
def test_wilson_known_values(correct, n, lo, hi):
    got = wilson_interval(correct, n)
    assert got == pytest.approx((lo, hi), abs=1e-4)


@pytest.mark.parametrize("n", [1, 10, 100, 2000])
def test_wilson_extremes_closed_form(n):
    z2 = _z(0.95) ** 2
    lo, hi = wilson_interval(0, n)
    # the bound that should be exactly 0 (or 1) is only so up to float rounding
    assert lo == pytest.approx(0.0, abs=1e-15) and hi == pytest.approx(z2 / (n + z2), rel=1e-12)
    lo, hi = wilson_interval(n, n)
    assert hi == pytest.approx(1.0, abs=1e-15) and lo == pytest.approx(n / (n + z2), rel=1e-12)


def test_wilson_no_data():
    assert wilson_interval(0, 0) == (0.0, 1.0)


@SETTINGS
@given(n=st.integers(1, 5000), data=st.data())
def test_wilson_properties(n, data):
    k = data.draw(st.integers(0, n))
    lo, hi = wilson_interval(k, n)
    assert 0.0 <= lo <= k / n + 1e-15 and k / n - 1e-15 <= hi <= 1.0
    # symmetric under k -> n - k
    lo2, hi2 = wilson_interval(n - k, n)
    assert lo2 == pytest.approx(1 - hi, abs=1e-12) and hi2 == pytest.approx(1 - lo, abs=1e-12)
    # a higher confidence gives a wider interval
    lo99, hi99 = wilson_interval(k, n, confidence=0.99)
    assert lo99 <= lo + 1e-15 and hi99 >= hi - 1e-15


def test_binomial_sf_exact_small_cases():
    assert binomial_sf(8, 10) == pytest.approx(56 / 1024, rel=1e-12)
    assert binomial_sf(0, 10) == 1.0
    assert binomial_sf(-3, 10) == 1.0
    assert binomial_sf(11, 10) == 0.0
    assert binomial_sf(10, 10) == pytest.approx(1 / 1024, rel=1e-12)
    assert binomial_sf(1, 1) == pytest.approx(0.5)
    assert binomial_sf(5, 10) == pytest.approx(638 / 1024, rel=1e-12)
    assert binomial_sf(0, 0) == 1.0
    assert binomial_sf(1, 0) == 0.0


@SETTINGS
@given(n=st.integers(1, 300), data=st.data())
def test_binomial_sf_matches_exact_sum(n, data):
    k = data.draw(st.integers(0, n + 2))
    exact = Fraction(sum(math.comb(n, i) for i in range(max(k, 0), n + 1)), 2**n)
    got = binomial_sf(k, n)
    assert got == pytest.approx(float(exact), rel=1e-9, abs=1e-300)
    if 1 <= k <= n:
        # P(X >= k) + P(X >= n - k + 1) = 1 by symmetry of Binomial(n, 1/2)
        assert got + binomial_sf(n - k + 1, n) == pytest.approx(1.0, abs=1e-9)


def test_binomial_sf_large_n_is_finite():
    p = binomial_sf(6000, 10000)
    assert 0.0 < p < 1e-80
    assert binomial_sf(5000, 10000) == pytest.approx(float(Fraction(1, 2) + Fraction(math.comb(10000, 5000), 2**10001)), rel=1e-9)


@pytest.mark.parametrize(
    "correct,n,verdict",
    [
        (1000, 2000, SYMMETRIC),
        (1010, 2000, SYMMETRIC),
        (5000, 10000, SYMMETRIC),
        (1200, 2000, ASYMMETRIC),
        (2000, 2000, ASYMMETRIC),
        (95, 100, ASYMMETRIC),
        (55, 100, INCONCLUSIVE),
        (5, 10, INCONCLUSIVE),
        (40, 100, INCONCLUSIVE),  # below chance: not a significant win, not tight enough to be symmetric
        (0, 0, INCONCLUSIVE),
    ],
)
def test_decide_clear_cases(correct, n, verdict):
    r = decide(correct, n)
    assert r.verdict == verdict
    assert r.n == n and r.correct == correct
    if n:
        assert r.accuracy == correct / n
        assert (r.ci_low, r.ci_high) == wilson_interval(correct, n)
        assert r.p_value == binomial_sf(correct, n)
    else:
        assert math.isnan(r.accuracy)


def test_decide_margin_and_alpha_matter():
    # 1100/2000 = 55%: outside the default margin, and clearly significant
    assert decide(1100, 2000).verdict == ASYMMETRIC
    # with a wide margin the same counts are symmetric
    assert decide(1100, 2000, margin=0.1).verdict == SYMMETRIC
    # a borderline win that passes alpha=0.05 but not alpha=0.01
    r = decide(58, 100)
    assert 0.01 < r.p_value < 0.1
    assert r.verdict == INCONCLUSIVE
    assert decide(58, 100, alpha=0.1).verdict == ASYMMETRIC


def test_to_dict():
    d = decide(1000, 2000).to_dict()
    assert set(d) == {"n", "correct", "accuracy", "ci_low", "ci_high", "p_value", "verdict"}
    assert d["verdict"] == SYMMETRIC
