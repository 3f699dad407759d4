"""The scripted pusher (the demonstrator the RL policies are cloned from) and PusherFeatures.

The controller must be exactly equivariant (it should add no preferred direction of its own,
so any the trained policies show is theirs) and must actually do the task, well above random.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from symsweep.envs.pusher import STATE_COLUMNS, PusherSim
from symsweep.policies.extractors import PusherFeatures
from symsweep.policies.push_expert import PushExpert
from symsweep.policies.random import GaussianPolicy
from symsweep.util.errors import ConfigError
from tests.helpers.pusher_group import D4, g_act, g_obs, rot


def episodes(sim: PusherSim, policy, n: int, seed: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """All observations (horizon, n, 13) and the end-of-episode metrics of n episodes."""
    rng = np.random.default_rng(seed)
    s = sim.reset(n, rng)
    seen = []
    for _ in range(sim.horizon):
        seen.append(sim.observe(s))
        s = sim.step(s, policy.act(sim.observe(s), rng))
    return np.stack(seen), sim.episode_metrics(s)


@pytest.fixture(scope="module")
def expert_run():
    sim = PusherSim()
    expert = PushExpert(sim)
    obs, metrics = episodes(sim, expert, 64, seed=0)
    yield sim, expert, obs, metrics
    sim.close()


@pytest.mark.parametrize("name", [*D4, "rotate_0.7", "rotate_0.7+reflect_x"])
def test_the_expert_is_equivariant(expert_run, name):
    """act(g s) = g act(s) on states from real pushes: torques keep their sign under rotations
    and flip under reflections, for every rotation (the controller does not know about walls)."""
    sim, expert, obs, _ = expert_run
    g = {"rotate_0.7": rot(0.7), "rotate_0.7+reflect_x": np.diag([-1.0, 1.0]) @ rot(0.7)}.get(name, D4.get(name))
    states = obs.reshape(-1, obs.shape[-1])
    got = expert.act(g_obs(g, states))
    want = g_act(g, expert.act(states))
    close = np.isclose(got, want, atol=1e-9).all(axis=1)
    # The controller switches between modes at thresholds; a state within rounding of one may
    # switch differently once transformed. Those must be vanishingly rare, and nothing else may
    # differ.
    assert close.mean() > 0.999, f"{(~close).sum()} of {len(close)} states act differently under {name}"
    assert np.abs(want).max() > 0.5  # not vacuous: the torques are far from zero


def test_the_expert_pushes_the_ball_to_the_target_far_more_often_than_random(expert_run):
    sim, _, obs, metrics = expert_run
    _, random = episodes(sim, GaussianPolicy(sim, std=2.0), 64, seed=0)
    start = np.linalg.norm(obs[0, :, 6:8] - obs[0, :, 11:13], axis=1)
    assert metrics["success"].mean() > 0.35 > 0.15 > random["success"].mean()
    assert metrics["final_distance"].mean() < 0.7 * start.mean() < random["final_distance"].mean()


def test_the_expert_refuses_other_simulators():
    from symsweep.envs.billiard import BilliardSim

    with pytest.raises(TypeError, match="PusherSim"):
        PushExpert(BilliardSim())


def test_pusher_features_are_continuous_across_the_angle_wrap():
    from gymnasium.spaces import Box

    f = PusherFeatures(Box(-np.inf, np.inf, shape=(len(STATE_COLUMNS),)))
    rng = np.random.default_rng(0)
    obs = rng.normal(scale=0.1, size=(8, len(STATE_COLUMNS)))
    a, b = obs.copy(), obs.copy()
    a[:, 0], b[:, 0] = np.pi - 1e-7, -np.pi + 1e-7  # the same heading, either side of the wrap
    fa, fb = f(torch.as_tensor(a, dtype=torch.float32)), f(torch.as_tensor(b, dtype=torch.float32))
    assert fa.shape == (8, PusherFeatures.N_FEATURES)
    torch.testing.assert_close(fa, fb, atol=1e-5, rtol=0)
    # And the features do depend on the state (not a constant map).
    assert not torch.allclose(f(torch.as_tensor(obs, dtype=torch.float32)), fa)


def test_pusher_features_refuse_another_observation_shape():
    from gymnasium.spaces import Box

    with pytest.raises(ValueError, match="13 state columns"):
        PusherFeatures(Box(-1.0, 1.0, shape=(27,)))


def test_c4_canonical_features_are_invariant_under_quarter_turns_only(expert_run):
    """canonical='c4': a quarter turn of the state gives the same features (so the policy is
    exactly C4-invariant); a reflection or an eighth of a turn does not."""
    from gymnasium.spaces import Box

    _, _, obs, _ = expert_run
    states = obs.reshape(-1, obs.shape[-1])[::7]
    f = PusherFeatures(Box(-np.inf, np.inf, shape=(len(STATE_COLUMNS),)), canonical="c4")

    def feats(x: np.ndarray) -> torch.Tensor:
        return f(torch.as_tensor(x, dtype=torch.float64).float())

    base = feats(states)
    for name in ("c4", "c2", "c4^3"):
        moved = feats(g_obs(D4[name], states))
        # Sector boundaries: a state whose heading is within rounding of a boundary may land on
        # the other side once turned; those are the only ones allowed to differ.
        same = torch.isclose(moved, base, atol=1e-4).all(dim=1)
        assert same.float().mean() > 0.999, name
    for g in (D4["reflect_x"], rot(np.pi / 4)):
        assert not torch.isclose(feats(g_obs(g, states)), base, atol=1e-3).all(dim=1).any()
    with pytest.raises(ConfigError, match=r"canonical='d4'.*generators\[0\] \('d4'\)"):
        PusherFeatures(Box(-np.inf, np.inf, shape=(len(STATE_COLUMNS),)), canonical="d4")
    with pytest.raises(ConfigError, match="generates D4, whose mirrors flip the torques"):
        PusherFeatures(Box(-np.inf, np.inf, shape=(len(STATE_COLUMNS),)), canonical="c4,reflect_x")
