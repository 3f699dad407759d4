"""The PyBullet pusher: D4 equivariance to rounding, a broken C8, contacts, determinism, gym.

Equivariance is tested the billiard way: start from g(initial state), apply g(torques) each
step, simulate, and compare with g(original trajectory). PyBullet is not bit-exactly
equivariant: angles such as ``q1 + pi/2`` round, and Bullet's floor friction directions are
fixed world axes, so a quarter turn solves the x and y friction rows in the other order. The
scene is built so that these rounding differences stay rounding differences (see the module
docstring of symsweep.envs.pusher for the three things that used to amplify them to 1e-5 ..
1e-1); measured, the largest deviation over 50 steps with wall bounces and arm hits is about
2e-12 (m, rad, m/s, rad/s). TOL leaves headroom for other CPUs and libm builds.
"""

from __future__ import annotations

import os
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import symsweep.envs  # noqa: F401 - registers symsweep/Pusher-v0
from symsweep.envs.pusher import STATE_COLUMNS, PusherSim, PusherState
from symsweep.schema.fields import wrap_angle
from symsweep.stages.workers import rollout
from symsweep.sweep.systems import system
from tests.helpers.pusher_group import COL, D4, g_act, g_obs, rot

TOL = 1e-9
STEPS = 50

def run(sim: PusherSim, init: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """Observations (steps + 1, n, 13) from ``init`` (n, 13) under ``actions`` (steps, n, 2)."""
    s = sim.reset_to(init)
    out = [s.obs]
    for a in actions:
        s = sim.step(s, a)
        out.append(s.obs)
    return np.stack(out)


def deviation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a - b| per column, angles compared on the circle."""
    d = np.abs(a - b)
    d[..., :2] = np.abs(wrap_angle(a[..., :2] - b[..., :2]))
    return d


def state(
    q1=0.0, q2=0.0, dq=(0.0, 0.0), ball=(0.0, 0.0), ball_v=(0.0, 0.0), r=0.03, target=(0.0, 0.0)
):
    o = np.zeros(len(STATE_COLUMNS))
    o[[COL["q1"], COL["q2"], COL["dq1"], COL["dq2"]]] = q1, q2, *dq
    o[COL["ball_x"] : COL["ball_x"] + 2] = ball
    o[COL["ball_vx"] : COL["ball_vx"] + 2] = ball_v
    o[COL["ball_r"]] = r
    o[COL["target_x"] : COL["target_x"] + 2] = target
    return o


WALL, HIT = 0, 1  # the two constructed copies


def scenario(sim: PusherSim, n_random: int = 20, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Constructed copies that surely bounce and hit, then random starts with random torques.

    * WALL: the arm folded away, the ball thrown at the +x wall at an angle, no torque.
    * HIT: the ball at rest in the path of link 2, full torque on the base joint.
    * random: starts from the sim's own distribution, the ball thrown in a random direction
      (hard enough to reach a wall before it rolls to a stop), Gaussian torques beyond the
      limits (so clipping is exercised too).
    """
    rng = np.random.default_rng(seed)
    random = sim.sample_initial(n_random, rng)
    random[:, COL["ball_vx"] : COL["ball_vx"] + 2] = rng.normal(scale=0.8, size=(n_random, 2))
    init = np.vstack(
        [
            state(q1=0.9 * np.pi, q2=2.5, ball=(0.2, 0.1), ball_v=(0.8, 0.3)),
            state(q1=0.3, q2=0.5, ball=(0.0, 0.2), r=0.03),
            random,
        ]
    )
    actions = np.clip(rng.normal(scale=2.0, size=(STEPS, init.shape[0], 2)), -1.5, 1.5)
    actions[:, WALL] = 0.0
    actions[:, HIT] = (1.0, 0.0)
    return init, actions


def wall_bounces(traj: np.ndarray, half_width: float) -> np.ndarray:
    """Per copy: did the ball touch a wall and reverse its velocity normal to it?"""
    r = traj[0, :, COL["ball_r"]]
    hit = np.zeros(traj.shape[1], dtype=bool)
    for axis in (0, 1):
        x, v = traj[:, :, COL["ball_x"] + axis], traj[:, :, COL["ball_vx"] + axis]
        at_wall = np.abs(x[1:-1]) + r > half_width - 2e-3
        reversed_ = (v[:-2] * v[2:] < 0) & (v[:-2] * x[1:-1] > 0)  # was moving into that wall
        hit |= (at_wall & reversed_).any(axis=0)
    return hit


def arm_hits(traj: np.ndarray) -> np.ndarray:
    """Per copy: did the ball speed up in some step? Only the arm can do that."""
    speed = np.linalg.norm(traj[:, :, COL["ball_vx"] : COL["ball_vx"] + 2], axis=-1)
    return (np.diff(speed, axis=0) > 0.02).any(axis=0)


@pytest.fixture(scope="module")
def pusher():
    sim = PusherSim()
    init, actions = scenario(sim)
    yield sim, init, actions, run(sim, init, actions)
    sim.close()


# ----------------------------------------------------------------------------- symmetries


@pytest.mark.parametrize("name", list(D4))
def test_d4_equivariance(pusher, name):
    sim, init, actions, traj = pusher
    g = D4[name]
    got = run(sim, g_obs(g, init), g_act(g, actions))
    expected = g_obs(g, traj)
    assert deviation(got, expected).max() < TOL
    # Not vacuous: a wall bounce and arm hits happened, and g really moves the state.
    bounced, hit = wall_bounces(traj, sim.half_width), arm_hits(traj)
    assert bounced[WALL] and hit[HIT]
    assert bounced.sum() >= 2 and hit.sum() >= 3
    if name != "identity":
        assert deviation(expected, traj).max() > 0.1


@pytest.mark.parametrize("k", [1, 3])
def test_c8_is_not_a_symmetry(pusher, k):
    """A 45 degree turn puts the walls elsewhere: trajectories that reach them diverge."""
    sim, init, actions, traj = pusher
    g = rot(k * np.pi / 4)
    got = run(sim, g_obs(g, init), actions)
    per_copy = deviation(got, g_obs(g, traj)).max(axis=(0, 2))
    assert per_copy.max() > 1.0
    assert per_copy[WALL] > 0.1  # the constructed wall bounce
    assert np.mean(per_copy > 0.01) > 0.5
    # before anything reaches a wall, the motion commutes
    np.testing.assert_allclose(got[0], g_obs(g, traj[0]), atol=1e-12)


def test_c8_commutes_when_the_walls_are_out_of_reach():
    """Control: in a pen 16x wider nothing but the walls changes, and C8 commutes to rounding.

    So the walls are the only thing in the scene that is not rotation-invariant (the floor's
    cone friction included).
    """
    sim = PusherSim(half_width=5.0)
    init, actions = scenario(sim, n_random=6, seed=1)
    traj = run(sim, init, actions)
    g = rot(np.pi / 4)
    got = run(sim, g_obs(g, init), actions)
    assert deviation(got, g_obs(g, traj)).max() < TOL
    assert arm_hits(traj).sum() >= 2
    sim.close()


def test_schema_transforms_columns_as_the_physics_does(pusher):
    """conf/env/pusher.yaml acts on the columns exactly like g_obs / g_act (to float32)."""
    from hydra import compose, initialize_config_dir

    from symsweep.schema.transforms import parse_transform
    from symsweep.stages.rollout import check_columns
    from symsweep.sweep.grid import config_dir
    from symsweep.sweep.systems import make_schema, make_sim

    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        env = compose("config", overrides=["env=pusher"]).env
    schema = make_schema(env)
    sim = make_sim(env)
    check_columns(schema, sim.state_columns + sim.action_columns, "env pusher")
    for spec in (
        "identity",
        "c2",
        "c3",
        "c4",
        "c6",
        "c8",
        "rotate",
        "reflect_x",
        "reflect_y",
        "translate_x",
        "translate_y",
        "c4+reflect_x",
    ):
        parse_transform(spec, schema)
    assert "tau1" not in schema.fed_columns and "ball_r" in schema.fed_columns
    _, _, actions, traj = pusher
    flat = traj[:-1].reshape(-1, traj.shape[-1])
    act = actions.reshape(-1, 2)
    cols = {c: flat[:, i] for i, c in enumerate(STATE_COLUMNS)} | {
        "tau1": act[:, 0],
        "tau2": act[:, 1],
    }
    for name, g in D4.items():
        out = schema.apply(cols, g[None], np.zeros((1, 2)), np.zeros(flat.shape[0], dtype=np.int64))
        got = np.column_stack([out[c] for c in STATE_COLUMNS])
        np.testing.assert_allclose(deviation(got, g_obs(g, flat)), 0.0, atol=2e-6, err_msg=name)
        np.testing.assert_allclose(
            np.column_stack([out["tau1"], out["tau2"]]), g_act(g, act), atol=2e-6
        )
    assert sim._clients == []  # building from the config connects nothing


# ----------------------------------------------------------------------------- physics


def test_ball_bounces_off_the_walls_and_stays_in_the_pen(pusher):
    sim, _, _, traj = pusher
    r = traj[0, :, COL["ball_r"]]
    ball = traj[:, :, COL["ball_x"] : COL["ball_x"] + 2]
    # Bullet resolves a contact by pushing the bodies apart after they overlap; a ball thrown
    # at ~2 m/s moves 1 cm per physics step and dents the wall by up to 4 mm (measured 4.3).
    assert np.all(np.abs(ball) <= sim.half_width - r[None, :, None] + 6e-3)
    # The WALL copy: at most the restitution (0.8 x 1.0) of the normal velocity comes back; the
    # step's rolling damping and the floor braking the ball's spin (it still turns the old way
    # after the bounce) take more, measured 0.51.
    vx = traj[:, WALL, COL["ball_vx"]]
    t = int(np.argmax(vx < 0))
    assert 0 < t < 10 and -0.8 < vx[t] / vx[t - 1] < -0.4


def test_the_arm_pushes_the_ball(pusher):
    sim, _, _, traj = pusher
    ball = traj[:, HIT, COL["ball_x"] : COL["ball_x"] + 2]
    assert np.linalg.norm(ball[-1] - ball[0]) > 0.05
    assert np.all(traj[0, :, COL["dq1"]] == 0.0)


def test_torque_and_motor_actuation_agree():
    """The default motor actuation applies the same torques as TORQUE_CONTROL each substep."""
    a, b = PusherSim(actuation="torque"), PusherSim(actuation="motor")
    init, actions = scenario(a, n_random=4, seed=2)
    ta, tb = run(a, init, actions[:30]), run(b, init, actions[:30])
    assert deviation(ta, tb).max() < TOL
    assert arm_hits(ta).any()
    a.close(), b.close()


# ----------------------------------------------------------------------------- determinism


def rollout_seeded(sim: PusherSim, seed: int, n: int = 6, steps: int = 40) -> np.ndarray:
    rng = np.random.default_rng(seed)
    s = sim.reset(n, rng)
    out = [s.obs]
    for _ in range(steps):
        s = sim.step(s, np.clip(rng.normal(scale=2.0, size=(n, 2)), -1.0, 1.0))
        out.append(s.obs)
    return np.stack(out)


def test_same_seed_same_trajectories_on_reused_and_fresh_clients():
    sim = PusherSim()
    a = rollout_seeded(sim, 8)
    rollout_seeded(sim, 10)  # another episode in between, on the same clients
    b = rollout_seeded(sim, 8)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, rollout_seeded(PusherSim(), 8))
    # a client swapped for a fresh one after every episode gives the same again
    np.testing.assert_array_equal(a, rollout_seeded(PusherSim(rebuild_every=1), 8))
    assert not np.array_equal(a[0], rollout_seeded(sim, 9)[0])
    assert arm_hits(a).any()  # contacts happened, so their caches had something to leak


