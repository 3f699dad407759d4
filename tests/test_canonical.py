"""The canonical forms (symsweep.canonical): invariance of the rule, and the wrapped env's
equivariance end to end, on billiard (D4), the UAV (O(2) about z) and the pusher (D4)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import yaml

from symsweep.canonical.groupfile import build, dump, load, parse
from symsweep.canonical.rule import Canonicaliser
from symsweep.canonical.wrappers import CanonicalWrapper
from symsweep.envs.billiard import BilliardSim
from symsweep.envs.gym_wrapper import SimEnv
from symsweep.envs.uav_wind import STATE_COLUMNS as UAV_COLUMNS
from symsweep.envs.uav_wind import UAVWindSim
from symsweep.groups.algebra import INF, element_name
from symsweep.schema.transforms import parse_transform
from symsweep.sweep.grid import config_dir
from symsweep.util.errors import ConfigError, SymsweepError


def env_schema(*names: str) -> dict:
    """An env config's schema, later configs' fields added (uav_wind_full adds the orientation)."""
    schema: dict = {}
    for name in names:
        s = yaml.safe_load((config_dir() / "env" / f"{name}.yaml").read_text())["schema"]
        schema.setdefault("frame", s.get("frame"))
        schema.setdefault("fields", {}).update(s["fields"])
    return schema


def uav_group():
    return load(config_dir() / "groups" / "uav_o2.yaml")


def named_elements(c: Canonicaliser, rng: np.random.Generator) -> list[tuple[str, np.ndarray]]:
    """Each element as a transform spec, made by the transforms module (not by the rule's own
    matrices): every element of a finite group; the generators and 24 fixed angles of an infinite one."""
    frame = c.schema.frame
    if c.group.n != INF:
        specs = [element_name(kind, turn, frame) for kind, turn in c.group.elements()]
    else:
        degrees = rng.uniform(-180, 180, size=24).round(3)
        specs = [f"rot{d}_z" for d in degrees] + [f"mirror{d}_z" for d in degrees[:12]] + ["reflect_x", "c4+reflect_x"]
    out = []
    for spec in specs:
        R, _ = parse_transform(spec, c.schema).sample(1, rng, np.zeros((1, frame.dim)))
        out.append((spec, R[0]))
    return out


def assert_invariant(c: Canonicaliser, states: np.ndarray, rng: np.random.Generator) -> None:
    base, G = c.canonicalise(states)
    assert not np.allclose(G, np.eye(c.dim))  # the rule moves most states: a no-op would pass trivially
    for spec, g in named_elements(c, rng):
        moved = c.act(np.broadcast_to(g, (len(states), c.dim, c.dim)), states)
        assert not np.allclose(moved, states) or spec.startswith("rot0")
        np.testing.assert_allclose(c.canonicalise(moved)[0], base, rtol=0, atol=1e-9, err_msg=spec)


def test_billiard_canonical_form_is_d4_invariant():
    c = Canonicaliser(build(["c4", "reflect_x"], env_schema("billiard")), BilliardSim().state_columns,
                      BilliardSim().action_columns)
    rng = np.random.default_rng(0)
    states = rng.uniform(-1, 1, size=(2000, 4))
    assert_invariant(c, states, rng)
    canon = c.canonicalise(states)[0]
    heading = np.arctan2(canon[:, 1], canon[:, 0])  # the anchor (pos) lands in the fundamental wedge
    assert heading.min() >= 0 and heading.max() <= np.pi / 4


def test_uav_canonical_form_is_o2_invariant_with_orientation_and_wind():
    c = Canonicaliser(uav_group(), UAV_COLUMNS, UAVWindSim.action_columns)
    assert c.invariant_columns == ("reached1", "reached2")  # everything else is a field the group moves
    rng = np.random.default_rng(1)
    sim = UAVWindSim()
    s = sim.reset(500, rng)
    s = dataclasses.replace(s, vel=rng.normal(size=(500, 3)), omega=rng.normal(size=(500, 3)))
    states = sim.observe(s).copy()
    assert_invariant(c, states, rng)
    canon = c.canonicalise(states)[0]
    to1 = canon[:, 19:21] - canon[:, 0:2]
    assert np.abs(to1[:, 1]).max() < 1e-9 and (to1[:, 0] > 0).all()  # target 1 dead ahead along +x
    assert (canon[:, 23] - canon[:, 1] >= 0).all()  # and target 2 on the +y side: the mirror is used up


def test_pusher_canonical_form_is_d4_invariant():
    from symsweep.envs.pusher import STATE_COLUMNS, PusherSim

    c = Canonicaliser(build(["c4", "reflect_x"], env_schema("pusher"), ["q1"]), STATE_COLUMNS, PusherSim.action_columns)
    rng = np.random.default_rng(2)
    sim = PusherSim()
    states = sim.sample_initial(1000, rng)
    states[:, 2:4] = rng.normal(size=(1000, 2))
    states[:, 4:6] = sim.tip(states[:, 0], states[:, 1])
    states[:, 8:10] = rng.normal(scale=0.1, size=(1000, 2))
    assert_invariant(c, states, rng)
    q1 = c.canonicalise(states)[0][:, 0]
    assert q1.min() >= 0 and q1.max() <= np.pi / 4


def test_c4_alone_keeps_reflections_distinct():
    """A C4 canonical form is invariant under quarter turns and not under a mirror: the rule
    builds in exactly the group it is given."""
    c = Canonicaliser(build(["c4"], env_schema("billiard")), BilliardSim().state_columns)
    rng = np.random.default_rng(3)
    states = rng.uniform(-1, 1, size=(500, 4))
    assert_invariant(c, states, rng)
    mirrored = states * np.array([-1, 1, -1, 1])
    assert not np.isclose(c.canonicalise(mirrored)[0], c.canonicalise(states)[0], atol=1e-6).all(axis=1).any()


# ---------------------------------------------------------------------- the wrapped env, end to end


class LinearPolicy:
    """A fixed, deterministic policy of the canonical observation: scaled tanh of a random map."""

    def __init__(self, n_obs: int, high: np.ndarray, scale: np.ndarray, seed: int = 0) -> None:
        rng = np.random.default_rng(seed)
        self.W = rng.normal(size=(len(high), n_obs)) / np.sqrt(n_obs)
        self.b = rng.normal(size=len(high))
        self.high, self.scale = high, scale

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.high * np.tanh(self.W @ (obs / self.scale) + self.b)


def rollout(env: CanonicalWrapper, policy: LinearPolicy, state, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """The raw (env-frame) observations and env actions of one deterministic episode from ``state``."""
    obs, info = env.reset(seed=0, options={"state": state})
    raw, actions = [env.unwrapped.sim.observe(env.unwrapped._state)[0].copy()], []
    for _ in range(steps):
        a = env.env_action(policy(obs))
        obs, _, terminated, truncated, _ = env.step(policy(obs))
        actions.append(a)
        raw.append(env.unwrapped.sim.observe(env.unwrapped._state)[0].copy())
        if terminated or truncated:
            break
    return np.array(raw), np.array(actions)


def assert_equivariant(env, policy, s0, gs0, g, steps, atol):
    c = env.canon
    raw, act = rollout(env, policy, s0, steps)
    graw, gact = rollout(env, policy, gs0, steps)
    assert len(raw) == len(graw) > 10
    n = len(raw)
    np.testing.assert_allclose(graw[0], c.act(g[None], raw[:1])[0], rtol=0, atol=1e-9)  # it did start at g s0
    np.testing.assert_allclose(graw, c.act(np.broadcast_to(g, (n, c.dim, c.dim)), raw), rtol=0, atol=atol)
    np.testing.assert_allclose(gact, c.act(np.broadcast_to(g, (len(act), c.dim, c.dim)), act, "action"), rtol=0,
                               atol=atol)
    assert np.ptp(raw[:, 0]) > 0.05  # it moved


def test_billiard_wrapped_env_is_equivariant_end_to_end():
    sim = BilliardSim()
    env = CanonicalWrapper(SimEnv(sim, obs_dtype=np.float64), build(["c4", "reflect_x"], env_schema("billiard")))
    policy = LinearPolicy(4, sim.action_high.astype(float), np.ones(4))
    rng = np.random.default_rng(4)
    for _, g in named_elements(env.canon, rng):
        s0 = sim.reset(1, rng)
        gs0 = sim.reset_to(env.canon.act(g[None], sim.observe(s0)), rng)  # nothing is hidden
        assert_equivariant(env, policy, s0, gs0, g, 64, 1e-9)


def uav_state(s, g: np.ndarray):
    """The UAV state ``g s``, hidden wind included: the gusts' amplitudes and the mean wind turn
    with the vehicle, so that the wind it meets later is the image of the original's."""
    det = np.linalg.det(g)
    heading = np.stack([np.cos(s.yaw), np.sin(s.yaw), np.zeros_like(s.yaw)], -1) @ g.T

    def v(a):
        return np.asarray(a) @ g.T

    return dataclasses.replace(
        s, pos=v(s.pos), vel=v(s.vel), thrust_dir=v(s.thrust_dir), omega=det * v(s.omega),
        yaw=np.arctan2(heading[:, 1], heading[:, 0]), yaw_rate=det * s.yaw_rate, wind_mean=v(s.wind_mean),
        gust_amp=np.einsum("ij,nkj->nki", g, s.gust_amp), target1=v(s.target1), target2=v(s.target2))


