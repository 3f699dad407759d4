"""The paper's GRU discriminator and its training loop.

Architecture (every size configurable): Linear(n_features -> 8), GRU(8 -> 32, one layer),
max-pool over time ignoring padding, Linear(32 -> 1) giving a logit.

Training keeps the whole dataset as padded tensors in memory, on the device it trains on,
and slices mini-batches by index: for sequences this short, a per-sample DataLoader costs
more than the GRU itself. Because the GRU is causal, padding after a sequence's end never
changes its earlier outputs, so masking the max-pool is all that variable lengths need (no
packing). Nothing in a training step waits for the device: the loss is summed where it is
computed and read once per evaluation, so a GPU never idles on a host round trip.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn

from symsweep.util.errors import TrainingError
from symsweep.verdicts.rule import lower_bound

#: The default ``learned_tol``: how far below chance some train loss must go (History.learned).
LEARNED_TOL = 0.001

#: Why training stopped (``History.stop_reason``).
DECIDED = "decided"  # the validation accuracy was shown above 0.5 + decisive_margin
PATIENCE = "patience"  # after the floor, no new best validation loss for ``patience`` steps
BUDGET = "max_steps"  # the step budget ran out
NO_DATA = "no_data"  # nothing to train on (an empty train split, or max_steps 0)

#: Settings that decide where and how fast a discriminator trains, not what it learns: left out
#: of the cache keys, so a cell run on a GPU or with more threads reuses the CPU's results.
RUNTIME_ONLY = ("num_threads", "device")


@dataclass
class DiscriminatorConfig:
    """Sizes, optimiser and the training schedule, which is counted in gradient steps.

    An epoch-based budget gives a small dataset few steps (1,052 trajectories at batch 128 is
    9 steps an epoch), so training stopped before it found a signal a threshold finds. Steps
    give every dataset the same floor: training runs at least ``min_steps`` (capped by
    ``max_steps``), evaluates the validation split every ``eval_every`` steps, and after the
    floor stops once ``patience`` steps have passed without a new best validation loss. The
    model returned is the one with the best validation loss (the untrained model included).

    The floor protects a cell that looks symmetric (issue 12: the matched translation sat at
    chance for 120 steps, then learnt). It is no tax on a cell already decided: with
    ``decisive`` on, training stops at the first evaluation whose validation accuracy is shown
    above ``0.5 + decisive_margin`` by an exact one-sided bound, and that model is returned.
    Each evaluation is one look; the bound's level is ``decisive_alpha`` divided by the number
    of looks the budget allows (Bonferroni over them), so the chance that any look stops on a
    model whose true accuracy is at most ``0.5 + decisive_margin`` is at most
    ``decisive_alpha``. The test split is not looked at, so the test stays as valid as before.
    """

    embed_dim: int = 8
    hidden_dim: int = 32
    num_layers: int = 1
    lr: float = 3e-3
    batch_size: int = 128
    min_steps: int = 600
    max_steps: int = 2000
    eval_every: int = 50
    patience: int = 300  # in gradient steps, not evaluations
    weight_decay: float = 0.0
    num_threads: int = 1
    learned_tol: float = LEARNED_TOL  # nats below the baseline a train loss must reach (History.learned)
    # Augmentation and inputs, off by default (the paper's discriminator):
    crop: float = 0.0  # > 0: each training batch sees a random window of ceil(crop * length) steps
    diffs: bool = False  # append per-step differences of the fed features (discriminator_inputs.with_diffs)
    drop_static: bool = False  # drop features constant within every trajectory (discriminator_inputs.static_features)
    # Decisive stopping (see the class docstring):
    decisive: bool = True
    decisive_margin: float = 0.05  # gru.yaml sets it to verdict.margin
    decisive_alpha: float = 0.01  # over all of a run's looks at the validation split
    device: str = "auto"  # auto | cpu | cuda[:N] (symsweep.verdicts.devices.resolve_device)

    @property
    def looks(self) -> int:
        """How many validation evaluations the budget allows (the last step is always one)."""
        return max(1, math.ceil(max(0, int(self.max_steps)) / max(1, int(self.eval_every))))

    def decided(self, correct: int, n: int) -> bool:
        """Is a validation accuracy of ``correct`` / ``n`` shown above ``0.5 + decisive_margin``?"""
        if not self.decisive or n <= 0:
            return False
        return lower_bound(correct, n, float(self.decisive_alpha) / self.looks) > 0.5 + float(self.decisive_margin)


@dataclass
class History:
    """One entry per evaluation: the step it was taken after, the mean training loss of the
    batches since the previous evaluation, and the validation loss and accuracy.

    ``initial_loss`` is the untrained model's loss, measured on the validation split (which
    is scored at step 0 anyway, as the first best model), and ``chance_loss`` the loss of the
    best constant guess (the entropy of the train labels).
    ``best_step`` is the step of the model returned, and ``stop_reason`` says why training
    ended: ``decided``, ``patience``, ``max_steps`` or ``no_data`` (the constants above).
    """

    train_loss: list[float] = field(default_factory=list)
    val_loss: list[float] = field(default_factory=list)
    val_accuracy: list[float] = field(default_factory=list)
    steps: list[int] = field(default_factory=list)
    best_step: int = -1  # 0: no step beat the untrained model on validation loss
    initial_loss: float = math.nan  # the untrained model's, on the validation split
    chance_loss: float = math.nan
    learned_tol: float = LEARNED_TOL
    stop_reason: str = ""
    device: str = ""  # where it trained (cpu, cuda:0)

    @property
    def learned(self) -> bool:
        """Did training fit the train split at all?

        True when some recorded train loss lies more than ``learned_tol`` nats below the
        lower of ``initial_loss`` and ``chance_loss``: beating the untrained model only by
        shrinking its initial logits toward a constant guess does not count. A run with no
        recorded loss (no steps) has not learned. A symmetric verdict from a discriminator
        that has not learned says nothing: it could not even fit its own training data.

        The untrained model is independent of every split, so its loss on the validation
        split estimates the same thing as its loss on the train split did (until issue 16,
        a forward pass over the whole train split: a tenth of a 3-epoch run's time, and of a
        decided cell's). It is the noisier estimate of the two (10% of the data against
        50%), and a noisier reference lowers ``min(initial_loss, chance_loss)`` on average,
        so the bar is stricter on average. It is looser only where the untrained model
        happens to beat chance on the train split and not on validation: a fluctuation of
        about s0/(2 sqrt(n_train)), 0.003 nats for the quick sweep's 2,500 training
        trajectories, against the 0.01 nats by which the untrained model sits above chance
        there (0.701-0.704 against 0.693). In practice the lower of the two is the chance loss.

        The tolerance is a noise bound, not a size of fit. A recorded train loss averages
        ``eval_every`` batches (6,400 trajectories at the defaults). For a model that fits
        nothing, with logits z of spread s, the per-trajectory loss is about
        ln 2 - yz/2 + z^2/8, so its average can dip below chance by at most about
        s/(2 sqrt(6400)) - s^2/8, under 1e-4 nats for any s. The default, 1e-3, is ten
        times that. On truly symmetric data a trained GRU fits only noise, by as little as
        0.005 nats (CartPole, 4 features, short episodes); an earlier bar of 0.01 called
        those cells "underpowered" although their planted controls were found.
        """
        if not self.train_loss:
            return False
        base = min(self.initial_loss, self.chance_loss)
        if not math.isfinite(base):
            base = self.initial_loss if math.isfinite(self.initial_loss) else self.chance_loss
        return bool(min(self.train_loss) < base - self.learned_tol)


class GRUDiscriminator(nn.Module):
    def __init__(self, n_features: int, embed_dim: int = 8, hidden_dim: int = 32, num_layers: int = 1) -> None:
        super().__init__()
        self.embed = nn.Linear(n_features, embed_dim)
        self.gru = nn.GRU(embed_dim, hidden_dim, num_layers=num_layers, batch_first=True)
        self.head = nn.Linear(hidden_dim, 1)

    def forward(self, x: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
        """Logits (batch,) for ``x`` (batch, T, F); ``mask`` (batch, T) is True on real steps.

        ``None`` means every step is real. The caller knows that per split, once (``Split.padded``):
        asking the mask per batch would wait on the device every step.
        """
        h, _ = self.gru(self.embed(x))
        if mask is not None:
            # Adding a (batch, T, 1) bias of 0 / -inf is cheaper forward and backward than
            # masked_fill over the full (batch, T, hidden) tensor, and adds exactly 0 on real steps.
            h = h + torch.where(mask, 0.0, float("-inf")).unsqueeze(-1).to(h.dtype)
        return self.head(h.amax(dim=1)).squeeze(-1)


class Standardiser:
    """Per-feature mean and scale from the *training* rows only (real steps, not padding)."""

    def __init__(self, x: np.ndarray, lengths: np.ndarray) -> None:
        mask = np.arange(x.shape[1])[None, :] < lengths[:, None]
        rows = x[mask]
        self.mean = rows.mean(axis=0)
        std = rows.std(axis=0)
        self.std = np.where(std > 1e-8, std, 1.0)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return ((x - self.mean) / self.std).astype(np.float32)


@dataclass
class Split:
    """One split held as tensors: features (n, T, F), mask (n, T), labels (n,), all on one device.

    ``padded`` (known on the host when the split is built) says whether any trajectory is
    shorter than T, i.e. whether the mask is needed at all.
    """

    x: torch.Tensor
    mask: torch.Tensor
    y: torch.Tensor
    padded: bool = True

    @classmethod
    def from_numpy(cls, x: np.ndarray, lengths: np.ndarray, y: np.ndarray,
                   device: torch.device | str = "cpu") -> Split:
        """The split on ``device``, moved there once: a cell's batches are sliced where they live."""
        # Trim to this split's own longest sequence: no time is spent on all-padding columns.
        T = int(lengths.max(initial=1))
        mask = np.arange(T)[None, :] < lengths[:, None]
        tensors = (np.ascontiguousarray(x[:, :T]), mask, y.astype(np.float32))
        return cls(*(torch.from_numpy(a).to(device) for a in tensors), padded=not bool(mask.all()))

    def __len__(self) -> int:
        return self.y.shape[0]