def test_pickles_without_clients_and_reconnects():
    sim = PusherSim(max_batch=6)
    fresh = pickle.loads(pickle.dumps(sim))  # before any reset, as sent to a worker process
    a = rollout_seeded(fresh, 3)
    assert len(fresh._clients) == 6
    clone = pickle.loads(pickle.dumps(fresh))  # live clients are dropped, not copied
    assert clone._clients == []
    np.testing.assert_array_equal(rollout_seeded(clone, 3), a)
    np.testing.assert_array_equal(rollout_seeded(fresh, 3), a)
    with pytest.raises(ValueError, match="max_batch"):
        fresh.reset(7, np.random.default_rng(0))


@pytest.mark.slow  # worker processes or training: minutes, not seconds
def test_parallel_rollout_builds_the_sim_in_workers():
    """Spawned workers build the sim from its config: the same data as in one process."""
    env = {
        "name": "pusher",
        "sim": {"_target_": "symsweep.envs.pusher.PusherSim", "horizon": 6, "max_batch": 3},
    }
    policy = {
        "name": "random",
        "agent": {"_target_": "symsweep.policies.random.GaussianPolicy", "std": 0.5},
    }
    one = rollout(system(env, policy), n_traj=6, seed=0, workers=1)
    two = rollout(system(env, policy), n_traj=6, seed=0, workers=2)
    assert os.getpid() not in two.batch_pids  # built and run in the workers
    for c in STATE_COLUMNS:
        np.testing.assert_array_equal(one.trajs.columns[c], two.trajs.columns[c])
    assert one.trajs.n_traj == 6 and set(one.episode_metrics) == {"success", "final_distance"}


