"""Feature extractors for SB3 policies on symsweep simulators.

An MLP fed the pusher's raw state has to learn for itself that ``q1 = pi`` and ``q1 = -pi`` are
the same pose and that what matters for pushing is where the ball is relative to the fingertip
and the target relative to the ball. Handing it those quantities is the usual remedy (MuJoCo's
reacher observes cos/sin of its angles and the fingertip-to-target vector), and it is what lets
PPO learn the push inside the training budget at all.

The extractor lives inside the policy (``policy_kwargs.features_extractor_class``), so the
saved ``.zip`` carries it and the rollouts feed the recorded state unchanged. It is a fixed map
of the observation with no learned weights, applied before SB3's MLP, and it commutes with the
pen's rotations in the sense that matters: every input is either a rotation-invariant scalar or
a vector that rotates with the frame, except ``cos/sin q1``, which rotate too. So it neither
helps nor hinders a policy being equivariant.
"""

from __future__ import annotations

import gymnasium as gym
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from symsweep.envs.pusher import STATE_COLUMNS

_I = {name: i for i, name in enumerate(STATE_COLUMNS)}


class PusherFeatures(BaseFeaturesExtractor):
    """Raw pusher state (13 columns) -> 25 features on comparable scales.

    Lengths are divided by ``length_scale`` (about the pen's half width) and joint rates by
    ``rate_scale``, so no observation normalisation is needed (train with
    ``normalize.obs: false``; VecNormalize would hand this extractor scaled angles).
    """

    N_FEATURES = 25

    def __init__(self, observation_space: gym.spaces.Box, length_scale: float = 0.2, rate_scale: float = 5.0) -> None:
        if observation_space.shape != (len(STATE_COLUMNS),):
            raise ValueError(f"PusherFeatures reads the pusher's {len(STATE_COLUMNS)} state columns, "
                             f"got observations of shape {observation_space.shape}")
        super().__init__(observation_space, self.N_FEATURES)
        self.length_scale, self.rate_scale = float(length_scale), float(rate_scale)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        q1, q2 = obs[:, _I["q1"]], obs[:, _I["q2"]]
        link2 = q1 + q2  # absolute angle of the forearm
        rates = obs[:, _I["dq1"] : _I["dq2"] + 1] / self.rate_scale
        tip = obs[:, _I["tip_x"] : _I["tip_y"] + 1]
        ball = obs[:, _I["ball_x"] : _I["ball_y"] + 1]
        ball_vel = obs[:, _I["ball_vx"] : _I["ball_vy"] + 1]
        radius = obs[:, _I["ball_r"] : _I["ball_r"] + 1]
        target = obs[:, _I["target_x"] : _I["target_y"] + 1]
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
