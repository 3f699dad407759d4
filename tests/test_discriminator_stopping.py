"""Decisive stopping and the device the discriminator trains on, on tiny in-memory data.

Decisive stopping may end training before the step floor, but only on a cell the validation
split has already decided; a cell that looks symmetric still gets the whole floor, and the
test split is scored once, by the model training returned, and never looked at before.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.stats import beta

from symsweep.data.labelled import TEST, TRAIN, VAL, Labelled
from symsweep.data.trajectories import Trajectories
from symsweep.stages.scoring import accuracy_test, gru_scores
from symsweep.stages.spec import VerdictSpec
from symsweep.util.errors import ConfigError
from symsweep.verdicts.devices import resolve_device
from symsweep.verdicts.discriminator import (
    BUDGET,
    DECIDED,
    NO_DATA,
    PATIENCE,
    DiscriminatorConfig,
    GRUDiscriminator,
    Split,
    predict_logits,
    train,
)

GPU = torch.cuda.is_available()


def _data(rng: np.random.Generator, n: int, T: int = 8, F: int = 3, separable: bool = False):
    """Padded features, lengths and labels; class 1 carries a spike a max-pool finds at once."""
    y = rng.integers(0, 2, size=n)
    x = rng.standard_normal((n, T, F)).astype(np.float32)
    if separable:
        x[y == 1, 1, 0] += 6.0  # step 1 lies inside every trajectory (lengths >= T // 2)
    lengths = rng.integers(T // 2, T + 1, size=n)
    return x, lengths, y


def _split(rng: np.random.Generator, n: int, separable: bool = False) -> Split:
    return Split.from_numpy(*_data(rng, n, separable=separable))


def _cfg(**kw) -> DiscriminatorConfig:
    base = dict(embed_dim=4, hidden_dim=8, batch_size=16, lr=1e-2, min_steps=300, max_steps=600,
                eval_every=10, patience=50)
    return DiscriminatorConfig(**{**base, **kw})


def _labelled(x: np.ndarray, lengths: np.ndarray, y: np.ndarray, split: np.ndarray) -> Labelled:
    """The same trajectories as a Labelled dataset (rows per step, as stored)."""
    traj_id = np.repeat(np.arange(len(lengths)), lengths)
    t = np.concatenate([np.arange(L) for L in lengths]).astype(np.float32)
    cols = {f"f{j}": np.concatenate([x[i, :L, j] for i, L in enumerate(lengths)]) for j in range(x.shape[-1])}
    return Labelled(Trajectories(traj_id, t, cols), y.astype(np.int8), split.astype(np.int8))


def test_a_separable_cell_stops_as_soon_as_validation_decides_it():
    rng = np.random.default_rng(0)
    tr, va = _split(rng, 400, separable=True), _split(rng, 200, separable=True)
    cfg = _cfg()
    model, hist = train(tr, va, cfg, seed=0)
    assert hist.stop_reason == DECIDED
    assert hist.steps[-1] < cfg.min_steps  # the floor is no tax on a decided cell
    assert hist.best_step == hist.steps[-1]  # the model returned is the one that decided
    correct = round(hist.val_accuracy[-1] * len(va))
    assert cfg.decided(correct, len(va))
    assert not any(cfg.decided(round(a * len(va)), len(va)) for a in hist.val_accuracy[:-1])
    # what was returned is the model that was evaluated last
    logits = predict_logits(model, va)
    assert int(((logits > 0) == (va.y > 0.5)).sum()) == correct
    # without decisive stopping the same run trains on past the floor
    _, full = train(tr, va, _cfg(decisive=False), seed=0)
    assert full.stop_reason in (PATIENCE, BUDGET) and full.steps[-1] >= cfg.min_steps
    assert full.train_loss[: len(hist.train_loss)] == hist.train_loss  # same path until the stop


def test_a_symmetric_looking_cell_still_gets_the_whole_floor():
    rng = np.random.default_rng(1)
    tr, va = _split(rng, 200), _split(rng, 200)  # labels carry no signal
    cfg = _cfg(min_steps=200, max_steps=400, patience=20)
    _, hist = train(tr, va, cfg, seed=0)
    assert hist.stop_reason in (PATIENCE, BUDGET)
    assert hist.steps[-1] >= cfg.min_steps
    assert max(hist.val_accuracy) < 0.5 + cfg.decisive_margin + 0.1  # nothing learnt worth stopping on


def test_no_data_and_the_budget_are_told_apart():
    rng = np.random.default_rng(2)
    tr, va = _split(rng, 40), _split(rng, 20)
    assert train(tr, va, _cfg(max_steps=0), seed=0)[1].stop_reason == NO_DATA
    assert train(tr, va, _cfg(min_steps=30, max_steps=30), seed=0)[1].stop_reason == BUDGET


def _clopper_pearson_low(k: int, n: int, level: float) -> float:
    """The textbook one-sided exact lower bound: the level-quantile of Beta(k, n - k + 1)."""
    return 0.0 if k == 0 else float(beta.ppf(level, k, n - k + 1))


def test_the_stop_rule_is_an_exact_bound_bonferroni_corrected_over_the_looks():
    one = DiscriminatorConfig(max_steps=50, eval_every=50, decisive_alpha=0.01, decisive_margin=0.05)
    forty = DiscriminatorConfig(max_steps=2000, eval_every=50, decisive_alpha=0.01, decisive_margin=0.05)
    assert (one.looks, forty.looks) == (1, 40)
    assert DiscriminatorConfig(max_steps=2001, eval_every=50).looks == 41  # the last step is a look too
    n = 500
    for k in range(250, 501):
        for cfg in (one, forty):
            want = _clopper_pearson_low(k, n, cfg.decisive_alpha / cfg.looks) > 0.55
            assert cfg.decided(k, n) == want, (k, cfg.looks)
    # more looks need more evidence: some accuracy decides after one look but not among forty
    assert any(one.decided(k, n) and not forty.decided(k, n) for k in range(250, 501))
    assert not forty.decided(int(0.6 * n), n) and forty.decided(int(0.66 * n), n)
    assert not DiscriminatorConfig(decisive=False).decided(n, n)
    assert not forty.decided(0, 0)


def test_the_test_split_is_scored_once_and_never_steers_training():
    """Poison the test split with NaN: training and its stop are bit-identical to a clean run
    (nothing before the end read it), and exactly one forward pass sees it (the scoring)."""
    rng = np.random.default_rng(3)
    n = 600
    x, lengths, y = _data(rng, n, separable=True)
    split = rng.choice([TRAIN, VAL, TEST], size=n, p=[0.5, 0.2, 0.3])
    data = _labelled(x, lengths, y, split)
    cfg = _cfg()
    clean_logits, clean = gru_scores(x, lengths, data, cfg, seed=4)
    poisoned = x.copy()
    poisoned[split == TEST] = np.nan
    seen: list[int] = []

    def count_poisoned(module, args, output):
        if isinstance(module, GRUDiscriminator) and torch.isnan(args[0]).any():
            seen.append(args[0].shape[0])

    handle = torch.nn.modules.module.register_module_forward_hook(count_poisoned)
    try:
        logits, hist = gru_scores(poisoned, lengths, data, cfg, seed=4)
    finally:
        handle.remove()
    assert seen == [int((split == TEST).sum())]  # one pass, all the test trajectories at once
    assert np.isnan(logits).all() and np.isfinite(clean_logits).all()
    assert (hist.train_loss, hist.val_loss, hist.steps, hist.stop_reason) == (
        clean.train_loss, clean.val_loss, clean.steps, clean.stop_reason)
    assert clean.stop_reason == DECIDED
    # the decided model also decides the untouched test split
    result = accuracy_test(clean_logits, y[split == TEST], VerdictSpec())
    assert result.verdict == "asymmetric" and result.accuracy > 0.55


# ---------------------------------------------------------------------- the device


def test_auto_takes_a_gpu_when_torch_sees_one_and_the_cpu_otherwise():
    assert resolve_device("auto") == torch.device("cuda" if GPU else "cpu")
    assert resolve_device("cpu") == resolve_device(" CPU ") == torch.device("cpu")


@pytest.mark.skipif(GPU, reason="needs a machine without a GPU")
def test_cuda_without_a_gpu_is_a_clear_error_naming_the_field():
    for name in ("cuda", "cuda:0"):
        with pytest.raises(ConfigError, match=r"discriminator\.device=cuda.*no GPU.*discriminator\.device=auto"):
            resolve_device(name)


def test_an_unknown_device_is_an_error_naming_the_choices():
    with pytest.raises(ConfigError, match=r"discriminator\.device must be one of auto, cpu, cuda"):
        resolve_device("gpu")
    with pytest.raises(ConfigError, match=r"cuda:N with N a number"):
        resolve_device("cuda:x")


def test_splits_live_on_the_device_they_are_built_for_and_training_follows_them():
    rng = np.random.default_rng(5)
    x, lengths, y = _data(rng, 30)
    device = resolve_device("auto")
    s = Split.from_numpy(x, lengths, y, device)
    assert {s.x.device.type, s.mask.device.type, s.y.device.type} == {device.type}
    assert s.padded == (not bool((lengths == lengths.max()).all()))
    full = Split.from_numpy(x, np.full(30, 8), y, device)
    assert not full.padded
    # a padded split's logits are those of each trajectory alone (the mask is applied), and an
    # unpadded one's need no mask at all
    model = GRUDiscriminator(3)
    one = [predict_logits(model, Split.from_numpy(x[i : i + 1, : lengths[i]], lengths[i : i + 1], y[i : i + 1], device))
           for i in range(5)]
    torch.testing.assert_close(predict_logits(model, Split.from_numpy(x[:5], lengths[:5], y[:5], device)), torch.cat(one))
    model, hist = train(s, Split.from_numpy(x, lengths, y, device), _cfg(max_steps=20), seed=0)
    assert next(model.parameters()).device.type == device.type and hist.device.startswith(device.type)
    with pytest.raises(ValueError, match="move both"):
        train(s, Split.from_numpy(x, lengths, y, "meta"), _cfg(max_steps=20), seed=0)


def test_an_explicit_device_trains_the_same_model_as_auto():
    """On a CPU-only machine auto is the CPU, so the results are identical; where a GPU is
    there, the two agree within the verdict's interval (the same seed, batches and weights)."""
    rng = np.random.default_rng(6)
    n = 600
    x, lengths, y = _data(rng, n, separable=True)
    split = rng.choice([TRAIN, VAL, TEST], size=n, p=[0.5, 0.2, 0.3])
    data = _labelled(x, lengths, y, split)
    on_cpu, h_cpu = gru_scores(x, lengths, data, _cfg(device="cpu"), seed=1)
    on_auto, h_auto = gru_scores(x, lengths, data, _cfg(device="auto"), seed=1)
    assert h_cpu.device == "cpu"
    labels = y[split == TEST]
    a, b = (accuracy_test(s, labels, VerdictSpec()) for s in (on_cpu, on_auto))
    if not GPU:
        assert np.array_equal(on_cpu, on_auto) and h_cpu.train_loss == h_auto.train_loss
    assert a.verdict == b.verdict and b.ci_low <= a.accuracy <= b.ci_high
