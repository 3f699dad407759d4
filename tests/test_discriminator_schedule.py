"""The discriminator's step-budgeted schedule and its ``learned`` flag, on tiny in-memory data."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from symsweep.verdicts.discriminator import DiscriminatorConfig, History, Split, train


def _split(rng: np.random.Generator, n: int, T: int = 8, F: int = 3, separable: bool = False) -> Split:
    y = rng.integers(0, 2, size=n)
    x = rng.standard_normal((n, T, F)).astype(np.float32)
    if separable:  # class 1 has one large spike in feature 0: a max-pool finds it at once
        x[y == 1, 1, 0] += 6.0  # step 1 is inside every trajectory (lengths >= T // 2)
    lengths = rng.integers(T // 2, T + 1, size=n)
    return Split.from_numpy(x, lengths, y)


def _cfg(**kw) -> DiscriminatorConfig:
    base = dict(embed_dim=4, hidden_dim=8, batch_size=16, min_steps=60, max_steps=200, eval_every=10, patience=20)
    return DiscriminatorConfig(**{**base, **kw})


def test_the_floor_holds_on_tiny_data():
    """12 trajectories are one batch an epoch: an epoch budget would give a handful of steps;
    the step floor gives min_steps whatever the validation loss does."""
    rng = np.random.default_rng(0)
    tr, va = _split(rng, 12), _split(rng, 6)
    _, hist = train(tr, va, _cfg(min_steps=60, patience=1), seed=0)
    assert hist.steps[-1] >= 60
    assert hist.steps == sorted(hist.steps) and hist.steps[0] == 10
    assert len(hist.train_loss) == len(hist.val_loss) == len(hist.val_accuracy) == len(hist.steps)


def test_max_steps_caps_the_run_and_the_floor():
    rng = np.random.default_rng(1)
    tr, va = _split(rng, 40), _split(rng, 10)
    _, hist = train(tr, va, _cfg(min_steps=500, max_steps=25, eval_every=10), seed=0)
    assert hist.steps == [10, 20, 25]  # the last step is always evaluated


def test_patience_stops_after_the_floor():
    rng = np.random.default_rng(2)
    tr, va = _split(rng, 40), _split(rng, 40)
    _, hist = train(tr, va, _cfg(min_steps=30, max_steps=10_000, patience=20, lr=0.0), seed=0)
    # lr 0: the validation loss never improves on the untrained model's (best_step 0), so the
    # run stops at the first evaluation at or after the floor.
    assert hist.best_step == 0 and hist.steps[-1] == 30


def test_same_seed_same_model_and_history():
    rng = np.random.default_rng(3)
    tr, va = _split(rng, 50, separable=True), _split(rng, 20, separable=True)
    m1, h1 = train(tr, va, _cfg(), seed=7)
    m2, h2 = train(tr, va, _cfg(), seed=7)
    assert h1.train_loss == h2.train_loss and h1.val_loss == h2.val_loss and h1.best_step == h2.best_step
    for a, b in zip(m1.state_dict().values(), m2.state_dict().values(), strict=True):
        assert torch.equal(a, b)
    _, h3 = train(tr, va, _cfg(), seed=8)
    assert h3.train_loss != h1.train_loss


def test_learned_is_false_without_updates_on_noise():
    rng = np.random.default_rng(4)
    tr, va = _split(rng, 64), _split(rng, 32)
    _, hist = train(tr, va, _cfg(lr=0.0), seed=0)
    assert math.isfinite(hist.initial_loss) and hist.chance_loss == pytest.approx(
        -(tr.y.mean() * math.log(tr.y.mean()) + (1 - tr.y.mean()) * math.log(1 - tr.y.mean())).item(), rel=1e-5)
    assert not hist.learned


def test_learned_is_true_on_a_separable_toy_set():
    rng = np.random.default_rng(5)
    tr, va = _split(rng, 128, separable=True), _split(rng, 64, separable=True)
    # decisive stopping off: this asks whether the loss left chance, not when the cell was decided
    model, hist = train(tr, va, _cfg(lr=1e-2, min_steps=150, max_steps=300, decisive=False), seed=0)
    assert hist.learned
    assert hist.best_step > 0 and max(hist.val_accuracy) > 0.9


def test_learned_rule_edges():
    assert not History().learned  # no steps at all
    h = History(train_loss=[0.6928], initial_loss=0.75, chance_loss=0.693)
    assert not h.learned  # only shrank the initial logits toward the constant guess
    h.train_loss.append(0.6)
    assert h.learned
    # the tolerance is a noise bound: a symmetric cell that fits only noise, 0.005 nats below
    # chance (CartPole's cells), has learned; 0.0005 below does not, nor does the old bar pass it
    assert History(train_loss=[0.6931 - 0.005], initial_loss=0.6996, chance_loss=0.6931).learned
    assert not History(train_loss=[0.6931 - 0.0005], initial_loss=0.6996, chance_loss=0.6931).learned
    assert not History(train_loss=[0.6931 - 0.005], initial_loss=0.6996, chance_loss=0.6931,
                       learned_tol=0.01).learned


def test_crop_windows_lie_inside_each_trajectory():
    from symsweep.verdicts.discriminator import crop_batch, crop_windows

    lengths = torch.tensor([1, 2, 5, 9, 10, 10])
    mask = torch.arange(10)[None, :] < lengths[:, None]
    gen = torch.Generator().manual_seed(0)
    for crop in (0.1, 0.5, 0.99, 1.0):
        for _ in range(50):
            start, width = crop_windows(mask, crop, gen)
            assert torch.equal(width, torch.clamp(torch.ceil(crop * lengths.double()).long(), min=1))
            assert (start >= 0).all() and (start + width <= lengths).all()
    # the gathered window is the trajectory's own steps start .. start + width - 1, shifted to 0
    x = torch.arange(6 * 10, dtype=torch.float32).reshape(6, 10, 1).expand(-1, -1, 2).contiguous()
    g1, g2 = torch.Generator().manual_seed(3), torch.Generator().manual_seed(3)
    start, width = crop_windows(mask, 0.5, g1)
    xc, mc = crop_batch(x, mask, 0.5, g2)
    assert mc.shape == (6, int(width.max())) and torch.equal(mc.sum(dim=1), width)
    for i in range(6):
        w, s = int(width[i]), int(start[i])
        assert torch.equal(xc[i, :w], x[i, s : s + w])


def test_crop_default_reproduces_the_old_losses_and_crop_changes_them():
    rng = np.random.default_rng(6)
    tr, va = _split(rng, 50, separable=True), _split(rng, 20, separable=True)
    _, h0 = train(tr, va, _cfg(), seed=7)
    _, h1 = train(tr, va, _cfg(crop=0.0, diffs=False), seed=7)
    assert h0.train_loss == h1.train_loss and h0.val_loss == h1.val_loss
    # the first losses the loop gave before these options existed (this toy set, seed 7; exact
    # on the machine that recorded them, rel 1e-6 leaves room for another CPU's float order)
    assert h0.train_loss[:3] == pytest.approx([0.645046865940094, 0.6046127170324326, 0.5861808061599731],
                                              rel=1e-6, abs=0)
    _, h2 = train(tr, va, _cfg(crop=0.5), seed=7)
    _, h3 = train(tr, va, _cfg(crop=0.5), seed=7)
    assert h2.train_loss != h0.train_loss and h2.train_loss == h3.train_loss  # deterministic


def test_diffs_are_the_exact_step_differences():
    from symsweep.verdicts.inputs import with_diffs

    rng = np.random.default_rng(7)
    x = rng.standard_normal((4, 6, 3)).astype(np.float32)
    lengths = np.array([6, 3, 1, 5])
    out = with_diffs(x, lengths)
    assert out.shape == (4, 6, 6) and out.dtype == x.dtype
    assert np.array_equal(out[..., :3], x)
    for i, L in enumerate(lengths):
        assert np.array_equal(out[i, 0, 3:], np.zeros(3, np.float32))
        for t in range(1, 6):
            want = x[i, t] - x[i, t - 1] if t < L else np.zeros(3, np.float32)
            assert np.array_equal(out[i, t, 3:], want)


def test_static_features_are_the_per_trajectory_constants():
    from symsweep.verdicts.inputs import gru_inputs, static_features

    rng = np.random.default_rng(8)
    x = rng.standard_normal((5, 7, 4))
    lengths = np.array([7, 2, 1, 5, 7])
    x[:, :, 1] = rng.standard_normal((5, 1))  # constant within each trajectory, not across them
    x[:, :, 3] = 2.0
    x[3, 6, 2] = x[3, 0, 2] = 9.0  # feature 2 varies ...
    x[:, :, 2] = x[:, :1, 2]
    x[3, 4, 2] = 1.0  # ... only inside trajectory 3
    x[1, 5, 1] = 7.0  # padding of trajectory 1 does not count
    assert static_features(x, lengths).tolist() == [False, True, False, True]
    out = gru_inputs(x, lengths, drop_static=True, diffs=True)
    assert out.shape == (5, 7, 4) and np.array_equal(out[..., :2], x[..., [0, 2]])
    assert np.array_equal(gru_inputs(x, lengths), x)
