"""A gymnasium ``Env`` over any :class:`BatchedSim`, run with a batch of one.

The same physics that makes the batched rollouts is what ``check_env`` and SB3 see, so there
is no second implementation to drift out of step.
"""

from __future__ import annotations

import importlib
from typing import Any

import gymnasium as gym
import numpy as np

from symsweep.envs.base import BatchedSim


def _load(spec: str):
    module, _, name = spec.partition(":")
    return getattr(importlib.import_module(module), name)


class SimEnv(gym.Env):
    metadata = {"render_modes": []}

    def __init__(self, sim: str | BatchedSim, **sim_kwargs: Any) -> None:
        self.sim: BatchedSim = _load(sim)(**sim_kwargs) if isinstance(sim, str) else sim
        n_obs = len(self.sim.state_columns)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(n_obs,), dtype=np.float32)
        self.action_space = gym.spaces.Box(
            self.sim.action_low.astype(np.float32), self.sim.action_high.astype(np.float32), dtype=np.float32
        )
        self._state = None
        self._t = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._state = self.sim.reset(1, self.np_random)
        self._t = 0
        return self._obs(), {}

    def step(self, action):
        prev, a = self._state, np.asarray(action, dtype=np.float64).reshape(1, -1)
        self._state = self.sim.step(prev, a)
        self._t += 1
        reward = float(self.sim.reward(prev, a, self._state)[0])
        terminated = bool(self.sim.done(self._state)[0])
        truncated = self._t >= self.sim.horizon
        info = {}
        if terminated or truncated:
            info["episode_metrics"] = {k: float(v[0]) for k, v in self.sim.episode_metrics(self._state).items()}
        return self._obs(), reward, terminated, truncated, info

    def _obs(self) -> np.ndarray:
        return self.sim.observe(self._state)[0].astype(np.float32)