def test_uav_wrapped_env_is_equivariant_end_to_end():
    sim = UAVWindSim(substeps=1)
    env = CanonicalWrapper(SimEnv(sim, obs_dtype=np.float64), uav_group())
    scale = np.array([100.0] * 3 + [5.0] * 3 + [1.0] * 4 + [1.0] * 3 + [5.0] * 3 + [20.0, 1.0, 1.0] + [100.0] * 6
                     + [1.0, 1.0])
    policy = LinearPolicy(len(UAV_COLUMNS), sim.action_high.astype(float), scale)
    rng = np.random.default_rng(5)
    for _, g in named_elements(env.canon, rng)[::3]:
        s0 = sim.reset(1, rng)
        assert_equivariant(env, policy, s0, uav_state(s0, g), g, 120, 1e-6)


def test_the_wrapper_limits_actions_to_the_disc_a_continuous_group_keeps():
    """SO(2) does not keep the square of velocity commands; the env's clip of a turned command
    would break equivariance, so the wrapper limits the in-plane command to the inscribed disc."""
    sim = UAVWindSim()
    env = CanonicalWrapper(SimEnv(sim), uav_group())
    env.reset(seed=0)
    a = env.env_action(np.array([15.0, 15.0, 3.0, 2.0]))
    assert np.hypot(a[0], a[1]) == pytest.approx(15.0, rel=1e-6) and a[2] == pytest.approx(3.0)
    assert abs(a[3]) == pytest.approx(1.5)  # the yaw rate clipped to its bound, its sign the element's
    d4 = CanonicalWrapper(SimEnv(BilliardSim()), build(["c4", "reflect_x"], env_schema("billiard")))
    d4.reset(seed=0)
    assert np.abs(d4.env_action(np.array([5.0, 5.0]))).tolist() == [5.0, 5.0]  # D4 keeps the square


