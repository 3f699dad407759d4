"""Any :class:`BatchedSim` as a stable-baselines3 ``VecEnv``: n copies stepped in one call.

SB3's own vectorised envs step n separate gymnasium envs, one Python call each. A batched
simulator already steps thousands of copies with one numpy call, so wrapping it directly gives
SB3 the same physics that produces the rollouts, at the batched simulator's speed.

Each copy resets on its own when its episode ends, as SB3 expects: the step's returned
observation is the new episode's first, and ``infos[i]["terminal_observation"]`` holds the
last one (with ``TimeLimit.truncated`` set when the horizon, not the task, ended it).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from symsweep.envs.base import BatchedSim


class BatchedVecEnv(VecEnv):
    def __init__(self, sim: BatchedSim, n_envs: int, seed: int = 0) -> None:
        self.sim = sim
        n_obs = len(sim.state_columns)
        obs_space = gym.spaces.Box(-np.inf, np.inf, shape=(n_obs,), dtype=np.float32)
        if sim.discrete_actions:
            act_space: gym.Space = gym.spaces.Discrete(sim.discrete_actions)
        else:
            act_space = gym.spaces.Box(sim.action_low.astype(np.float32), sim.action_high.astype(np.float32),
                                       dtype=np.float32)
        super().__init__(n_envs, obs_space, act_space)
        self._rng = np.random.default_rng(seed)
        self._state: Any = None
        self._t = np.zeros(n_envs, dtype=np.int64)
        self._actions: np.ndarray | None = None

    # ------------------------------------------------------------------ stepping

    def reset(self) -> np.ndarray:
        if self._seeds[0] is not None:
            self._rng = np.random.default_rng(self._seeds[0])
        self._reset_seeds()
        self._state = self.sim.reset(self.num_envs, self._rng)
        self._t[:] = 0
        return self._obs()

    def step_async(self, actions: np.ndarray) -> None:
        a = np.asarray(actions, dtype=np.float64)
        self._actions = a.reshape(self.num_envs, -1)

    def step_wait(self) -> VecEnvStepReturn:
        assert self._actions is not None, "step_async must come first"
        prev, action = self._state, self._actions
        self._state = self.sim.step(prev, action)
        reward = self.sim.reward(prev, action, self._state).astype(np.float32)
        self._t += 1
        terminated = np.asarray(self.sim.done(self._state), dtype=bool)
        truncated = (self._t >= self.sim.horizon) & ~terminated
        done = terminated | truncated
        obs = self._obs()
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        ended = np.flatnonzero(done)
        if ended.size:
            metrics = self.sim.episode_metrics(self._state)
            for i in ended:
                infos[i]["terminal_observation"] = obs[i].copy()
                infos[i]["TimeLimit.truncated"] = bool(truncated[i])
                infos[i]["episode_metrics"] = {k: float(v[i]) for k, v in metrics.items()}
            self._state = self.sim.reset_some(self._state, ended, self._rng)
            self._t[ended] = 0
            obs[ended] = self._obs()[ended]
        return obs, reward, done, infos

    def _obs(self) -> np.ndarray:
        return self.sim.observe(self._state).astype(np.float32)

    def close(self) -> None:
        close = getattr(self.sim, "close", None)
        if close is not None:
            close()

    # ------------------------------------------------------------------ the VecEnv attribute API
    # There are no per-copy env objects; attributes and methods are the shared simulator's.

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        value = None if attr_name == "render_mode" else getattr(self.sim, attr_name)  # nothing renders
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self.sim, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list[Any]:
        method = getattr(self.sim, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> Sequence[bool]:
        return [False for _ in self._get_indices(indices)]
