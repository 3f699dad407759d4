"""Cross-fitted tests (``data.folds``): folds balanced per label, chained (fold k scored by a
model trained on folds before it alone), and the pooled statistics exact under the null."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np
import pytest
from omegaconf import open_dict

from symsweep.data.labelled import TEST, TRAIN, UNUSED, VAL, Labelled, assign_folds, fold_split
from symsweep.data.trajectories import Trajectories
from symsweep.stages.discriminate import FOLD_LOOK_SHARE, score_cell
from symsweep.stages.scoring import fold_parts
from symsweep.stages.sensitivity import sensitivity_key
from symsweep.stages.spec import (
    AUTO_FOLDS,
    CROSS_FIT_FOLDS,
    SINGLE_SPLIT_FROM,
    TestSpec,
    VerdictSpec,
    with_folds,
)
from symsweep.sweep.systems import resolve_cell
from symsweep.util.errors import ConfigError
from symsweep.verdicts.discriminator import DiscriminatorConfig
from symsweep.verdicts.summary_discriminator import TreesConfig
from symsweep.verdicts.two_sample import (
    auc_test,
    fold_correct_pmf,
    pooled_accuracy_p,
    stratified_auc_test,
    stratified_tail_test,
    tail_test,
)
from tests.helpers.config import compose_config


def _labels(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.permutation(np.repeat(np.array([0, 1], dtype=np.int8), n // 2))


@pytest.mark.parametrize("n, k", [(2000, 3), (2000, 5), (101, 4)])
def test_folds_hold_each_label_in_equal_shares(n, k):
    y = _labels(np.random.default_rng(0), n)
    fold = assign_folds(y, k, np.random.default_rng(1))
    assert set(np.unique(fold)) == set(range(k))
    for label in (0, 1):
        counts = np.bincount(fold[y == label], minlength=k)
        assert counts.max() - counts.min() <= 1
    sizes = np.bincount(fold, minlength=k)
    assert sizes.max() - sizes.min() <= 1
    assert np.array_equal(fold, assign_folds(y, k, np.random.default_rng(1)))  # the seed decides it


def test_one_fold_is_no_partition():
    y = _labels(np.random.default_rng(0), 10)
    assert not assign_folds(y, 1, np.random.default_rng(0)).any()


def test_a_fold_split_tests_on_the_fold_trains_on_earlier_folds_and_leaves_later_ones_unused():
    y = _labels(np.random.default_rng(0), 900)
    fold = assign_folds(y, 3, np.random.default_rng(1))
    split = fold_split(fold, y, 1, 1 / 6, np.random.default_rng(2))
    assert np.array_equal(split == TEST, fold == 1)
    assert (split[fold == 2] == UNUSED).all()
    for label in (0, 1):
        pool = (fold == 0) & (y == label)
        assert (split[pool] == VAL).sum() == round(pool.sum() / 6)
    assert ((split == TRAIN) | (split == VAL))[fold == 0].all()


def test_the_pooled_count_of_a_memorising_learner_keeps_its_exact_law():
    """A 1-nearest-neighbour learner on pure noise (the GRU's overfitting, taken to its end).
    Trained on all other folds, its folds' counts covary through the shared neighbours and the
    pooled p-value fires far above its level; chained, it stays exact."""
    rng = np.random.default_rng(11)
    n, K, reps, fired, fired_all = 120, 3, 1500, [], []
    for _ in range(reps):
        x, y = rng.normal(size=(n, 1)), _labels(rng, n)
        fold = assign_folds(y, K, rng)
        for chained, out in ((True, fired), (False, fired_all)):
            scores, mask = np.zeros(n), fold > 0 if chained else np.ones(n, dtype=bool)
            for k in (range(1, K) if chained else range(K)):
                train = fold < k if chained else fold != k
                test = np.flatnonzero(fold == k)
                nearest = np.abs(x[test] - x[train].T).argmin(axis=1)
                scores[test] = np.where(y[train][nearest] == 1, 1.0, -1.0)
            out.append(pooled_accuracy_p(scores[mask], y[mask], fold[mask]) <= 0.05)
    bound = 0.05 + 3 * math.sqrt(0.05 * 0.95 / reps)
    assert np.mean(fired) <= bound, np.mean(fired)
    assert np.mean(fired_all) > bound, np.mean(fired_all)  # the scheme this replaced


@pytest.mark.parametrize("n, n1, predicted", [(6, 3, 2), (7, 3, 5), (8, 4, 0), (5, 2, 5)])
def test_the_fold_count_law_is_the_exact_law_of_a_uniform_labelling(n, n1, predicted):
    """Enumerate every placement of the n1 transformed labels against fixed predictions."""
    pred = np.arange(n) < predicted
    counts = np.zeros(n + 1)
    for ones in itertools.combinations(range(n), n1):
        y = np.zeros(n, dtype=bool)
        y[list(ones)] = True
        counts[int((pred == y).sum())] += 1
    assert np.allclose(fold_correct_pmf(n, n1, predicted), counts / counts.sum())


def test_the_pooled_accuracy_law_is_not_the_binomial():
    """Half the fold called transformed: the count moves in steps of two, and P(all right) is
    1 / C(n, n/2), not 2^-n."""
    pmf = fold_correct_pmf(4, 2, 2)
    assert pmf[4] == pytest.approx(1 / 6) and pmf[3] == 0.0


def test_pooled_accuracy_p_is_uniform_enough_under_the_null():
    rng = np.random.default_rng(0)
    ps = []
    for _ in range(1500):
        y = _labels(rng, 300)
        fold = assign_folds(y, 3, rng)
        # Each fold's model leans its own way (a share of its scores above zero).
        lean = rng.uniform(-1, 1, size=3)
        ps.append(pooled_accuracy_p(rng.normal(size=300) + lean[fold], y, fold))
    ps = np.array(ps)
    for a in (0.01, 0.05, 0.2):
        assert (ps <= a).mean() <= a + 3 * math.sqrt(a * (1 - a) / len(ps)), (a, (ps <= a).mean())


@pytest.mark.parametrize("test", ["auc", "tail"])
def test_stratified_statistics_are_uniform_enough_under_the_null(test):
    rng = np.random.default_rng(1)
    ps = []
    for _ in range(600):
        y = _labels(rng, 400)
        fold = assign_folds(y, 4, rng)
        s = rng.normal(size=400) * np.array([1.0, 10.0, 0.1, 3.0])[fold] + np.array([0.0, 5.0, -2.0, 1.0])[fold]
        ps.append(stratified_auc_test(s, y, fold, rng)[1] if test == "auc" else stratified_tail_test(s, y, fold, 0.05, rng)[3])
    ps = np.array(ps)
    for a in (0.05, 0.2):
        assert (ps <= a).mean() <= a + 3 * math.sqrt(a * (1 - a) / len(ps)), (a, (ps <= a).mean())


def test_one_stratum_is_the_unstratified_test():
    rng = np.random.default_rng(2)
    y = _labels(rng, 500)
    s = rng.normal(size=500) + 0.2 * y
    one = np.zeros(500, dtype=np.int64)
    auc, p = stratified_auc_test(s, y, one, np.random.default_rng(3))
    auc0, p0 = auc_test(s, y, np.random.default_rng(3))
    assert auc == pytest.approx(auc0) and p == pytest.approx(p0, rel=1e-9)
    assert stratified_tail_test(s, y, one, 0.02, np.random.default_rng(4))[:3] == tail_test(s, y, 0.02, np.random.default_rng(4))[:3]


def test_stratified_statistics_ignore_each_folds_scale():
    """A fold's model may score on any scale: only the order within a fold counts."""
    rng = np.random.default_rng(5)
    y = _labels(rng, 600)
    fold = assign_folds(y, 3, rng)
    s = rng.normal(size=600) + 0.3 * y
    moved = np.where(fold == 1, 100 * s + 50, s)
    assert stratified_auc_test(s, y, fold, np.random.default_rng(6)) == stratified_auc_test(moved, y, fold, np.random.default_rng(6))
    assert stratified_tail_test(s, y, fold, 0.05, np.random.default_rng(7)) == \
        stratified_tail_test(moved, y, fold, 0.05, np.random.default_rng(7))


def test_the_stratified_tail_finds_a_rare_blatant_difference():
    rng = np.random.default_rng(8)
    y = _labels(rng, 2000)
    fold = assign_folds(y, 5, rng)
    s = rng.normal(size=2000) + np.arange(5)[fold]  # every fold's model on its own offset
    s[rng.permutation(np.flatnonzero(y == 1))[:20]] += 10.0
    count, draws, expected, p = stratified_tail_test(s, y, fold, 0.01, rng)
    assert draws == 20 and expected == pytest.approx(10.0, abs=0.5) and count >= 18 and p < 1e-4


# ---------------------------------------------------------------------- the cross-fitted cell


def _cell_data(rng: np.random.Generator, n: int, shift: float, T: int = 6, F: int = 2):
    y = _labels(rng, n)
    x = rng.standard_normal((n, T, F)).astype(np.float32)
    x[y == 1, :, 0] += shift
    lengths = np.full(n, T)
    traj_id = np.repeat(np.arange(n), T)
    t = np.tile(np.arange(T), n).astype(np.float32)
    cols = {f"f{j}": x[:, :, j].reshape(-1) for j in range(F)}
    return x, lengths, Labelled(Trajectories(traj_id, t, cols), y, np.zeros(n, dtype=np.int8))


def _spec(folds: int, decisive: bool = True) -> TestSpec:
    disc = DiscriminatorConfig(embed_dim=4, hidden_dim=8, batch_size=32, lr=1e-2, min_steps=40, max_steps=80,
                               eval_every=20, patience=20, decisive=decisive)
    return TestSpec(discriminator=disc, verdict=VerdictSpec(), initial_state=False, seed=3, folds=folds,
                    trees=TreesConfig(max_iter=30))


def test_every_later_fold_is_scored_once_by_a_model_that_saw_only_earlier_folds():
    x, lengths, data = _cell_data(np.random.default_rng(0), 300, shift=0.0)
    result = score_cell(x, lengths, data, _spec(3, decisive=False))
    assert result.folds_scored == 2 and len(result.fold_histories) == 2
    assert all(d.result.n == 200 for d in result.discriminators)  # folds 1 and 2: (K - 1) N / K
    fold, parts = fold_parts(data, 3, 1 / 6, 3)
    assert [k for k, _ in parts] == [1, 2]
    for k, part in parts:
        assert np.array_equal(part.split == TEST, fold == k)
        assert np.isin(part.split[fold < k], (TRAIN, VAL)).all() and (part.split[fold > k] == UNUSED).all()
    assert result.look_factor == 1.0


def test_a_blatant_cell_is_decided_on_its_first_scored_fold_and_pays_for_the_look():
    x, lengths, data = _cell_data(np.random.default_rng(1), 600, shift=3.0)
    result = score_cell(x, lengths, data, _spec(4))
    assert result.folds_scored == 1
    assert result.look_factor == pytest.approx(2 / FOLD_LOOK_SHARE)
    assert result.discriminators[0].result.n == 150
    assert result.p_asymmetry < 0.01


def test_a_null_cell_runs_every_fold_and_its_pooled_p_pays_the_looks_share():
    x, lengths, data = _cell_data(np.random.default_rng(2), 300, shift=0.0)
    result = score_cell(x, lengths, data, _spec(3))
    assert result.folds_scored == 2
    assert result.look_factor == pytest.approx(1 / (1 - FOLD_LOOK_SHARE))


def test_two_folds_are_one_look_at_half_the_data():
    x, lengths, data = _cell_data(np.random.default_rng(3), 300, shift=0.0)
    result = score_cell(x, lengths, data, _spec(2))
    assert result.folds_scored == 1 and result.look_factor == 1.0
    assert result.discriminators[0].result.n == 150


@pytest.mark.parametrize("folds", ["0", "2.5", "true", "automatic"])
def test_a_bad_folds_setting_is_refused_before_any_work(tmp_path, folds):
    with pytest.raises(ConfigError, match="data.folds"):
        resolve_cell(compose_config(f"paths.data={tmp_path}", f"data.folds={folds}"))


def test_folds_one_keeps_the_single_split_cell_key(tmp_path):
    """A config from before ``data.folds`` existed names the same cells as folds=1."""
    before = compose_config(f"paths.data={tmp_path}")
    with open_dict(before):
        del before.data["folds"]
    plain = resolve_cell(before)
    assert resolve_cell(compose_config(f"paths.data={tmp_path}", "data.folds=1")).key == plain.key
    assert resolve_cell(compose_config(f"paths.data={tmp_path}", "data.folds=3")).key != plain.key


def test_auto_folds_cross_fit_small_datasets_and_split_large_ones(tmp_path):
    spec = resolve_cell(compose_config(f"paths.data={tmp_path}", "data.folds=auto")).test
    assert spec.folds == AUTO_FOLDS
    assert with_folds(spec, 2000).folds == CROSS_FIT_FOLDS
    assert with_folds(spec, SINGLE_SPLIT_FROM).folds == 1
    assert with_folds(replace(spec, folds=5), 100).folds == 5  # a number is taken as given


def test_the_planted_controls_key_names_the_fold_scheme(tmp_path):
    """A control computed on one split must not be reused for another."""
    spec = resolve_cell(compose_config(f"paths.data={tmp_path}", "data.folds=1"))
    keys = {sensitivity_key(spec.sensitivity, replace(spec.test, folds=k), None) for k in (1, 3, AUTO_FOLDS)}
    assert len(keys) == 3
