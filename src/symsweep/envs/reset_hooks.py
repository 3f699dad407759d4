"""How a gymnasium environment is started from a given observation (the interventional tests).

gymnasium has no API to set a state: each environment keeps it its own way. A *reset hook*
is a function ``hook(env, obs, rng) -> obs`` that puts an env, already ``reset`` (so its time
limit and any hidden variables are fresh), into the state that observes as ``obs`` (one flat
row), and returns the observation it now has. It may differ from ``obs`` where the env cannot
take the state as given (MountainCar clips its position and speed, as its own step would).

symsweep has hooks for the classic-control environments, whose ``env.unwrapped.state`` is the
whole state. A user names their own in the env config, as ``module:function``::

    env.reset_to: mypkg.hooks:set_from_obs        # e.g. a MuJoCo env via set_state(qpos, qvel)

(docs/interventions.md shows one.)
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

import gymnasium as gym
import numpy as np

from symsweep.util.errors import SchemaError

#: ``hook(env, obs, rng) -> obs``
ResetHook = Callable[[gym.Env, np.ndarray, np.random.Generator], np.ndarray]


def _cartpole(env: gym.Env, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """CartPole's state is its observation: (x, x_dot, theta, theta_dot)."""
    env.unwrapped.state = np.array(obs, dtype=np.float64)
    return np.array(env.unwrapped.state, dtype=np.float32)


def _mountain_car(env: gym.Env, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(position, velocity), clipped to the track and the speed limit as a step clips them."""
    u = env.unwrapped
    pos = float(np.clip(obs[0], u.min_position, u.max_position))
    vel = float(np.clip(obs[1], -u.max_speed, u.max_speed))
    u.state = np.array([pos, vel], dtype=np.float64)
    return np.array(u.state, dtype=np.float32)


def _pendulum(env: gym.Env, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Observed (cos th, sin th, th_dot); the state is (th, th_dot), the rate clipped as a step clips it."""
    u = env.unwrapped
    u.state = np.array([np.arctan2(obs[1], obs[0]), np.clip(obs[2], -u.max_speed, u.max_speed)], dtype=np.float64)
    return np.asarray(u._get_obs(), dtype=np.float32)


def _acrobot(env: gym.Env, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Observed (cos th1, sin th1, cos th2, sin th2, dth1, dth2); the rates clipped as a step clips them."""
    u = env.unwrapped
    u.state = np.array([np.arctan2(obs[1], obs[0]), np.arctan2(obs[3], obs[2]),
                        np.clip(obs[4], -u.MAX_VEL_1, u.MAX_VEL_1), np.clip(obs[5], -u.MAX_VEL_2, u.MAX_VEL_2)],
                       dtype=np.float64)
    return np.asarray(u._get_ob(), dtype=np.float32)


#: The built-in hooks, by env ID without its version.
BUILT_IN: dict[str, ResetHook] = {
    "CartPole": _cartpole,
    "MountainCar": _mountain_car,
    "MountainCarContinuous": _mountain_car,
    "Pendulum": _pendulum,
    "Acrobot": _acrobot,
}


def resolve_hook(env_id: str, name: str | None) -> ResetHook:
    """The hook ``name`` (``module:function``), or the built-in one for ``env_id``.

    Raises a SchemaError naming ``env.reset_to`` when there is neither, or the name does not
    import: asking an env for an interventional test it cannot run fails before any work.
    """
    if name:
        module, sep, attr = str(name).partition(":")
        if not sep or not module or not attr:
            raise SchemaError(f"env.reset_to {name!r} must name a function as 'module:function'")
        try:
            hook = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as e:
            raise SchemaError(f"env.reset_to {name!r} does not import: {e}") from None
        if not callable(hook):
            raise SchemaError(f"env.reset_to {name!r} is not a function")
        return hook
    hook = built_in_hook(env_id)
    if hook is not None:
        return hook
    raise SchemaError(
        f"env {env_id!r} cannot start from given states, which test=interventional and test=replay need: "
        f"symsweep has built-in hooks for {', '.join(sorted(BUILT_IN))}; name your own as "
        "env.reset_to=module:function, a function (env, obs, rng) -> obs (docs/interventions.md), or use test=observational"
    )


def built_in_hook(env_id: str) -> ResetHook | None:
    """symsweep's own hook for ``env_id`` (any namespace or version), or None."""
    return BUILT_IN.get(env_id.split("/")[-1].rsplit("-v", 1)[0])