def test_stale_states_cannot_be_stepped():
    sim = PusherSim()
    s0 = sim.reset(2, np.random.default_rng(0))
    sim.step(s0, np.zeros((2, 2)))
    with pytest.raises(RuntimeError, match="stale"):
        sim.step(s0, np.zeros((2, 2)))


def test_reset_some_only_touches_the_chosen_copies():
    actions = np.clip(np.random.default_rng(1).normal(scale=2.0, size=(10, 4, 2)), -1, 1)
    ref_sim, sim = PusherSim(), PusherSim()
    ref = ref_sim.reset(4, np.random.default_rng(5))
    s = sim.reset(4, np.random.default_rng(5))
    for t in range(10):
        if t == 5:
            before = s.obs.copy()
            s = sim.reset_some(s, np.array([1, 3]), np.random.default_rng(6))
            np.testing.assert_array_equal(s.obs[[0, 2]], before[[0, 2]])
            assert np.all(s.obs[[1, 3], COL["ball_x"]] != before[[1, 3], COL["ball_x"]])
            assert np.all(s.obs[[1, 3], COL["dq1"]] == 0.0)  # fresh episodes start at rest
        ref, s = ref_sim.step(ref, actions[t]), sim.step(s, actions[t])
    np.testing.assert_array_equal(s.obs[[0, 2]], ref.obs[[0, 2]])
    assert sim.reset_some(s, np.array([], dtype=int), np.random.default_rng(0)) is s


