"""A labelled dataset in memory: the trajectories a discriminator learns from, and their splits.

It is the hand-over between the transform stage (which writes it) and the discriminate stage
(which reads it), so it lives beside :mod:`symsweep.trajectories` rather than inside either
stage: neither stage needs to import the other to agree on what a label or a split is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symsweep.trajectories import Trajectories

#: Split ids, as stored in a labelled file's ``split`` column.
TRAIN, VAL, TEST = 0, 1, 2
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
