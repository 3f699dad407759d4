"""The UAV simulator's symmetries, proven exactly: transform the state and the commands,
simulate, and compare with the transformed trajectory.

Rotations about z and the x and y reflections commute with the dynamics (gravity and the
ground are along z). The z reflection and rotations about x or y do not, because of gravity.
"""

from __future__ import annotations

from dataclasses import fields, replace

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import symsweep.envs  # noqa: F401 - registers the env IDs
from symsweep.envs.uav_wind import UAVState, UAVWindSim
from symsweep.schema.geometry import rotation_matrices
from tests.helpers.cli import ONE_SPLIT

STEPS = 150
TOL = 1e-6


def _act(M: np.ndarray, s: UAVState) -> UAVState:
    """g acting on the full state: points and vectors by M, axial with det(M), yaw mirrored."""
    det = np.linalg.det(M)

    def vec(v):
        return v @ M.T

    heading = np.stack([np.cos(s.yaw), np.sin(s.yaw), np.zeros_like(s.yaw)], axis=-1) @ M.T
    sense = det * M[2, 2]  # +1 keeps the sense of rotation about z, -1 flips it
    return replace(
        s,
        pos=vec(s.pos),
        vel=vec(s.vel),
        thrust_dir=vec(s.thrust_dir),
        omega=det * vec(s.omega),
        yaw=np.arctan2(heading[:, 1], heading[:, 0]),
        yaw_rate=sense * s.yaw_rate,
        wind_mean=vec(s.wind_mean),
        gust_amp=s.gust_amp @ M.T,
        target1=vec(s.target1),
        target2=vec(s.target2),
    )


def _act_on_commands(M: np.ndarray, a: np.ndarray) -> np.ndarray:
    sense = np.linalg.det(M) * M[2, 2]
    return np.column_stack([a[:, :3] @ M.T, sense * a[:, 3]])


def _run(sim: UAVWindSim, s: UAVState, actions: np.ndarray) -> np.ndarray:
    out = []
    for a in actions:
        out.append(sim.observe(s))
        s = sim.step(s, a)
    return np.stack(out)


def _observe_transformed(sim, M, traj_states) -> np.ndarray:
    return np.stack([sim.observe(_act(M, s)) for s in traj_states])


def _states(sim, s, actions):
    out = []
    for a in actions:
        out.append(s)
        s = sim.step(s, a)
    return out


def _compare(M: np.ndarray) -> float:
    """Max deviation between g(trajectory) and the trajectory from g(start), g(commands)."""
    sim = UAVWindSim()
    rng = np.random.default_rng(3)
    s0 = sim.reset(64, rng)
    s0 = replace(s0, pos=s0.pos + np.array([0.0, 0.0, -300.0]))  # high enough never to land
    actions = rng.normal(scale=[3.0, 3.0, 1.0, 0.5], size=(STEPS, 64, 4))
    expected = _observe_transformed(sim, M, _states(sim, s0, actions))
    got = _run(sim, _act(M, s0), np.stack([_act_on_commands(M, a) for a in actions]))
    diff = np.abs(got - expected)
    yaw = UAVWindSim.state_columns.index("yaw")
    diff[..., yaw] = np.abs(np.angle(np.exp(1j * (got[..., yaw] - expected[..., yaw]))))
    return float(diff.max())


SYMMETRIES = {
    "rotate_z(0.7)": rotation_matrices(np.array([0.7]), 3, 2)[0],
    "c4_z": rotation_matrices(np.array([np.pi / 2]), 3, 2)[0],
    "reflect_x": np.diag([-1.0, 1.0, 1.0]),
    "reflect_y": np.diag([1.0, -1.0, 1.0]),
}
BROKEN = {
    "reflect_z": np.diag([1.0, 1.0, -1.0]),
    "rotate_x(0.7)": rotation_matrices(np.array([0.7]), 3, 0)[0],
    "rotate_y(0.7)": rotation_matrices(np.array([0.7]), 3, 1)[0],
}


@pytest.mark.parametrize("name", SYMMETRIES)
def test_symmetries_commute_with_the_dynamics(name):
    assert _compare(SYMMETRIES[name]) < TOL


@pytest.mark.parametrize("name", BROKEN)
def test_gravity_breaks_the_others(name):
    assert _compare(BROKEN[name]) > 1.0


def test_hover_lasts_about_a_minute_and_drifts_with_the_wind():
    sim = UAVWindSim()
    s = sim.reset(256, np.random.default_rng(0))
    s = replace(s, pos=s.pos + np.array([0.0, 0.0, -300.0]))
    steps = 0
    while not sim.done(s).all() and steps < 2000:
        s = sim.step(s, np.zeros((256, 4)))
        steps += 1
    endurance = steps * sim.dt
    assert 45.0 < endurance < 100.0
    # With zero commanded velocity, drag still carries the vehicle downwind.
    windy = np.linalg.norm(s.wind_mean, axis=1) > 5.0
    along = np.einsum("ij,ij->i", s.vel[windy], s.wind_mean[windy])
    assert np.all(along > 0)


