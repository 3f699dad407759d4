"""Fixed group elements, the ones a scan sweeps: rot<deg>, mirror<deg>, shift<offset>.

Each must be exactly the element its name says (rot90 is c4, mirror0 is reflect_y), act on the
billiard's columns the way the physics does (the transformed rollout is the rollout of the
transformed start), and sweep with Hydra's own ``range()``.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from symsweep.envs.billiard import BilliardSim, BilliardState
from symsweep.schema.parse import parse_schema
from symsweep.schema.transforms import parse_transform, sort_key
from symsweep.sweep.grid import expand
from symsweep.sweep.systems import validate
from symsweep.util.errors import TransformError
from tests.helpers.cli import ONE_SPLIT, read_table, run_cli
from tests.test_transforms import S2, S3

BILLIARD = parse_schema(OmegaConf.load(Path(__file__).resolve().parents[1] / "conf/env/billiard.yaml").schema)
LINE = parse_schema({"frame": {"dim": "1d", "axes": ["x"], "bounds": {"x": [0.0, 1.0]}, "anchor": "p"},
                     "fields": {"p": {"kind": "point", "columns": ["x"]}}})


def element(spec: str, schema=S2, n: int = 3) -> tuple[np.ndarray, np.ndarray]:
    anchor = np.zeros((n, schema.frame.dim))
    return parse_transform(spec, schema).sample(n, np.random.default_rng(0), anchor)


@pytest.mark.parametrize("fixed,named", [("rot90", "c4"), ("rot90_z", "c4"), ("rot180", "c2"), ("rot-90", "c4+c4+c4"),
                                         ("rot45", "c8"), ("mirror0", "reflect_y"), ("mirror90", "reflect_x"),
                                         ("mirror45", "c4+reflect_x"), ("mirror-45", "c4+reflect_y")])
def test_a_fixed_element_is_the_element_its_name_says(fixed, named):
    np.testing.assert_allclose(element(fixed)[0], element(named)[0], atol=1e-12)
    assert not parse_transform(fixed, S2).is_random


@pytest.mark.parametrize("degrees", [0.0, 22.5, 30.0, -60.0, 135.0])
def test_mirrors_are_involutions_that_keep_their_line(degrees):
    R = element(f"mirror{degrees}")[0][0]
    phi = np.deg2rad(degrees)
    line = np.array([np.cos(phi), np.sin(phi)])
    np.testing.assert_allclose(R @ R, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(R @ line, line, atol=1e-12)
    np.testing.assert_allclose(R @ np.array([-line[1], line[0]]), -np.array([-line[1], line[0]]), atol=1e-12)
    # and in 3d the mirror plane holds the rotation axis (z): the in-plane part is the 2d mirror
    R3 = element(f"mirror{degrees}_z", S3)[0][0]
    np.testing.assert_allclose(R3[:2, :2], R, atol=1e-12)
    np.testing.assert_allclose(R3[2], [0.0, 0.0, 1.0], atol=1e-12)


def test_a_fixed_shift_moves_every_start_by_the_offset_wrapped_into_the_bounds():
    t = parse_transform("shift1.5_x", S2)  # x bounds [-1, 1]: a shift of 1.5 wraps
    assert not t.is_random
    start = np.array([[-0.9, 0.0], [0.0, 1.0], [0.4, -1.0]])
    _, b = t.sample(3, np.random.default_rng(0), start)
    np.testing.assert_allclose(start[:, 0] + b[:, 0], [0.6, -0.5, -0.1], atol=1e-12)
    np.testing.assert_allclose(b[:, 1], 0.0)
    # a shift of 0 is the identity, and the same offset twice is the same element for any seed
    np.testing.assert_allclose(parse_transform("shift0_x", S2).sample(3, np.random.default_rng(1), start)[1], 0.0,
                               atol=1e-15)
    _, again = t.sample(3, np.random.default_rng(99), start)
    np.testing.assert_array_equal(b, again)


@pytest.mark.parametrize("spec", ["rot90", "mirror45", "mirror22.5", "rot30"])
def test_the_billiard_transformed_is_the_billiard_of_the_transformed_start(spec):
    """What the transform does to recorded columns is what the physics does: far from the walls
    (the only thing that breaks the plane's O(2)) every rotation and mirror commutes with a step."""
    sim = BilliardSim(half_width=50.0)  # walls out of reach: every rotation and mirror commutes
    rng = np.random.default_rng(0)
    n, steps = 8, 40
    state = sim.reset(n, rng)
    forces = rng.normal(scale=1.0, size=(steps, n, 2))  # well under max_force: no clipping
    R, _ = element(spec, BILLIARD, n)
    g = R[0]

    def run(s, f):
        rows = []
        for k in range(steps):
            obs, act = sim.observe(s), f[k]
            rows.append(np.concatenate([obs, act], axis=1))
            s = sim.step(s, act)
        return np.stack(rows, 1).reshape(n * steps, -1)  # trajectory-major rows

    cols = list(sim.state_columns + sim.action_columns)
    plain = run(state, forces)
    moved = run(BilliardState(pos=state.pos @ g.T, vel=state.vel @ g.T), forces @ g.T)
    t = parse_transform(spec, BILLIARD)
    row_traj = np.repeat(np.arange(n), steps)
    out = t.apply({c: plain[:, i] for i, c in enumerate(cols)}, R, np.zeros((n, 2)), row_traj)
    for c in ("x0", "y0", "vx0", "vy0", "fx0", "fy0"):
        np.testing.assert_allclose(out[c], moved[:, cols.index(c)], atol=1e-9, err_msg=c)


@pytest.mark.parametrize("spec,schema,needle", [
    ("rot", S2, "unknown transform"),
    ("shift0.5", S2, "unknown transform"),
    ("rot45_x", S2, "only rotates in its plane"),
    ("mirror45", LINE, "1d frame"),
    ("shift0.5_q", S2, "axis 'q'"),
    ("rot45_x", S3, "does not fit the frame"),  # the yaw is measured about z
])
def test_bad_fixed_elements_are_refused_with_the_reason(spec, schema, needle):
    with pytest.raises(TransformError, match=needle):
        parse_transform(spec, schema)


def test_a_scan_sorts_by_its_number():
    names = ["rot10_z", "rot5_z", "rot180_z", "identity", "c4", "rot0_z", "shift1.0_x", "shift0.25_x"]
    assert sorted(names, key=sort_key) == ["identity", "c4", "rot0_z", "rot5_z", "rot10_z", "rot180_z",
                                           "shift0.25_x", "shift1.0_x"]


def test_hydra_range_sweeps_the_angle_and_every_cell_validates():
    cfgs = expand(["transform=rotate_by", "transform.angle=range(0,181,45)"])
    assert [c.transform.spec for c in cfgs] == ["rot0_z", "rot45_z", "rot90_z", "rot135_z", "rot180_z"]
    for c in cfgs:
        validate(c)
    cfgs = expand(["env=uav_wind", "policy=random_uav", "transform=reflect_by", "transform.angle=0,30"])
    assert [validate(c)[1].spec for c in cfgs] == ["mirror0_z", "mirror30_z"]
    cfgs = expand(["transform=translate_by", "transform.offset=range(0,1.01,0.5)"])
    assert [c.transform.spec for c in cfgs] == ["shift0.0_x", "shift0.5_x", "shift1.0_x"]


@pytest.mark.parametrize("spec,identity", [("rot0_z", True), ("rot360", True), ("rot-720", True), ("c1", True),
                                           ("shift0_x", True), ("shift2.0_x", True), ("shift0.5_x", False),
                                           ("rot45", False), ("mirror0", False), ("rot0+mirror90", False)])
def test_a_scans_zero_is_an_identity_control(spec, identity):
    assert parse_transform(spec, S2).is_identity is identity  # S2's x bounds are 2 wide


@pytest.mark.slow
def test_a_scan_runs_as_a_sweep_whose_zero_is_the_control(workdir):
    r = run_cli(["-m", "symsweep", "+experiment=quick", "transform=rotate_by", "transform.angle=90,0,45",
                 "data.n_traj=300", "discriminator.max_steps=6", "hydra/launcher=basic", *ONE_SPLIT, "-m"], workdir)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    table = read_table(workdir / "outputs/quick/table.csv")
    assert [t for (_, _, t) in table] == ["rot0_z", "rot45_z", "rot90_z"]  # in the scan's order
    # the report drew the scan: its points, its plot, and the set it found symmetric
    with open(workdir / "outputs/quick/scan_rot_z.csv") as fh:
        assert [float(r["value"]) for r in csv.DictReader(fh)] == [0.0, 45.0, 90.0]
    assert (workdir / "outputs/quick/scan_rot_z.png").stat().st_size > 0
    assert "billiard/random**: symmetric at" in (workdir / "outputs/quick/scan_rot_z.md").read_text()
    # without a zero there is no control, and the sweep stops before any work
    r = run_cli(["-m", "symsweep", "+experiment=quick", "transform=rotate_by", "transform.angle=45,90",
                 "experiment_name=nozero", "-m"], workdir)
    assert r.returncode == 2 and "no identity control" in r.stderr
