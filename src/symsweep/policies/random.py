"""The random policy: isotropic Gaussian actions, which reveal the symmetries of the physics.

Isotropy matters: a Gaussian with the same scale on every component is invariant under every
rotation and reflection, so the random policy adds no asymmetry of its own.

``hold`` keeps each draw for that many steps (action repeat). Torques redrawn every step mostly
cancel out, so an arm driven by them jitters in place; held for a few steps they swing it, and
a swinging arm is what knocks a ball into the walls often enough for their asymmetry to show.
Holding changes when actions are drawn, not their distribution, so the isotropy stands.
"""

from __future__ import annotations

import numpy as np

from symsweep.envs.base import BatchedSim
from symsweep.policies.base import Policy


class GaussianPolicy(Policy):
    def __init__(self, sim: BatchedSim, std: float | list[float] = 1.0, hold: int = 1) -> None:
        """``std`` is one scale for every action, or one per action (equal within a symmetry's plane)."""
        super().__init__(sim)
        if int(hold) < 1:
            raise ValueError(f"hold is how many steps each action lasts, at least 1, not {hold}")
        self.hold = int(hold)
        self._held: np.ndarray | None = None
        self._age = 0
        self.std = np.asarray(std, dtype=float)
        if self.std.ndim and self.std.shape != (len(sim.action_columns),):
            raise ValueError(
                f"std has {self.std.size} entries but the simulator has {len(sim.action_columns)} actions"
            )

    def reset(self, n: int, rng: np.random.Generator) -> None:
        self._held, self._age = None, 0

    def act(self, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        held = self._held
        if held is not None and self._age < self.hold and held.shape[0] == obs.shape[0]:
            self._age += 1
            return held.copy()
        a = self._draw(obs.shape[0], rng)
        if self.hold > 1:
            self._held, self._age = a.copy(), 1
        return a

    def _draw(self, n: int, rng: np.random.Generator) -> np.ndarray:
        if self.sim.discrete_actions:
            # No scale on a discrete space: the random policy is uniform over its actions.
            return rng.integers(0, self.sim.discrete_actions, size=(n, 1)).astype(float)
        # The same numbers as np.clip(rng.normal(scale=std, size=(n, k)), low, high), column by
        # column: numpy broadcasts a (k,) scale or bound over (n, k) one short row at a time.
        a = rng.standard_normal((n, len(self.sim.action_columns)))
        std = np.broadcast_to(self.std, a.shape[1:])
        low, high = self.sim.action_low, self.sim.action_high
        for j in range(a.shape[1]):
            col = a[:, j]
            col *= std[j]
            np.clip(col, low[j], high[j], out=col)
        return a
