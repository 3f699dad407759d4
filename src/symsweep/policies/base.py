"""The policy interface the rollout loop needs: batched, and driven by an explicit rng."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from symsweep.envs.base import BatchedSim


class Policy(ABC):
    def __init__(self, sim: BatchedSim) -> None:
        self.sim = sim

    def reset(self, n: int, rng: np.random.Generator) -> None:
        """A batch of n new episodes starts: forget anything carried over from the last one.

        Most policies are functions of the observation and need nothing here; one that holds
        an action over several steps (GaussianPolicy's ``hold``) starts afresh.
        """
        return None

    @abstractmethod
    def act(self, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Actions (n, n_actions) for observations (n, n_obs)."""

