"""The billiard simulator as the exact-symmetry oracle: D4 equivariance, broken C8, gravity."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import symsweep.envs  # noqa: F401  (registers symsweep/Billiard-v0)
from symsweep.envs.billiard import BilliardSim, BilliardState

I2 = np.eye(2)
C4 = np.array([[0.0, -1.0], [1.0, 0.0]])
RX = np.diag([-1.0, 1.0])  # reflect_x: x -> -x
RY = np.diag([1.0, -1.0])

D4 = {
    "identity": I2,
    "c2": C4 @ C4,
    "c4": C4,
    "c4^3": C4 @ C4 @ C4,
    "reflect_x": RX,
    "reflect_y": RY,
    "c4+reflect_x": RX @ C4,  # c4 first, then reflect_x: the diagonal y = x
    "c4+reflect_y": RY @ C4,  # the anti-diagonal
}


def rot(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def g_vec(g, arr):
    """Act with the 2x2 matrix ``g`` on the last axis (length 2) of ``arr``."""
    return np.einsum("ij,...j->...i", g, arr)


def g_obs(g, obs, n_balls):
    """Act on observations (..., n_balls * 4) laid out as x, y, vx, vy per ball."""
    o = obs.reshape(*obs.shape[:-1], n_balls, 2, 2)  # (..., ball, [pos, vel], xy)
    return g_vec(g, o).reshape(obs.shape)


def g_act(g, act, n_balls):
    a = act.reshape(*act.shape[:-1], n_balls, 2)
    return g_vec(g, a).reshape(act.shape)


def simulate(sim, state, forces):
    """Observations (steps + 1, n, n_obs) from ``state`` under ``forces`` (steps, n, n_act)."""
    obs = [sim.observe(state)]
    for f in forces:
        state = sim.step(state, f)
        obs.append(sim.observe(state))
    return np.stack(obs)


def setup(sim, n=64, steps=64, seed=0, force_scale=3.0):
    rng = np.random.default_rng(seed)
    state = sim.reset(n, rng)
    # large enough that some components exceed max_force and get clipped
    forces = rng.normal(scale=force_scale, size=(steps, n, len(sim.action_columns)))
    return state, forces


def transformed_run(sim, g, state, forces):
    gstate = BilliardState(pos=g_vec(g, state.pos), vel=g_vec(g, state.vel))
    return simulate(sim, gstate, g_act(g, forces, sim.n_balls))


@pytest.mark.parametrize("name", list(D4))
@pytest.mark.parametrize("n_balls", [1, 3])
def test_d4_equivariance_exact(name, n_balls):
    g = D4[name]
    sim = BilliardSim(n_balls=n_balls)
    state, forces = setup(sim, seed=list(D4).index(name))
    traj = simulate(sim, state, forces)
    gtraj = transformed_run(sim, g, state, forces)
    expected = g_obs(g, traj, n_balls)
    np.testing.assert_allclose(gtraj, expected, atol=1e-12, rtol=0)
    # the test is not vacuous: the balls hit walls, forces are clipped, and g moves the state
    assert np.abs(traj[..., 0::4]).max() > 0.9 * sim.L or np.abs(traj[..., 1::4]).max() > 0.9 * sim.L
    assert np.any(np.abs(forces) > sim.action_high[0])
    if name != "identity":
        assert np.abs(expected - traj).max() > 0.1


def test_walls_are_actually_hit():
    """Positions stay in the box and bounces are elastic, so equivariance covers wall hits."""
    sim = BilliardSim(n_balls=2)
    state, forces = setup(sim, n=128)
    traj = simulate(sim, state, forces)
    o = traj.reshape(*traj.shape[:2], 2, 2, 2)  # (step, n, ball, [pos, vel], xy)
    assert np.all(np.abs(o[:, :, :, 0]) <= sim.L)
    # a ball just inside the right wall, moving right, bounces back with its velocity negated
    st0 = BilliardState(pos=np.array([[[0.99, 0.0]]]), vel=np.array([[[1.0, 0.5]]]))
    st1 = BilliardSim(n_balls=1).step(st0, np.zeros((1, 2)))
    np.testing.assert_allclose(st1.pos[0, 0], [2 * 1.0 - (0.99 + 0.05), 0.025], atol=1e-15)
    np.testing.assert_allclose(st1.vel[0, 0], [-1.0, 0.5], atol=1e-15)


@pytest.mark.parametrize("k", [1, 3])
def test_c8_rotation_is_not_a_symmetry(k):
    g = rot(k * np.pi / 4)
    sim = BilliardSim(n_balls=1)
    state, forces = setup(sim, n=128, seed=5)
    traj = simulate(sim, state, forces)
    gtraj = transformed_run(sim, g, state, forces)
    diff = np.abs(gtraj - g_obs(g, traj, 1))
    assert diff.max() > 0.5
    # most trajectories end up visibly different
    per_traj = diff.max(axis=(0, 2))
    assert np.mean(per_traj > 0.1) > 0.5
    # but before anything hits a wall or the force box, the motion does commute
    np.testing.assert_allclose(gtraj[0], g_obs(g, traj[0], 1), atol=1e-12)


def test_c8_commutes_without_walls_and_clipping():
    """Control: with a huge box and no clipping, a 45 degree rotation commutes (to rounding)."""
    sim = BilliardSim(n_balls=1, half_width=1e6, max_force=1e9)
    g = rot(np.pi / 4)
    state, forces = setup(sim, n=32, seed=2)
    traj = simulate(sim, state, forces)
    gtraj = transformed_run(sim, g, state, forces)
    np.testing.assert_allclose(gtraj, g_obs(g, traj, 1), atol=1e-9)


@pytest.mark.parametrize("name,commutes", [("reflect_x", True), ("identity", True), ("reflect_y", False), ("c4", False), ("c2", False)])
def test_gravity_leaves_only_reflect_x(name, commutes):
    g = D4[name]
    sim = BilliardSim(n_balls=2, gravity=1.0)
    state, forces = setup(sim, seed=11)
    traj = simulate(sim, state, forces)
    gtraj = transformed_run(sim, g, state, forces)
    expected = g_obs(g, traj, 2)
    if commutes:
        np.testing.assert_allclose(gtraj, expected, atol=1e-12, rtol=0)
    else:
        diff = np.abs(gtraj - expected)
        assert diff.max() > 0.5
        assert np.mean(diff.max(axis=(0, 2)) > 0.1) > 0.5


def test_reset_distribution_is_isotropic_and_inside_disc():
    sim = BilliardSim(n_balls=1, init_radius=0.5)
    st = sim.reset(20000, np.random.default_rng(0))
    r = np.linalg.norm(st.pos[:, 0], axis=-1)
    assert r.max() <= 0.5
    # area-uniform: P(r < 0.5 / sqrt 2) = 1/2
    assert abs(np.mean(r < 0.5 / np.sqrt(2)) - 0.5) < 0.02
    for q in (st.pos[:, 0], st.vel[:, 0]):
        assert abs(q[:, 0].mean()) < 0.02 and abs(q[:, 1].mean()) < 0.02
        assert abs(q[:, 0].std() / q[:, 1].std() - 1) < 0.03


def test_init_radius_must_fit():
    with pytest.raises(ValueError):
        BilliardSim(init_radius=2.0, half_width=1.0)


# ----------------------------------------------------------------------------- gymnasium


def make_env():
    return gymnasium.make("symsweep/Billiard-v0").unwrapped


def test_check_env_passes():
    env = make_env()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env, skip_render_check=True)
    assert env.observation_space.shape == (4,)
    assert env.action_space.shape == (2,)


def rollout(env, seed, steps=64):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    arng = np.random.default_rng(123)
    truncated = False
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = env.step(arng.uniform(-5, 5, size=2).astype(np.float32))
        assert reward == 0.0 and not terminated
        out.append(obs)
    return np.stack(out), truncated


def test_same_seed_same_trajectory():
    env = make_env()
    a, trunc_a = rollout(env, seed=7)
    b, _ = rollout(env, seed=7)
    np.testing.assert_array_equal(a, b)
    assert trunc_a  # the 64th step ends the episode
    c, _ = rollout(make_env(), seed=7)
    np.testing.assert_array_equal(a, c)
    d, _ = rollout(env, seed=8)
    assert not np.array_equal(a[0], d[0])
    assert a.dtype == np.float32 and env.observation_space.contains(a[0])


def test_gym_env_runs_the_batched_physics():
    env = make_env()
    obs, _ = env.reset(seed=3)
    sim = BilliardSim()
    state = BilliardState(pos=obs[None, None, :2].astype(np.float64), vel=obs[None, None, 2:].astype(np.float64))
    # observations are float32; reset the env's internal state to the float32 values too
    env._state = BilliardState(pos=state.pos.copy(), vel=state.vel.copy())
    act = np.array([1.5, -7.0], np.float32)  # -7 is clipped to -5
    obs2, *_ = env.step(act)
    ref = sim.observe(sim.step(state, act[None].astype(np.float64)))[0].astype(np.float32)
    np.testing.assert_array_equal(obs2, ref)


def mirror(deg):
    """The reflection across the line at ``deg`` degrees from the x axis."""
    c, s = np.cos(np.deg2rad(2 * deg)), np.sin(np.deg2rad(2 * deg))
    return np.array([[c, s], [s, -c]])


def turned_runs(sim, g, seed=0, n=64, steps=64):
    """(recorded trajectory acted on by g, trajectory from g s0 under g a) in the recorded frame."""
    rng = np.random.default_rng(seed)
    obs0 = sim.observe(sim.reset(n, rng))
    forces = rng.normal(scale=3.0, size=(steps, n, 2))
    traj = simulate(sim, sim.reset_to(obs0, rng), forces)
    gtraj = simulate(sim, sim.reset_to(g_obs(g, obs0, 1), rng), g_act(g, forces, 1))
    return g_obs(g, traj, 1), gtraj


@pytest.mark.parametrize("k", range(4))
def test_turned_frame_mirrors_are_exact(k):
    """Recorded in a frame turned by 30 degrees, the box's mirror lines lie at 30 + 45k."""
    sim = BilliardSim(frame_deg=30.0)
    expected, gtraj = turned_runs(sim, mirror(30.0 + 45.0 * k), seed=k)
    np.testing.assert_allclose(gtraj, expected, atol=1e-9, rtol=0)
    assert np.abs(expected[..., :2]).max() > 0.9  # the walls are in play


@pytest.mark.parametrize("deg", [0.0, 45.0, 31.0])
def test_turned_frame_breaks_the_axes_mirrors(deg):
    """reflect_y (the line at 0), the diagonal and a line 1 degree off are not symmetries there."""
    sim = BilliardSim(frame_deg=30.0)
    expected, gtraj = turned_runs(sim, mirror(deg), seed=7, n=128)
    assert np.abs(gtraj - expected).max() > 0.05


def test_turned_frame_zero_is_the_box_frame():
    a, b = BilliardSim(), BilliardSim(frame_deg=0.0)
    state, forces = setup(a, seed=3)
    np.testing.assert_array_equal(simulate(a, state, forces), simulate(b, state, forces))