@pytest.mark.slow
def test_pusher_wrapped_env_is_equivariant_end_to_end():
    from symsweep.envs.pusher import PusherSim

    sim = PusherSim(max_batch=1)
    env = CanonicalWrapper(SimEnv(sim, obs_dtype=np.float64), build(["c4", "reflect_x"], env_schema("pusher"), ["q1"]))
    scale = np.array([1, 1, 5, 5] + [0.2] * 4 + [1, 1, 0.03, 0.2, 0.2])
    policy = LinearPolicy(13, sim.action_high.astype(float), scale)
    rng = np.random.default_rng(6)
    for _, g in named_elements(env.canon, rng)[1::2]:
        obs0 = sim.observe(sim.reset_to(sim.sample_initial(1, rng))).copy()
        # PyBullet keeps D4 to rounding, not exactly: a short episode. Each start is made just
        # before its episode, since a PyBullet state is stale once the sim moves on.
        raw, _ = rollout(env, policy, sim.reset_to(obs0), 30)
        graw, _ = rollout(env, policy, sim.reset_to(env.canon.act(g[None], obs0)), 30)
        assert np.ptp(raw[:, 6]) + np.ptp(raw[:, 0]) > 0.01  # it moved
        np.testing.assert_allclose(graw, env.canon.act(np.broadcast_to(g, (len(raw), 2, 2)), raw), rtol=0, atol=1e-6)


