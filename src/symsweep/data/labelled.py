"""A labelled dataset in memory: the trajectories a discriminator learns from, and their splits.

It is the hand-over between the transform stage (which writes it) and the discriminate stage
(which reads it), so it lives beside :mod:`symsweep.data.trajectories` rather than inside either
stage: neither stage needs to import the other to agree on what a label or a split is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symsweep.data.trajectories import Trajectories
from symsweep.util.errors import DataError
from symsweep.util.seeding import rng_for

#: Split ids, as stored in a labelled file's ``split`` column. ``UNUSED`` marks, within one
#: fold's split of a chained cross-fit (:func:`fold_split`), the later folds its model may not see.
TRAIN, VAL, TEST = 0, 1, 2
UNUSED = 3
SPLIT_NAMES = ("train", "validation", "test")


@dataclass
class Labelled:
    """The trajectories plus one label (0 original, 1 transformed) and one split per trajectory."""

    trajs: Trajectories
    label: np.ndarray  # (n_traj,) int8
    split: np.ndarray  # (n_traj,) int8

    def select(self, mask: np.ndarray) -> Labelled:
        return Labelled(self.trajs.select(mask), self.label[mask], self.split[mask])

    def count(self, split: int) -> int:
        """How many trajectories are in ``split``."""
        return int((self.split == split).sum())


def assign_splits(n: int, fractions: dict[str, float], rng: np.random.Generator) -> np.ndarray:
    """Split ids per trajectory, with sizes rounded from the fractions and a random order."""
    f = np.array([fractions["train"], fractions["val"], fractions["test"]], dtype=float)
    if np.any(f <= 0):
        raise DataError(f"data.splits must all be positive, got {fractions}")
    counts = np.floor(f / f.sum() * n).astype(int)
    counts[0] += n - counts.sum()
    split = np.repeat(np.arange(3, dtype=np.int8), counts)
    return split[rng.permutation(n)]


def assign_labels(split: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Half of each split transformed (label 1), chosen at random."""
    label = np.zeros(len(split), dtype=np.int8)
    for s in (TRAIN, VAL, TEST):
        idx = np.flatnonzero(split == s)
        chosen = rng.permutation(idx)[: len(idx) // 2]
        label[chosen] = 1
    return label


def split_and_label(n: int, fractions: dict[str, float], seed: int, transform_spec: str) -> tuple[np.ndarray, np.ndarray]:
    """Each trajectory's split and label. The split depends only on the seed, so every cell of
    a sweep (and every test mode) trains and tests on the same trajectories; the labelling is
    drawn afresh per transform (see :mod:`symsweep.stages.transform`)."""
    split = assign_splits(n, fractions, rng_for(seed, "split"))
    return split, assign_labels(split, rng_for(seed, "label", transform_spec))


def assign_folds(label: np.ndarray, folds: int, rng: np.random.Generator) -> np.ndarray:
    """Each trajectory's fold 0..folds-1, dealt per label so every fold holds each label's
    count within one of an equal share (the cross-fitted test, ``data.folds``)."""
    if folds < 2:
        return np.zeros(len(label), dtype=np.int64)
    fold = np.empty(len(label), dtype=np.int64)
    start = 0
    for y in np.unique(label):
        idx = rng.permutation(np.flatnonzero(label == y))
        # Continue the deal where the previous label stopped, so fold sizes differ by at most one.
        fold[idx] = (start + np.arange(len(idx))) % folds
        start = (start + len(idx)) % folds
    return fold


def fold_split(fold: np.ndarray, label: np.ndarray, held_out: int, val_fraction: float,
               rng: np.random.Generator) -> np.ndarray:
    """Split ids for scoring fold ``held_out`` in a chained cross-fit: it is the test split,
    the folds before it are train and validation (``val_fraction`` of each label's
    trajectories among them, at least one if any, carved out for early stopping), and the
    folds after it are ``UNUSED``.

    Why chained, not "train on all the others": a model that saw a later fold ties that
    fold's labels to this fold's scores, and the pooled count then spreads wider than its
    exact law (measured: 2.1 times the binomial variance for the GRU). A model that sees only
    earlier folds leaves this fold's labels uniform given everything scored before, so the
    folds' exact laws multiply (:mod:`symsweep.verdicts.two_sample`)."""
    split = np.full(len(label), UNUSED, dtype=np.int8)
    split[fold < held_out] = TRAIN
    split[fold == held_out] = TEST
    for y in np.unique(label):
        pool = rng.permutation(np.flatnonzero((fold < held_out) & (label == y)))
        n_val = min(len(pool) - 1, max(1, int(round(val_fraction * len(pool))))) if len(pool) > 1 else 0
        split[pool[:n_val]] = VAL
    return split
