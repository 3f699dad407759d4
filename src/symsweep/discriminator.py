"""The paper's GRU discriminator and its training loop.

Architecture (every size configurable): Linear(n_features -> 8), GRU(8 -> 32, one layer),
max-pool over time ignoring padding, Linear(32 -> 1) giving a logit.

Training keeps the whole dataset as padded tensors in memory and slices mini-batches by
index: for sequences this short, a per-sample DataLoader costs more than the GRU itself.
Because the GRU is causal, padding after a sequence's end never changes its earlier outputs,
so masking the max-pool is all that variable lengths need (no packing).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn

from symsweep.errors import TrainingError


@dataclass
class DiscriminatorConfig:
    embed_dim: int = 8
    hidden_dim: int = 32
    num_layers: int = 1
    lr: float = 3e-3
    batch_size: int = 128
    max_epochs: int = 60
    patience: int = 12
    weight_decay: float = 0.0
    num_threads: int = 1


@dataclass
class History:
    train_loss: list[float] = field(default_factory=list)
    val_loss: list[float] = field(default_factory=list)
    val_accuracy: list[float] = field(default_factory=list)
    best_epoch: int = -1
    initial_train_loss: float = math.nan

    @property
    def learned(self) -> bool:
        """Whether training ever fitted the train split better than the untrained model."""
        return bool(self.train_loss) and min(self.train_loss) < self.initial_train_loss - 1e-3


class GRUDiscriminator(nn.Module):
    def __init__(self, n_features: int, embed_dim: int = 8, hidden_dim: int = 32, num_layers: int = 1) -> None:
        super().__init__()
        self.embed = nn.Linear(n_features, embed_dim)
        self.gru = nn.GRU(embed_dim, hidden_dim, num_layers=num_layers, batch_first=True)
        self.head = nn.Linear(hidden_dim, 1)

    def forward(self, x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """Logits (batch,) for ``x`` (batch, T, F); ``mask`` (batch, T) is True on real steps."""
        h, _ = self.gru(self.embed(x))
        if not bool(mask.all()):
            # Adding a (batch, T, 1) bias of 0 / -inf is cheaper forward and backward than
            # masked_fill over the full (batch, T, hidden) tensor.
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
    """One split held as tensors: features (n, T, F), mask (n, T), labels (n,)."""

    x: torch.Tensor
    mask: torch.Tensor
    y: torch.Tensor

    @classmethod
    def from_numpy(cls, x: np.ndarray, lengths: np.ndarray, y: np.ndarray) -> Split:
        # Trim to this split's own longest sequence: no time is spent on all-padding columns.
        T = int(lengths.max(initial=1))
        mask = np.arange(T)[None, :] < lengths[:, None]
        return cls(torch.from_numpy(np.ascontiguousarray(x[:, :T])), torch.from_numpy(mask), torch.from_numpy(y.astype(np.float32)))

    def __len__(self) -> int:
        return self.y.shape[0]


def predict_logits(model: nn.Module, split: Split, batch_size: int = 1024) -> torch.Tensor:
    model.eval()
    out = []
    with torch.inference_mode():
        for i in range(0, len(split), batch_size):
            out.append(model(split.x[i : i + batch_size], split.mask[i : i + batch_size]))
    return torch.cat(out) if out else torch.zeros(0)


def _loss_acc(model: nn.Module, split: Split) -> tuple[float, float]:
    logits = predict_logits(model, split)
    loss = nn.functional.binary_cross_entropy_with_logits(logits, split.y).item()
    acc = ((logits > 0).float() == split.y).float().mean().item()
    return loss, acc


def train(
    train_split: Split,
    val_split: Split,
    cfg: DiscriminatorConfig,
    seed: int,
    on_epoch: Callable[[int, float, float, float], None] | None = None,
) -> tuple[GRUDiscriminator, History]:
    """Adam on BCE-with-logits, early-stopped on validation loss; returns the best model.

    ``seed`` fixes the initialisation and the batch order. A non-finite loss raises
    :class:`TrainingError` so the cell is recorded as failed with its reason.
    """
    torch.set_num_threads(max(1, int(cfg.num_threads)))
    gen = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    model = GRUDiscriminator(train_split.x.shape[-1], cfg.embed_dim, cfg.hidden_dim, cfg.num_layers)
    # The fused kernel updates all parameters in one call instead of a Python loop over them.
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay, fused=True)
    loss_fn = nn.BCEWithLogitsLoss()
    hist = History(initial_train_loss=_loss_acc(model, train_split)[0])
    best_state, best_val, waited = copy.deepcopy(model.state_dict()), math.inf, 0
    n = len(train_split)
    for epoch in range(cfg.max_epochs):
        model.train()
        perm = torch.randperm(n, generator=gen)
        total = 0.0
        for i in range(0, n, cfg.batch_size):
            idx = perm[i : i + cfg.batch_size]
            opt.zero_grad(set_to_none=True)
            loss = loss_fn(model(train_split.x[idx], train_split.mask[idx]), train_split.y[idx])
            loss.backward()
            opt.step()
            total += loss.item() * len(idx)
        train_loss = total / n
        if not math.isfinite(train_loss):
            raise TrainingError(f"training loss became {train_loss} at epoch {epoch}; lower discriminator.lr")
        val_loss, val_acc = _loss_acc(model, val_split)
        hist.train_loss.append(train_loss)
        hist.val_loss.append(val_loss)
        hist.val_accuracy.append(val_acc)
        if on_epoch is not None:
            on_epoch(epoch, train_loss, val_loss, val_acc)
        if val_loss < best_val - 1e-4:
            best_val, waited, hist.best_epoch = val_loss, 0, epoch
            best_state = copy.deepcopy(model.state_dict())
        else:
            waited += 1
            if waited >= cfg.patience:
                break
    model.load_state_dict(best_state)
    return model, hist


def count_correct(model: nn.Module, split: Split) -> int:
    logits = predict_logits(model, split)
    return int(((logits > 0).float() == split.y).sum().item())
