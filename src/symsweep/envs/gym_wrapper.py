"""A gymnasium ``Env`` over any :class:`BatchedSim`, run with a batch of one.

The same physics that makes the batched rollouts is what ``check_env`` and SB3 see, so there
is no second implementation to drift out of step.

``reset(options=...)`` follows gymnasium's convention for starting somewhere chosen:
``{"obs": row}`` starts from a state that observes as ``row`` (the simulator's ``reset_to``,
hidden variables drawn from the env's ``np_random``), and ``{"state": state}`` from a
simulator state as it is, hidden variables included (the equivariance tests start the UAV from
``g s0`` with its wind transformed too). ``obs_dtype=np.float64`` keeps observations exact for
such tests; the default float32 is what SB3 trains on.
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

    def __init__(self, sim: str | BatchedSim, obs_dtype: type = np.float32, **sim_kwargs: Any) -> None:
        self.sim: BatchedSim = _load(sim)(**sim_kwargs) if isinstance(sim, str) else sim
        n_obs = len(self.sim.state_columns)
        self.obs_dtype = np.dtype(obs_dtype)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(n_obs,), dtype=self.obs_dtype)
        self.action_space = gym.spaces.Box(
            self.sim.action_low.astype(np.float32), self.sim.action_high.astype(np.float32), dtype=np.float32
        )
        self._state = None
        self._t = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        unknown = set(options) - {"obs", "state"}
        if unknown or len(options) > 1:
            raise ValueError(f"reset options are obs (a row to start from) or state (a simulator state), "
                             f"one at a time; got {sorted(options)}")
        if "state" in options:
            self._state = options["state"]
        elif "obs" in options:
            self._state = self.sim.reset_to(np.asarray(options["obs"], dtype=np.float64).reshape(1, -1), self.np_random)
        else:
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
        return self.sim.observe(self._state)[0].astype(self.obs_dtype)