# ----------------------------------------------------------------------------- distribution


def test_initial_distribution_is_rotation_and_reflection_invariant():
    sim = PusherSim()
    o = sim.sample_initial(20_000, np.random.default_rng(0))  # no PyBullet needed
    q1, q2, r = o[:, COL["q1"]], o[:, COL["q2"]], o[:, COL["ball_r"]]
    ball, target = (
        o[:, COL["ball_x"] : COL["ball_x"] + 2],
        o[:, COL["target_x"] : COL["target_x"] + 2],
    )
    assert np.all(np.abs(q2) <= sim.elbow_range) and np.all((r >= 0.02) & (r <= 0.04))
    assert np.all(np.linalg.norm(ball, axis=1) <= sim.start_radius)
    assert np.all(np.linalg.norm(target, axis=1) <= sim.start_radius)
    assert not sim._overlaps_arm(q1, q2, ball, r).any()
    assert np.all(o[:, [COL["dq1"], COL["dq2"], COL["ball_vx"], COL["ball_vy"]]] == 0.0)
    # q1 uniform on the circle, q2 symmetric about 0
    assert np.allclose([np.cos(q1).mean(), np.sin(q1).mean(), q2.mean()], 0.0, atol=0.03)
    assert np.histogram(q1, bins=8, range=(-np.pi, np.pi))[0].min() > 0.9 * 20_000 / 8
    # ball and target isotropic about the origin, and the ball's place relative to the arm
    # mirror-symmetric (the rejection of overlaps depends on distances only)
    for p in (ball, target):
        assert np.allclose(p.mean(axis=0), 0.0, atol=0.005)
        assert abs(p[:, 0].std() / p[:, 1].std() - 1.0) < 0.03
        assert abs(np.corrcoef(p.T)[0, 1]) < 0.03
    rel = np.arctan2(ball[:, 1], ball[:, 0]) - q1
    assert abs(np.sin(rel).mean()) < 0.02
    # quadrant shares equal: what C4 and the reflections require
    quad = (ball[:, 0] > 0).astype(int) * 2 + (ball[:, 1] > 0)
    assert np.abs(np.bincount(quad, minlength=4) / 20_000 - 0.25).max() < 0.015


