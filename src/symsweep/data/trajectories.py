"""The in-memory trajectory set: flat per-row columns grouped into contiguous trajectories.

Rows are time steps, exactly as they sit in Parquet, so reading and writing are zero-copy
column moves. Trajectories may differ in length: ``offsets`` (CSR-style) says where each one
starts. Per-trajectory quantities (a transform's element, a split, a label) broadcast to
rows with :attr:`row_traj`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np


@dataclass
class Trajectories:
    traj_id: np.ndarray  # (rows,) int64, contiguous runs
    t: np.ndarray  # (rows,) float32, strictly increasing within a trajectory
    columns: dict[str, np.ndarray]  # name -> (rows,) float32
    meta: dict[str, Any] = field(default_factory=dict)

    @cached_property
    def offsets(self) -> np.ndarray:
        """Start row of each trajectory, plus the total row count at the end."""
        if len(self.traj_id) == 0:
            return np.zeros(1, dtype=np.int64)
        starts = np.flatnonzero(np.diff(self.traj_id) != 0) + 1
        return np.concatenate([[0], starts, [len(self.traj_id)]]).astype(np.int64)

    @property
    def lengths(self) -> np.ndarray:
        return np.diff(self.offsets)

    @property
    def n_traj(self) -> int:
        return len(self.offsets) - 1

    @property
    def n_rows(self) -> int:
        return len(self.traj_id)

    @cached_property
    def row_traj(self) -> np.ndarray:
        """Trajectory index (0..n_traj-1) of every row."""
        return np.repeat(np.arange(self.n_traj), self.lengths)

    @property
    def ids(self) -> np.ndarray:
        """The ``traj_id`` of each trajectory, in order."""
        return self.traj_id[self.offsets[:-1]]

    def initial(self, names: list[str]) -> np.ndarray:
        """The first row of each trajectory, for the given columns: (n_traj, len(names))."""
        first = self.offsets[:-1]
        return np.stack([self.columns[c][first] for c in names], axis=-1)

    def select(self, traj_mask: np.ndarray) -> Trajectories:
        """The trajectories where ``traj_mask`` (one bool per trajectory) is true."""
        rows = traj_mask[self.row_traj]
        return Trajectories(
            traj_id=self.traj_id[rows],
            t=self.t[rows],
            columns={k: v[rows] for k, v in self.columns.items()},
            meta=dict(self.meta),
        )

    def padded(self, names: list[str]) -> tuple[np.ndarray, np.ndarray]:
        """A dense (n_traj, T_max, len(names)) float32 array, zero-padded, and the lengths."""
        lengths = self.lengths
        n, T = self.n_traj, int(lengths.max(initial=0))
        out = np.zeros((n, T, len(names)), dtype=np.float32)
        step = np.arange(self.n_rows) - np.repeat(self.offsets[:-1], lengths)
        for j, c in enumerate(names):
            out[self.row_traj, step, j] = self.columns[c]
        return out, lengths