# ---------------------------------------------------------------------- group files


def test_a_group_file_round_trips_and_states_its_group(tmp_path):
    gf = build(["c4", "reflect_x"], env_schema("billiard"), ["pos", "vel"], source={"env": "billiard"})
    path = dump(gf, tmp_path / "group.yaml", header="test")
    back = load(path)
    assert (back.name, back.generators, back.reference) == ("D4", ("c4", "reflect_x"), ("pos", "vel"))
    raw = yaml.safe_load(path.read_text())
    assert raw["group"] == {"name": "D4", "order": 8, "escnn": "flipRot2dOnR2(N=4)"}
    assert not list(tmp_path.glob(".*.tmp"))  # written through a temporary, renamed into place


@pytest.mark.parametrize(("change", "message"), [
    ({"group": {"name": "D8"}}, "group.name is 'D8', but generators"),
    ({"generators": "c4"}, "generators must be a list"),
    ({"generators": ["c4", "translate_x"]}, r"generators\[1\] \('translate_x'\) is a translation element"),
    ({"generators": ["c5_q"]}, r"generators\[0\] \('c5_q'\)"),
    ({"reference": ["nope"]}, r"reference\[0\] \('nope'\): 'nope' is not an observation field"),
    ({"colour": 1}, "unknown key 'colour'"),
    ({"schema": {"frame": {"dim": "2d"}}}, "schema must have 'frame' and 'fields'"),
])
def test_a_hand_written_group_file_is_checked_naming_the_file_and_key(tmp_path, change, message):
    raw = {"generators": ["c4", "reflect_x"], "schema": env_schema("billiard"), **change}
    path = tmp_path / "mine.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(SymsweepError, match=message) as err:
        Canonicaliser(load(path), BilliardSim().state_columns)
    assert str(path) in str(err.value)
    with pytest.raises(ConfigError, match="no such group file"):
        load(tmp_path / "missing.yaml")
    assert parse({"generators": ["rotate_z"], "schema": env_schema("uav_wind")}, "inline").name == "SO(2)"


def test_the_features_extractor_is_the_same_rule_in_torch():
    import torch
    from gymnasium.spaces import Box

    from symsweep.canonical.extractor import CanonicalFeatures

    columns = list(BilliardSim().state_columns)
    group = {"generators": ["c4", "reflect_x"], "schema": env_schema("billiard")}  # as SB3 stores it in a .zip
    f = CanonicalFeatures(Box(-np.inf, np.inf, shape=(4,)), group=group, obs_columns=columns)
    rng = np.random.default_rng(7)
    states = rng.uniform(-1, 1, size=(200, 4))
    base = f(torch.as_tensor(states, dtype=torch.float64))
    np.testing.assert_allclose(base.numpy(), f.canon.canonicalise(states)[0], atol=1e-12)
    for _, g in named_elements(f.canon, rng):
        moved = f.canon.act(np.broadcast_to(g, (200, 2, 2)), states)
        torch.testing.assert_close(f(torch.as_tensor(moved, dtype=torch.float64)), base, atol=1e-9, rtol=0)
    with pytest.raises(ConfigError, match="obs_columns names 4 columns"):
        CanonicalFeatures(Box(-np.inf, np.inf, shape=(5,)), group=group, obs_columns=columns)