# ----------------------------------------------------------------------------- the task


def obs_state(ball, target, tip, r=0.03) -> PusherState:
    o = np.zeros((len(ball), len(STATE_COLUMNS)))
    o[:, COL["ball_x"] : COL["ball_x"] + 2] = ball
    o[:, COL["target_x"] : COL["target_x"] + 2] = target
    o[:, COL["tip_x"] : COL["tip_x"] + 2] = tip
    o[:, COL["ball_r"]] = r
    return PusherState(obs=o, version=0)


def test_reward_pays_for_moving_the_ball_toward_the_target():
    sim = PusherSim()
    target, tip = np.zeros((3, 2)), np.array([[0.2, 0.2]] * 3)
    b0, b1 = np.array([[0.2, 0.0]] * 3), np.array([[0.1, 0.0], [0.3, 0.0], [0.2, 0.0]])
    rew = sim.reward(obs_state(b0, target, tip), np.zeros((3, 2)), obs_state(b1, target, tip))
    dist = np.linalg.norm
    expected = sim.reward_ball * (dist(b0, axis=1) - dist(b1, axis=1)) + sim.reward_tip * (
        dist(tip - b0, axis=1) - dist(tip - b1, axis=1)
    )
    np.testing.assert_allclose(rew, expected)
    assert rew[0] > 0.5 and rew[1] < -0.5 and rew[2] == 0.0
    # a little for bringing the fingertip to the ball, a little less for torque
    prev = obs_state(b0, target, tip)
    closer = obs_state(b0, target, [[0.25, 0.0]] * 3)
    assert np.all(sim.reward(prev, np.zeros((3, 2)), closer) > 0)
    np.testing.assert_allclose(sim.reward(prev, np.ones((3, 2)), prev), -2.0 * sim.torque_cost)


def test_reward_telescopes_over_a_real_push():
    """Progress terms sum to how much closer the ball ended up: the return of a push."""
    sim = PusherSim()
    init, actions = scenario(sim, n_random=0)
    init[HIT, COL["target_x"] : COL["target_x"] + 2] = (-0.2, 0.2)  # where the swept ball goes
    actions[12:, HIT] = 0.0  # one swing: a second turn of the arm would hit the ball again
    s = sim.reset_to(init)
    first, total = s, np.zeros(init.shape[0])
    for a in actions:
        prev, s = s, sim.step(s, a)
        total += sim.reward(prev, a, s)
    (b0, t0), (b1, t1) = sim.distances(first), sim.distances(s)
    cost = sim.torque_cost * np.sum(np.clip(actions, -1, 1) ** 2, axis=(0, 2))
    np.testing.assert_allclose(
        total, sim.reward_ball * (b0 - b1) + sim.reward_tip * (t0 - t1) - cost, atol=1e-9
    )
    assert total[HIT] > 0  # the swing sent the ball toward its target


def test_episode_metrics():
    sim = PusherSim()
    s = obs_state(
        ball=[[0.0, 0.0], [0.0, 0.049], [0.1, 0.0]], target=np.zeros((3, 2)), tip=np.zeros((3, 2))
    )
    m = sim.episode_metrics(s)
    np.testing.assert_array_equal(m["success"], [1.0, 1.0, 0.0])
    np.testing.assert_allclose(m["final_distance"], [0.0, 0.049, 0.1])


# ----------------------------------------------------------------------------- gymnasium


def test_check_env_passes():
    env = gym.make("symsweep/Pusher-v0").unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env, skip_render_check=True)
    assert env.observation_space.shape == (13,) and env.action_space.shape == (2,)
    np.testing.assert_array_equal(env.action_space.high, [1.0, 1.0])


def test_gym_env_is_seeded():
    def episode(env, seed):
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        seq = [obs]
        for _ in range(15):
            obs, *_ = env.step(env.action_space.sample())
            seq.append(obs)
        return np.stack(seq)

    env = gym.make("symsweep/Pusher-v0").unwrapped
    a = episode(env, 11)
    np.testing.assert_array_equal(a, episode(env, 11))
    np.testing.assert_array_equal(a, episode(gym.make("symsweep/Pusher-v0").unwrapped, 11))
    assert not np.array_equal(a[0], episode(env, 12)[0])
    assert a.dtype == np.float32
