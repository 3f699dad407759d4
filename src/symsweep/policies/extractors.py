"""Feature extractors for SB3 policies on symsweep simulators.

An MLP fed the pusher's raw state has to learn for itself that ``q1 = pi`` and ``q1 = -pi`` are
the same pose and that what matters for pushing is where the ball is relative to the fingertip
and the target relative to the ball. Handing it those quantities is the usual remedy (MuJoCo's
reacher observes cos/sin of its angles and the fingertip-to-target vector), and it is what lets
PPO learn the push inside the training budget at all.

The extractor lives inside the policy (``policy_kwargs.features_extractor_class``), so the
saved ``.zip`` carries it and the rollouts feed the recorded state unchanged. It is a fixed map
of the observation with no learned weights, applied before SB3's MLP.

``canonical`` builds in a symmetry of the pen with the general canonical rule
(:mod:`symsweep.canonical`): before anything else, the state is brought to its canonical form
under the group its generators generate (``"c4"``: the quarter turns; ``"c4,reflect_x"``: all
of D4), on the pusher's own schema (conf/env/pusher.yaml), with the base link's heading ``q1``
as the reference. Under C4 that is the multiple of 90 degrees that brings ``q1`` into
[-45, 45) degrees, as this extractor always did; a quarter turn is exact in floating point, so
the policy and its critic are exactly invariant. The torques are unchanged by a rotation, so an
invariant policy is what an equivariant one is here (a reflection flips them, which an extractor
cannot do: for a group with mirrors use symsweep.canonical.wrappers). This is the use symsweep's
findings are for: the random policy shows that C4 is a symmetry of the physics, and a policy
built on that needs a quarter of the states to learn. The recipes leave the reflections out on
purpose, so whether a trained policy keeps them stays a finding. Without ``canonical`` the
features are those of the raw frame, and nothing but training pushes an MLP towards invariance
(in practice it does not get there: see docs/pusher.md). The seam, where the canonical element
jumps, is at ``q1`` = 45 degrees + k 90 degrees (docs/canonical.md).
"""

from __future__ import annotations

import functools

import gymnasium as gym
import torch
import yaml
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from symsweep.canonical.extractor import canonical_tensor
from symsweep.canonical.groupfile import build
from symsweep.canonical.rule import Canonicaliser
from symsweep.envs.pusher import STATE_COLUMNS
from symsweep.util.errors import ConfigError

_I = {name: i for i, name in enumerate(STATE_COLUMNS)}


class PusherFeatures(BaseFeaturesExtractor):
    """Raw pusher state (13 columns) -> 25 features on comparable scales.

    Lengths are divided by ``length_scale`` (about the pen's half width) and joint rates by
    ``rate_scale``, so no observation normalisation is needed (train with
    ``normalize.obs: false``; VecNormalize would hand this extractor scaled angles).
    """

    N_FEATURES = 25

    def __init__(
        self,
        observation_space: gym.spaces.Box,
        length_scale: float = 0.2,
        rate_scale: float = 5.0,
        canonical: str | None = None,
    ) -> None:
        if observation_space.shape != (len(STATE_COLUMNS),):
            raise ValueError(f"PusherFeatures reads the pusher's {len(STATE_COLUMNS)} state columns, "
                             f"got observations of shape {observation_space.shape}")
        super().__init__(observation_space, self.N_FEATURES)
        self.length_scale, self.rate_scale, self.canonical = float(length_scale), float(rate_scale), canonical
        self.canon = None if canonical is None else pusher_canonicaliser(str(canonical))
        if self.canon is not None and self.canon.group.mirror is not None:
            raise ConfigError(f"PusherFeatures canonical={canonical!r} generates {self.canon.group.name}, whose mirrors "
                              "flip the torques, which a features extractor cannot; use a rotation group (c4, c2) or "
                              "symsweep.canonical.wrappers.CanonicalVecEnv")

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        if self.canon is not None:
            obs = canonical_tensor(self.canon, obs)
        q1, q2 = obs[:, _I["q1"]], obs[:, _I["q2"]]
        rates = obs[:, _I["dq1"] : _I["dq2"] + 1] / self.rate_scale
        tip = obs[:, _I["tip_x"] : _I["tip_y"] + 1]
        ball = obs[:, _I["ball_x"] : _I["ball_y"] + 1]
        ball_vel = obs[:, _I["ball_vx"] : _I["ball_vy"] + 1]
        radius = obs[:, _I["ball_r"] : _I["ball_r"] + 1]
        target = obs[:, _I["target_x"] : _I["target_y"] + 1]
        link2 = q1 + q2  # absolute angle of the forearm
        to_ball, to_target = ball - tip, target - ball
        s = 1.0 / self.length_scale
        return torch.cat(
            [
                torch.stack([torch.cos(q1), torch.sin(q1), torch.cos(link2), torch.sin(link2), torch.cos(q2),
                             torch.sin(q2)], dim=1),
                rates,
                tip * s,
                ball * s,
                ball_vel,
                radius * s,
                target * s,
                to_ball * s,
                to_target * s,
                torch.linalg.vector_norm(to_ball, dim=1, keepdim=True) * s,
                torch.linalg.vector_norm(to_target, dim=1, keepdim=True) * s,
                torch.linalg.vector_norm(ball, dim=1, keepdim=True) * s,
                torch.linalg.vector_norm(target, dim=1, keepdim=True) * s,
            ],
            dim=1,
        )


@functools.cache
def pusher_canonicaliser(generators: str) -> Canonicaliser:
    """The canonical rule of the group ``generators`` (comma-separated transform specs) on the
    pusher's schema, read from conf/env/pusher.yaml so that it is the one the sweeps use."""
    from symsweep.sweep.grid import (
        config_dir,  # lazy: the extractor is unpickled in rollout workers
    )

    schema = yaml.safe_load((config_dir() / "env" / "pusher.yaml").read_text())["schema"]
    specs = [g.strip() for g in generators.split(",") if g.strip()]
    gf = build(specs, schema, ["q1"], where=f"PusherFeatures canonical={generators!r}")
    return Canonicaliser(gf, STATE_COLUMNS)

