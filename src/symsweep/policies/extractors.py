"""Feature extractors for SB3 policies on symsweep simulators.

An MLP fed the pusher's raw state has to learn for itself that ``q1 = pi`` and ``q1 = -pi`` are
the same pose and that what matters for pushing is where the ball is relative to the fingertip
and the target relative to the ball. Handing it those quantities is the usual remedy (MuJoCo's
reacher observes cos/sin of its angles and the fingertip-to-target vector), and it is what lets
PPO learn the push inside the training budget at all.

The extractor lives inside the policy (``policy_kwargs.features_extractor_class``), so the
saved ``.zip`` carries it and the rollouts feed the recorded state unchanged. It is a fixed map
of the observation with no learned weights, applied before SB3's MLP.

``canonical="c4"`` builds in the pen's quarter-turn symmetry (C4, and with it C2). Before
anything else the state is turned by the multiple of 90 degrees that brings the base link's
heading ``q1`` into [-45, 45) degrees. A quarter turn of the state moves ``q1`` one sector on,
so both land on the same canonical state: the policy and its critic are exactly invariant
under C4 (a quarter turn is exact in floating point: it swaps and negates coordinates). The
torques are unchanged by a rotation, so an invariant policy is what an equivariant one is
here. This is the use symsweep's findings are for: the random policy shows that C4 is a
symmetry of the physics, and a policy built on that needs a quarter of the states to learn.
The reflections are left out on purpose, so whether a trained policy keeps them stays a
finding. Without ``canonical`` the features are those of the raw frame, and nothing but
training pushes an MLP towards invariance (in practice it does not get there: see docs/pusher.md).
"""

from __future__ import annotations

import math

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
        if canonical not in (None, "c4"):
            raise ValueError(f"canonical must be None or 'c4', not {canonical!r}")
        super().__init__(observation_space, self.N_FEATURES)
        self.length_scale, self.rate_scale, self.canonical = float(length_scale), float(rate_scale), canonical

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        q1, q2 = obs[:, _I["q1"]], obs[:, _I["q2"]]
        rates = obs[:, _I["dq1"] : _I["dq2"] + 1] / self.rate_scale
        tip = obs[:, _I["tip_x"] : _I["tip_y"] + 1]
        ball = obs[:, _I["ball_x"] : _I["ball_y"] + 1]
        ball_vel = obs[:, _I["ball_vx"] : _I["ball_vy"] + 1]
        radius = obs[:, _I["ball_r"] : _I["ball_r"] + 1]
        target = obs[:, _I["target_x"] : _I["target_y"] + 1]
        if self.canonical == "c4":
            quarter = torch.floor((q1 + math.pi / 4) / (math.pi / 2))  # the sector q1 points into
            q1 = q1 - quarter * (math.pi / 2)
            turns = torch.remainder(quarter, 4).long()
            tip, ball, ball_vel, target = (_quarter_turns(v, -turns) for v in (tip, ball, ball_vel, target))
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


def _quarter_turns(v: torch.Tensor, k: torch.Tensor) -> torch.Tensor:
    """Rotate each row (x, y) of v by k[i] quarter turns, exactly: by swapping and negating."""
    x, y = v[:, 0], v[:, 1]
    k = torch.remainder(k, 4)
    nx = torch.where(k == 0, x, torch.where(k == 1, -y, torch.where(k == 2, -x, y)))
    ny = torch.where(k == 0, y, torch.where(k == 1, x, torch.where(k == 2, -y, -x)))
    return torch.stack([nx, ny], dim=1)
