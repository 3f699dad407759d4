"""The canonical rule around an environment: the policy sees canonical observations and acts in
the canonical frame; the env gets the action mapped back by the element's inverse.

Two forms of one thing, because the two libraries step envs differently:

* :class:`CanonicalWrapper`, a ``gymnasium.Wrapper`` for one env. It is neither an
  ``ObservationWrapper`` nor an ``ActionWrapper`` alone, since the action's map depends on the
  element found for the observation before it, so it overrides ``reset`` and ``step``;
* :class:`CanonicalVecEnv`, an SB3 ``VecEnvWrapper`` for a batch (what ``symsweep.train`` trains
  on), which also canonicalises ``infos[i]["terminal_observation"]`` by that observation's own
  element, so that bootstrapped values see the frame the policy sees.

Both go *inside* any observation normalisation (``VecNormalize``): a per-column scaling of a
rotated state is not the rotation of a scaled one.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from symsweep.canonical.groupfile import GroupFile, load
from symsweep.canonical.rule import Canonicaliser
from symsweep.util.errors import ConfigError


def _columns(env: Any, obs_columns, action_columns) -> tuple[list[str], list[str]]:
    """The env's column names: given, or its batched simulator's."""
    sim = getattr(env, "sim", None) or getattr(getattr(env, "unwrapped", None), "sim", None)
    obs = obs_columns if obs_columns is not None else getattr(sim, "state_columns", None)
    act = action_columns if action_columns is not None else getattr(sim, "action_columns", None)
    if obs is None or act is None:
        raise ConfigError("canonical: this env has no symsweep simulator to read column names from; "
                          "pass obs_columns and action_columns")
    return list(obs), list(act)


def canonicaliser(group: GroupFile | str | Path, env: Any, obs_columns=None, action_columns=None) -> Canonicaliser:
    """A :class:`Canonicaliser` for ``env`` from a group file (or its path)."""
    gf = group if isinstance(group, GroupFile) else load(group)
    return Canonicaliser(gf, *_columns(env, obs_columns, action_columns))


class CanonicalWrapper(gym.Wrapper):
    """A gymnasium env whose observations are canonical and whose actions are canonical-frame.

    ``info["canonical_element"]`` holds the (d, d) element that brought the observation to its
    canonical form; the next action is mapped back to the env by its inverse.
    """

    def __init__(self, env: gym.Env, group: GroupFile | str | Path, obs_columns=None, action_columns=None) -> None:
        super().__init__(env)
        if not isinstance(env.action_space, gym.spaces.Box):
            raise ConfigError("canonical: CanonicalWrapper needs continuous (Box) actions")
        self.canon = canonicaliser(group, env, obs_columns, action_columns)
        self._G: np.ndarray | None = None

    def _observe(self, obs: np.ndarray, info: dict) -> np.ndarray:
        c, self._G = self.canon.canonicalise(np.asarray(obs)[None])
        info["canonical_element"] = self._G[0]
        return c[0].astype(self.observation_space.dtype)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        return self._observe(obs, info), info

    def env_action(self, action: np.ndarray) -> np.ndarray:
        """The env's action for the policy's canonical-frame ``action`` at the current state.

        It is float64, whatever the space's dtype: rounding the turned action to float32 would
        put 1e-7 of noise between an action and its image, which the dynamics then grow."""
        if self._G is None:
            raise gym.error.ResetNeeded("call reset before step")
        space = self.action_space
        return self.canon.to_env(self._G, action, space.low, space.high)[0]

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(self.env_action(action))
        return self._observe(obs, info), reward, terminated, truncated, info


class CanonicalVecEnv(VecEnvWrapper):
    """An SB3 VecEnv whose observations are canonical and whose actions are canonical-frame."""

    def __init__(self, venv: VecEnv, group: GroupFile | str | Path, obs_columns=None, action_columns=None) -> None:
        super().__init__(venv)
        if not isinstance(venv.action_space, gym.spaces.Box):
            raise ConfigError("canonical: CanonicalVecEnv needs continuous (Box) actions")
        self.canon = canonicaliser(group, venv, obs_columns, action_columns)
        self._G: np.ndarray | None = None

    def _observe(self, obs: np.ndarray) -> np.ndarray:
        c, self._G = self.canon.canonicalise(obs)
        return c.astype(np.float32)

    def reset(self) -> np.ndarray:
        return self._observe(self.venv.reset())

    def step_async(self, actions: np.ndarray) -> None:
        space = self.action_space
        self.venv.step_async(self.canon.to_env(self._G, actions, space.low, space.high).astype(np.float32))

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        for info in infos:
            if "terminal_observation" in info:
                info["terminal_observation"] = self.canon.canonicalise(info["terminal_observation"][None])[0][0].astype(
                    np.float32)
        return self._observe(obs), rewards, dones, infos
