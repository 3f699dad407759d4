"""The canonical rule as an SB3 features extractor: the policy's own first layer.

It lives inside the saved ``.zip`` (``policy_kwargs.features_extractor_class``), so whatever
feeds the policy raw observations gets the invariant policy with no wrapper around the env.
Being a features extractor, it changes only what the policy *sees*: actions stay in the env's
frame, so the policy is invariant, not equivariant. That is right where the group does not act
on the actions (the pusher's torques under rotations) and wrong where it does (a velocity
command): use :class:`~symsweep.canonical.wrappers.CanonicalVecEnv` there. It must see raw
observations: ``VecNormalize`` scales each column, and a scaled state is not the scaled turn of
one (train with ``normalize.obs: false``).

The group is given as the contents of a group file (a mapping) or as a path to one; a mapping
is what SB3 stores in the ``.zip``, so a saved policy does not depend on where it is loaded.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from symsweep.canonical.groupfile import load, parse
from symsweep.canonical.rule import Canonicaliser
from symsweep.util.errors import ConfigError


def canonicaliser_from(group: Mapping[str, Any] | str | Path, obs_columns: Sequence[str],
                       where: str = "features_extractor_kwargs.group") -> Canonicaliser:
    """A Canonicaliser of observations only, from a group file's contents or its path."""
    gf = parse(dict(group), where) if isinstance(group, Mapping) else load(group)
    return Canonicaliser(gf, obs_columns)


def canonical_tensor(canon: Canonicaliser, obs: torch.Tensor) -> torch.Tensor:
    """``canon(obs)`` for a batch tensor, on its device and in its dtype.

    The rule is numpy's (one implementation for every form); it has no weights to train, and
    observations carry no gradient, so leaving torch for it costs a copy and nothing else."""
    x = obs.detach().cpu().numpy().astype(np.float64)
    return torch.as_tensor(canon.canonicalise(x)[0], dtype=obs.dtype, device=obs.device)


class CanonicalFeatures(BaseFeaturesExtractor):
    """Raw observations -> their canonical form, flat; SB3's MLP follows."""

    def __init__(self, observation_space: gym.spaces.Box, group: Mapping[str, Any] | str, obs_columns: Sequence[str]):
        if observation_space.shape != (len(obs_columns),):
            raise ConfigError(f"CanonicalFeatures: obs_columns names {len(obs_columns)} columns, the observations "
                              f"have shape {observation_space.shape}")
        super().__init__(observation_space, len(obs_columns))
        self.canon = canonicaliser_from(group, obs_columns)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return canonical_tensor(self.canon, obs)
