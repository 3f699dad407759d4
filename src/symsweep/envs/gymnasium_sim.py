"""Any registered gymnasium environment as a :class:`BatchedSim`, by ID.

This is what lets a user test their own environment without writing Python: the config names
the env ID and a field schema over observation and action indices, and the same rollout,
transform and discriminate stages run on it. The copies are stepped one after another (real
environments are rarely vectorised); the batch only bounds how many exist at once.

Observation column ``i`` is named ``obs_<i>`` and action column ``j`` ``action_<j>``; the
schema may refer to them by those names or by index (``obs: [0, 1]``, ``action: [0]``). A
``Dict`` observation is flattened by key (:mod:`symsweep.envs.spaces`), as a Minari dataset
recorded from the env is, so either can start the other's episodes.
"""

from __future__ import annotations

import importlib
from typing import Any

import gymnasium as gym
import numpy as np

from symsweep.envs.base import BatchedSim
from symsweep.envs.reset_hooks import resolve_hook
from symsweep.envs.spaces import flat_size, layout
from symsweep.util.errors import SchemaError


def make_env(env_id: str, kwargs: dict[str, Any] | None = None, imports: tuple[str, ...] = ()) -> gym.Env:
    """``gymnasium.make`` with errors that say which ID or package is missing."""
    for module in imports:
        try:
            importlib.import_module(module)
        except ImportError as e:
            raise SchemaError(f"env {env_id!r} needs the Python package {module!r}: pip install {module} ({e})") from None
    try:
        return gym.make(env_id, **(kwargs or {}))
    except gym.error.DependencyNotInstalled as e:
        raise SchemaError(f"env {env_id!r} needs a package that is not installed: {e}") from None
    except (gym.error.NameNotFound, gym.error.NamespaceNotFound, gym.error.VersionNotFound, gym.error.UnregisteredEnv) as e:
        hint = ""
        if "/" in env_id:
            hint = f"; if it comes from a package, add it to env.imports (e.g. [{env_id.split('/')[0]}])"
        raise SchemaError(f"env {env_id!r} is not registered with gymnasium ({e}){hint}") from None
    except ModuleNotFoundError as e:
        raise SchemaError(f"env {env_id!r} needs the Python package {e.name!r}: pip install {e.name}") from None


class GymnasiumSim(BatchedSim):
    #: real environments are objects, not arrays: keep a modest number alive at once
    max_batch = 256

    def __init__(self, id: str, kwargs: dict[str, Any] | None = None, horizon: int = 200,
                 imports: tuple[str, ...] | list[str] = (), reset_to: str | None = None) -> None:
        self.env_id, self.kwargs, self.imports = id, dict(kwargs or {}), tuple(imports)
        #: ``module:function`` of the reset hook (None: the built-in one for the ID, if any)
        self.reset_hook = reset_to
        probe = self._make()
        self.observation_space, self.action_space = probe.observation_space, probe.action_space
        probe.close()
        self.horizon = int(horizon)
        self.dt = float(getattr(probe.unwrapped, "dt", 1.0) or 1.0)
        self.obs_layout = layout(self.observation_space, f"env {self.env_id!r}: observation space")
        self.state_columns = self.obs_layout.columns("obs")
        if not isinstance(self.action_space, gym.spaces.Box | gym.spaces.Discrete):
            raise SchemaError(f"env {self.env_id!r}: action space {self.action_space}; symsweep takes Box and "
                              "Discrete actions")
        self.action_columns = tuple(f"action_{j}" for j in range(flat_size(self.action_space)))
        if isinstance(self.action_space, gym.spaces.Discrete):
            self.discrete_actions = int(self.action_space.n)
            self.action_low = np.zeros(1)
            self.action_high = np.full(1, self.action_space.n - 1, dtype=float)
        else:
            self.discrete_actions = None
            self.action_low = np.asarray(self.action_space.low, dtype=float).ravel()
            self.action_high = np.asarray(self.action_space.high, dtype=float).ravel()
        self._envs: list[gym.Env] = []

    def _make(self) -> gym.Env:
        """One copy of the env (a subclass may build it otherwise: from a dataset's spec)."""
        return make_env(self.env_id, self.kwargs, self.imports)

    def _pool(self, n: int) -> list[gym.Env]:
        while len(self._envs) < n:
            self._envs.append(self._make())
        return self._envs[:n]

    def reset(self, n: int, rng: np.random.Generator) -> dict:
        envs = self._pool(n)
        seeds = rng.integers(0, 2**31 - 1, size=n)
        obs = np.stack([self.obs_layout.flatten(e.reset(seed=int(s))[0]) for e, s in zip(envs, seeds, strict=True)])
        return {"envs": envs, "obs": obs, "done": np.zeros(n, dtype=bool)}

    def reset_to(self, obs: np.ndarray, rng: np.random.Generator) -> dict:
        """Each copy reset (a fresh time limit and hidden state), then put into its row of
        ``obs`` by the env's reset hook (:mod:`symsweep.envs.reset_hooks`). A Box env's hook
        gets the row in the space's shape; a Dict env's gets the flat row (by key, as the
        columns are) and may return a flat row or a Dict observation."""
        hook = resolve_hook(self.env_id, self.reset_hook)
        state = self.reset(len(obs), rng)
        shape = self.observation_space.shape
        for i, (env, row) in enumerate(zip(state["envs"], np.asarray(obs, dtype=np.float64), strict=True)):
            got = hook(env, row.reshape(shape) if shape is not None else row, rng)
            state["obs"][i] = self.obs_layout.flatten(got) if isinstance(got, dict) else np.asarray(got, np.float64).ravel()
        return state

    def step(self, state: dict, action: np.ndarray) -> dict:
        obs, done = state["obs"].copy(), state["done"].copy()
        for i, env in enumerate(state["envs"]):
            if done[i]:
                continue
            a = int(action[i, 0]) if self.discrete_actions else action[i].reshape(self.action_space.shape).astype(self.action_space.dtype)
            o, _, terminated, truncated, _ = env.step(a)
            obs[i] = self.obs_layout.flatten(o)
            done[i] = terminated or truncated
        return {"envs": state["envs"], "obs": obs, "done": done}

    def observe(self, state: dict) -> np.ndarray:
        return state["obs"]

    def done(self, state: dict) -> np.ndarray:
        return state["done"]
