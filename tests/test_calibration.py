"""Calibration of the decision rule on billiard, through the real stages (rollout, labels, both
discriminators, every statistic).

Under the identity transform the null holds exactly, so the rate of "asymmetric" over seeds
is the rule's false-positive rate: it must not exceed alpha. The count over a fixed set of
seeds is Binomial(seeds, rate); the test fails when it lies above the 99.9% quantile of
Binomial(seeds, a) at a = alpha and at two looser levels, where a miscalibrated rule (a
statistic that ignores ties, a Holm or Bonferroni step left out) would show first. The
oracle cell (C3: the walls turn by 30 degrees) must be detected on every seed.

The sizes are small so the test runs in CI; the p-values are valid at any size and training
budget, because every statistic is computed on a held-out split. The full-size rate is
measured by ``benchmarks/calibration.py`` and reported in docs/verdicts.md.
"""

from __future__ import annotations

import pytest
from scipy.stats import binom

from symsweep.stages.discriminate import run_tests
from symsweep.stages.rollout import ensure_trajectories
from symsweep.stages.transform import ensure_labelled, read_labelled
from symsweep.sweep.systems import resolve_cell
from tests.helpers.config import compose_config

pytestmark = pytest.mark.slow

SEEDS = 20
SMALL = ["data.n_traj=400", "env.sim.horizon=16", "data.rollout_workers=1", "control.initial_state=false",
         "discriminator.min_steps=100", "discriminator.max_steps=200"]


def _cell(tmp_path, seed: int, transform: str, *overrides: str):
    cfg = compose_config(f"seed={seed}", f"transform={transform}", f"paths.data={tmp_path}", *SMALL, *overrides)
    spec = resolve_cell(cfg)
    rollout = ensure_trajectories(spec.source)
    data = read_labelled(ensure_labelled(spec.labels, rollout, spec.source.key), spec.labels.schema)
    return run_tests(data, spec.labels.schema, spec.test), spec.test.verdict.alpha


@pytest.mark.parametrize("folds", [1, 3])
def test_identity_false_asymmetric_rate_is_at_most_alpha(tmp_path, folds):
    """Cross-fitted too: the folds share training data, and this is where that would show."""
    results = [_cell(tmp_path, seed, "identity", f"data.folds={folds}") for seed in range(SEEDS)]
    alpha = results[0][1]
    p = [r.p_asymmetry for r, _ in results]
    for level in (alpha, 0.05, 0.2):
        fired = sum(x < level for x in p)
        bound = binom.ppf(0.999, SEEDS, level)
        assert fired <= bound, f"{fired} of {SEEDS} identity cells had p < {level} (bound {bound:.0f}): {sorted(p)[:5]}"


def test_the_oracle_asymmetry_is_detected_on_every_seed(tmp_path):
    for seed in range(3):
        # The full 64-step episodes: in 16 steps too few trajectories reach a wall.
        result, alpha = _cell(tmp_path, seed, "c3", "env.sim.horizon=64")
        assert result.p_asymmetry < alpha, (seed, result.test)
