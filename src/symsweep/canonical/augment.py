"""Symmetry augmentation, the alternative to a canonical form: every transition an off-policy
algorithm collects is stored again transformed by elements of the group.

If the dynamics and the reward are invariant under g, then ``(g s, g a, r, g s')`` is a
transition the env could have produced, so adding it teaches the critic (and, through it, the
actor) the symmetry without restricting the policy's inputs. A finite group adds one copy per
element other than the identity; an infinite one ``copies`` elements drawn afresh for every
step from the buffer's own seeded generator, so a run is reproducible.

It is an SB3 ``ReplayBuffer`` (``replay_buffer_class`` of SAC, TD3, DDPG), because that is where
SB3 stores transitions whatever collects them; ``buffer_size`` counts the copies too. SB3
stores a Box action *scaled* to [-1, 1]; each copy's action is unscaled, transformed and scaled
back. A turned action can leave the box (the square under a non-square group): it is stored as
it is, since clipping it would make the transition false; no policy can output it, so it only
informs the critic about actions just outside the policy's reach. Check that the reward is
invariant before using this: symsweep's verdicts are about the trajectories, not the reward.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer

from symsweep.canonical.groupfile import load, parse
from symsweep.canonical.rule import Canonicaliser
from symsweep.groups.algebra import INF
from symsweep.util.errors import ConfigError


class AugmentedReplayBuffer(ReplayBuffer):
    """A replay buffer that stores each added transition and its images under the group.

    ``group`` is a group file's path or contents; ``obs_columns`` and ``action_columns`` name the
    env's columns in order. Extra keyword arguments go to SB3's ``ReplayBuffer``.
    """

    def __init__(self, buffer_size: int, observation_space: spaces.Space, action_space: spaces.Space,
                 device: Any = "auto", n_envs: int = 1, *, group: Mapping[str, Any] | str | Path,
                 obs_columns: Sequence[str], action_columns: Sequence[str], copies: int = 4, seed: int = 0,
                 **kwargs: Any) -> None:
        super().__init__(buffer_size, observation_space, action_space, device, n_envs=n_envs, **kwargs)
        if not isinstance(action_space, spaces.Box):
            raise ConfigError("AugmentedReplayBuffer needs continuous (Box) actions")
        gf = parse(dict(group), "replay_buffer_kwargs.group") if isinstance(group, Mapping) else load(group)
        self.canon = Canonicaliser(gf, obs_columns, action_columns)
        self.copies, self._rng = int(copies), np.random.default_rng(seed)
        if self.canon.group.n == INF and self.copies < 1:
            raise ConfigError(f"replay_buffer_kwargs.copies must be >= 1 for {gf.name}, got {copies}")
        self._low, self._high = action_space.low.astype(np.float64), action_space.high.astype(np.float64)

    def elements(self) -> np.ndarray:
        """The elements the next transition is copied under: a finite group's non-identity
        elements, or ``copies`` fresh draws from an infinite one."""
        if self.canon.group.n == INF:
            return self.canon.sample(self.copies, self._rng)
        return self.canon.elements()[1:]  # elements() lists the identity (rotation by 0) first

    def transformed_action(self, g: np.ndarray, scaled: np.ndarray) -> np.ndarray:
        """A stored (scaled) action's image under ``g``, scaled as SB3 stores it."""
        a = self._low + 0.5 * (np.asarray(scaled, np.float64) + 1.0) * (self._high - self._low)
        moved = self.canon.act(np.broadcast_to(g, (len(a), self.canon.dim, self.canon.dim)), a, "action")
        return 2.0 * (moved - self._low) / (self._high - self._low) - 1.0

    def add(self, obs: np.ndarray, next_obs: np.ndarray, action: np.ndarray, reward: np.ndarray,
            done: np.ndarray, infos: list[dict[str, Any]]) -> None:
        super().add(obs, next_obs, action, reward, done, infos)
        shape = np.shape(obs)
        for g in self.elements():
            G = np.broadcast_to(g, (self.n_envs, self.canon.dim, self.canon.dim))
            moved = [self.canon.act(G, np.reshape(x, (self.n_envs, -1))).reshape(shape).astype(np.float32)
                     for x in (obs, next_obs)]
            act = self.transformed_action(g, np.reshape(action, (self.n_envs, -1))).reshape(np.shape(action))
            super().add(moved[0], moved[1], act.astype(np.float32), reward, done, infos)