def test_thin_warm_air_drains_the_battery_faster():
    sim = UAVWindSim()
    rho_cold_low = sim.air_density(np.array([-20.0]), np.array([-10.0]))
    rho_hot_high = sim.air_density(np.array([-200.0]), np.array([40.0]))
    assert rho_hot_high < rho_cold_low
    assert sim._power(np.array(20.0), rho_hot_high) > sim._power(np.array(20.0), rho_cold_low)


def test_stepped_gusts_match_the_wind_function():
    """A step turns the gusts' phases instead of calling sin; the wind stays the same function."""
    sim = UAVWindSim()
    rng = np.random.default_rng(1)
    s = sim.reset(64, rng)
    wind = slice(
        UAVWindSim.state_columns.index("wind_x"), UAVWindSim.state_columns.index("wind_z") + 1
    )
    for _ in range(600):
        s = sim.step(s, rng.normal(scale=[3.0, 3.0, 1.0, 0.5], size=(64, 4)))
    np.testing.assert_allclose(sim.observe(s)[:, wind], sim.wind(s, s.t), rtol=0, atol=1e-9)
    # A state of plain (n, 3) arrays, without the cache, steps the same.
    plain = replace(s, **{f.name: np.array(getattr(s, f.name), order="C") for f in fields(s)})
    a = rng.normal(scale=[3.0, 3.0, 1.0, 0.5], size=(64, 4))
    np.testing.assert_allclose(
        sim.observe(sim.step(plain, a)), sim.observe(sim.step(s, a)), rtol=0, atol=1e-9
    )
    # and so does one with some copies reset (BatchedSim.reset_some)
    mixed = sim.reset_some(s, np.array([0, 5]), rng)
    obs = sim.observe(sim.step(mixed, a))
    np.testing.assert_allclose(obs[6:], sim.observe(sim.step(s, a))[6:], rtol=0, atol=1e-9)
    assert obs[0, UAVWindSim.state_columns.index("battery")] > 0.99


# The UAV's state is unbounded (positions, wind) and its commands are in physical units, both on
# purpose; check_env says it would prefer otherwise, and nothing else.
@pytest.mark.filterwarnings("ignore:.*(symmetric and normalized space|infinity):UserWarning")
def test_check_env_and_seeded_reproducibility():
    env = gym.make("symsweep/UAVWind-v0")
    check_env(env.unwrapped)
    assert env.observation_space.shape == (len(UAVWindSim.state_columns),) == (27,)
    runs = []
    for _ in range(2):
        obs, _ = env.reset(seed=11)
        env.action_space.seed(11)
        seq = [obs]
        for _ in range(20):
            obs, *_ = env.step(env.action_space.sample())
            seq.append(obs)
        runs.append(np.stack(seq))
    np.testing.assert_array_equal(runs[0], runs[1])


@pytest.mark.slow
def test_tiny_uav_sweep_end_to_end(workdir):
    from tests.helpers.cli import read_table, run_cli

    # The random policy only (the experiment's rl policy would be trained first; its sweep is
    # tests/test_train_policy.py's), with 2 rollout batches, so the rollout runs in a pool of
    # worker processes started from a joblib (loky) job.
    r = run_cli(
        [
            "-m",
            "symsweep",
            "+experiment=uav_wind",
            "hydra.sweeper.params.policy=random_uav",
            "transform=identity,rotate_x,reflect_z",
            "data.n_traj=300",
            *ONE_SPLIT,
            "data.rollout_batch=150",
            "discriminator.max_steps=9",
            "-m",
        ],
        workdir,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    table = read_table(workdir / "outputs/uav_wind/table.csv")
    # Confounded cells add their interventional re-run (<transform>@intervened) as an extra row.
    assert {("uav_wind", "random", t) for t in ("identity", "rotate_x", "reflect_z")} <= set(table)
    assert all(row["verdict"] != "failed" for row in table.values())
    (rollout,) = (workdir / "data/rollouts/uav_wind/random").glob("*.parquet")
    from symsweep.data.store import read_trajectories

    trajs = read_trajectories(rollout, ["x", "battery"])
    assert np.all(
        np.diff(trajs.t)[np.diff(trajs.traj_id) == 0] == pytest.approx(1.0)
    )  # stride 10 at 10 Hz


def test_uav_schema_refuses_rotations_it_cannot_apply():
    from hydra import compose, initialize_config_dir

    from symsweep.schema.transforms import parse_transform
    from symsweep.sweep.grid import config_dir
    from symsweep.sweep.systems import make_schema
    from symsweep.util.errors import TransformError

    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        base = make_schema(compose("config", overrides=["env=uav_wind"]).env)
        full = make_schema(compose("config", overrides=["env=uav_wind_full"]).env)
    for spec in ("rotate_x", "rotate_y", "rotate_z", "reflect_z", "translate_z"):
        parse_transform(spec, base)
    parse_transform("rotate_z", full)
    with pytest.raises(TransformError, match="yaw"):
        parse_transform("rotate_x", full)
