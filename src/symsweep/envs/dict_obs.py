"""A Box-observation env seen through a Dict observation: named groups of its entries.

Robotics envs (gymnasium-robotics' ``observation``/``achieved_goal``/``desired_goal``) and many
Minari datasets have Dict observations, but no env that gymnasium itself ships does. This
wrapper makes one from any Box env, so the Dict path (flattening by key, a Minari dataset of
Dict observations, its recovered env) runs end to end on a small physics whose symmetries are
known. It records its constructor arguments (``RecordConstructorArgs``), so the env's spec,
and a Minari dataset recorded from it, carry the wrapper: ``recover_environment()`` puts it
back.

``keys={"velocity": [1], "position": [0]}`` observes MountainCar as
``{"position": [x], "velocity": [v]}``: gymnasium orders a Dict space's keys, so the flat
columns are position then velocity, whatever order the mapping gives.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np


class DictObservation(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    def __init__(self, env: gym.Env, keys: dict[str, list[int]]) -> None:
        gym.utils.RecordConstructorArgs.__init__(self, keys=keys)
        gym.ObservationWrapper.__init__(self, env)
        box = env.observation_space
        if not isinstance(box, gym.spaces.Box) or len(box.shape) != 1:
            raise ValueError(f"DictObservation wraps an env with a flat Box observation, not {box}")
        self.keys = {str(k): [int(i) for i in v] for k, v in keys.items()}
        self.observation_space = gym.spaces.Dict(
            {k: gym.spaces.Box(box.low[idx], box.high[idx], dtype=box.dtype) for k, idx in self.keys.items()}
        )

    def observation(self, observation: np.ndarray) -> dict[str, np.ndarray]:
        return {k: np.asarray(observation)[idx] for k, idx in self.keys.items()}