def crop_windows(mask: torch.Tensor, crop: float, gen: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """Random contiguous windows, one per row of ``mask`` (batch, T): (start, width).

    A row of length L gets width ceil(crop * L) (at least 1, at most L) and a start drawn
    uniformly from 0 .. L - width with ``gen`` (a CPU generator, so the draws are the same on
    any device), so the window lies inside the trajectory.
    """
    lengths = mask.sum(dim=1)
    width = torch.clamp(torch.ceil(crop * lengths.double()).long(), min=1)
    width = torch.minimum(width, lengths.clamp(min=1))
    room = (lengths - width + 1).clamp(min=1)
    draw = torch.rand(mask.shape[0], generator=gen, dtype=torch.float64).to(mask.device)
    start = (draw * room).long().clamp(max=room - 1)
    return start, width


def crop_batch(x: torch.Tensor, mask: torch.Tensor, crop: float, gen: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """Each trajectory cut to its random window and shifted to start at step 0.

    The GRU is causal, so masking alone would still let it read the steps before it; the
    window is gathered to the front instead, padded to ceil(crop * T), the widest window a
    row of this batch's length T can have (fixed from the shape, so no step waits on the
    device to learn it; the causal GRU and the masked max-pool make the extra padding inert).
    """
    start, width = crop_windows(mask, crop, gen)
    W = max(1, min(x.shape[1], math.ceil(crop * x.shape[1])))
    t = torch.arange(W, device=x.device)
    src = (start[:, None] + t[None, :]).clamp(max=x.shape[1] - 1)
    out = torch.gather(x, 1, src.unsqueeze(-1).expand(-1, -1, x.shape[-1]))
    return out, t[None, :] < width[:, None]


def predict_logits(model: nn.Module, split: Split, batch_size: int = 1024) -> torch.Tensor:
    """Logits of every trajectory of ``split``, on the split's device (which must be the model's)."""
    model.eval()
    out = []
    with torch.inference_mode():
        for i in range(0, len(split), batch_size):
            mask = split.mask[i : i + batch_size] if split.padded else None
            out.append(model(split.x[i : i + batch_size], mask))
    return torch.cat(out) if out else torch.zeros(0, device=split.x.device)


def _loss_correct(model: nn.Module, split: Split) -> tuple[float, int]:
    """Mean BCE and the count of correct signs, read from the device in one transfer."""
    logits = predict_logits(model, split)
    loss = nn.functional.binary_cross_entropy_with_logits(logits, split.y)
    correct = ((logits > 0) == (split.y > 0.5)).sum()
    loss_v, correct_v = torch.stack([loss.double(), correct.double()]).tolist()
    return loss_v, int(correct_v)


def _label_entropy(y: torch.Tensor) -> float:
    p = float(y.mean()) if len(y) else 0.5
    return 0.0 if p in (0.0, 1.0) else -(p * math.log(p) + (1 - p) * math.log(1 - p))


def _snapshot(model: nn.Module, into: dict[str, torch.Tensor] | None = None) -> dict[str, torch.Tensor]:
    """The model's weights copied into ``into`` (preallocated once, so a new best costs one
    device-side copy per tensor and no allocation), or into fresh tensors."""
    state = model.state_dict()
    if into is None:
        return {k: v.detach().clone() for k, v in state.items()}
    for k, v in state.items():
        into[k].copy_(v)
    return into


def train(
    train_split: Split,
    val_split: Split,
    cfg: DiscriminatorConfig,
    seed: int,
    on_epoch: Callable[[int, float, float, float], None] | None = None,
) -> tuple[GRUDiscriminator, History]:
    """Adam on BCE-with-logits for a budget of gradient steps; returns the chosen model.

    The model trains on the device the splits live on (``Split.from_numpy(device=...)``); it
    is built on the CPU first, so one seed gives the same initial weights everywhere, and the
    batch order comes from a CPU generator, so the batches are the same too.

    Mini-batches are drawn from reshuffled epochs; every ``eval_every`` steps (and at the last
    step) the validation split is scored and ``on_epoch(step, train_loss, val_loss, val_acc)``
    is called, ``step`` counting from 1. Training stops at ``max_steps``; once at least
    ``min(min_steps, max_steps)`` steps are done and ``patience`` steps have passed since the
    best validation loss (that model is returned); or, at any step, once the validation
    accuracy decides the cell (:meth:`DiscriminatorConfig.decided`; the current model is
    returned). ``seed`` fixes the initialisation and the batch order. A non-finite loss
    raises :class:`TrainingError` so the cell is recorded as failed with its reason.
    """
    torch.set_num_threads(max(1, int(cfg.num_threads)))
    device = train_split.x.device
    if val_split.x.device != device:
        raise ValueError(f"train split on {device}, validation split on {val_split.x.device}: move both")
    gen = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    model = GRUDiscriminator(train_split.x.shape[-1], cfg.embed_dim, cfg.hidden_dim, cfg.num_layers).to(device)
    # The fused kernel updates all parameters in one call instead of a Python loop over them.
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay, fused=True)
    loss_fn = nn.BCEWithLogitsLoss()
    hist = History(chance_loss=_label_entropy(train_split.y), learned_tol=float(cfg.learned_tol), stop_reason=NO_DATA,
                   device=str(device))
    hist.initial_loss = best_val = _loss_correct(model, val_split)[0]
    best_state, hist.best_step = _snapshot(model), 0
    n, bs = len(train_split), max(1, int(cfg.batch_size))
    max_steps = max(0, int(cfg.max_steps))
    floor = min(int(cfg.min_steps), max_steps)
    every = max(1, int(cfg.eval_every))
    # The running sum of batch losses stays on the device (float64, as a Python float would
    # be) and is read once per evaluation: a .item() per batch would stall a GPU every step.
    total = torch.zeros((), dtype=torch.float64, device=device)
    step, count, perm, pos = 0, 0, None, n
    model.train()
    while step < max_steps and n > 0:
        if pos >= n:  # a new epoch: reshuffle (on the CPU, then one copy to the device)
            perm, pos = torch.randperm(n, generator=gen).to(device), 0
        idx = perm[pos : pos + bs]
        pos += bs
        opt.zero_grad(set_to_none=True)
        xb, mb = train_split.x[idx], train_split.mask[idx] if train_split.padded else None
        if cfg.crop > 0:
            xb, mb = crop_batch(xb, train_split.mask[idx], float(cfg.crop), gen)
        loss = loss_fn(model(xb, mb), train_split.y[idx])
        loss.backward()
        opt.step()
        step += 1
        total += loss.detach()
        count += 1
        if step % every and step < max_steps:
            continue
        train_loss = float(total) / count
        total.zero_()
        count = 0
        if not math.isfinite(train_loss):
            raise TrainingError(f"training loss became {train_loss} by step {step}; lower discriminator.lr")
        val_loss, val_correct = _loss_correct(model, val_split)
        val_acc = val_correct / len(val_split) if len(val_split) else math.nan
        model.train()
        hist.steps.append(step)
        hist.train_loss.append(train_loss)
        hist.val_loss.append(val_loss)
        hist.val_accuracy.append(val_acc)
        if on_epoch is not None:
            on_epoch(step, train_loss, val_loss, val_acc)
        if cfg.decided(val_correct, len(val_split)):
            hist.best_step, hist.stop_reason = step, DECIDED
            return model, hist
        if val_loss < best_val - 1e-4:
            best_val, hist.best_step = val_loss, step
            best_state = _snapshot(model, best_state)
        elif step >= floor and step - hist.best_step >= cfg.patience:
            hist.stop_reason = PATIENCE
            break
    else:
        if step > 0:
            hist.stop_reason = BUDGET
    model.load_state_dict(best_state)
    return model, hist
