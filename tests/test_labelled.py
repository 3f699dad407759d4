"""Stage 2 (label_and_transform) on a small billiard rollout."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from symsweep.data.labelled import TEST, TRAIN, VAL
from symsweep.data.store import read_trajectories, write_trajectories
from symsweep.data.trajectories import Trajectories
from symsweep.envs.billiard import BilliardSim
from symsweep.policies.random import GaussianPolicy
from symsweep.schema.parse import parse_schema
from symsweep.schema.transforms import parse_transform
from symsweep.stages.simulate import simulate
from symsweep.stages.transform import label_and_transform, read_labelled
from symsweep.util.errors import DataError
from symsweep.util.seeding import rng_for

CONF = Path(__file__).resolve().parents[1] / "conf" / "env" / "billiard.yaml"
SCHEMA = parse_schema(OmegaConf.load(CONF).schema)
FRACTIONS = {"train": 0.5, "val": 0.2, "test": 0.3}  # 120 trajectories -> 60 / 24 / 36, all even
N_TRAJ = 120
SEED = 3

C4 = np.array([[0.0, -1.0], [1.0, 0.0]])
DETERMINISTIC = {
    "c2": -np.eye(2),
    "c4": C4,
    "reflect_x": np.diag([-1.0, 1.0]),
    "reflect_y": np.diag([1.0, -1.0]),
    "c4+reflect_x": np.diag([-1.0, 1.0]) @ C4,
}
ALL_SPECS = ["identity", *DETERMINISTIC, "c8", "rotate", "translate_x", "translate_y", "c4+translate_x"]


@pytest.fixture(scope="module")
def rollout():
    sim = BilliardSim()
    trajs = simulate(sim, GaussianPolicy(sim, std=2.0), N_TRAJ, np.random.default_rng(0), batch=50)
    trajs.meta = {"kind": "rollout", "schema": SCHEMA.to_dict()}
    return trajs


@pytest.fixture(scope="module")
def labelled(rollout):
    return {
        spec: label_and_transform(rollout, SCHEMA, parse_transform(spec, SCHEMA), SEED, FRACTIONS)
        for spec in ALL_SPECS
    }


def per_traj(trajs, c):
    """(n_traj, T) array of a column (all billiard trajectories have the same length)."""
    return trajs.columns[c].reshape(trajs.n_traj, -1)


def test_rollout_shape(rollout):
    assert rollout.n_traj == N_TRAJ
    assert np.all(rollout.lengths == 64)
    assert set(SCHEMA.columns) <= set(rollout.columns)
    assert all(v.dtype == np.float32 for v in rollout.columns.values())


@pytest.mark.parametrize("spec", ALL_SPECS)
def test_each_split_is_half_transformed(labelled, spec):
    d = labelled[spec]
    assert d.label.shape == d.split.shape == (N_TRAJ,)
    assert set(np.unique(d.split)) == {TRAIN, VAL, TEST}
    sizes = {s: int((d.split == s).sum()) for s in (TRAIN, VAL, TEST)}
    assert sizes == {TRAIN: 60, VAL: 24, TEST: 36}
    for s in (TRAIN, VAL, TEST):
        lab = d.label[d.split == s]
        assert set(np.unique(lab)) <= {0, 1}
        assert 2 * int(lab.sum()) == len(lab)


def test_odd_split_sizes_round_down(rollout):
    sub = rollout.select(np.arange(rollout.n_traj) < 61)
    d = label_and_transform(sub, SCHEMA, parse_transform("c4", SCHEMA), SEED, {"train": 1, "val": 1, "test": 1})
    for s in (TRAIN, VAL, TEST):
        lab = d.label[d.split == s]
        assert int(lab.sum()) == len(lab) // 2
    assert len(d.split) == 61


def test_splits_shared_across_transforms_labels_not(labelled, rollout):
    ref = labelled["identity"].split
    for spec in ALL_SPECS:
        np.testing.assert_array_equal(labelled[spec].split, ref, err_msg=spec)
    # labels are drawn afresh per transform
    assert not np.array_equal(labelled["c4"].label, labelled["reflect_x"].label)
    # and the whole thing is reproducible
    again = label_and_transform(rollout, SCHEMA, parse_transform("rotate", SCHEMA), SEED, FRACTIONS)
    np.testing.assert_array_equal(again.label, labelled["rotate"].label)
    for c in SCHEMA.fed_columns:
        np.testing.assert_array_equal(again.trajs.columns[c], labelled["rotate"].trajs.columns[c])
    # a different seed gives a different split
    other = label_and_transform(rollout, SCHEMA, parse_transform("c4", SCHEMA), SEED + 1, FRACTIONS)
    assert not np.array_equal(other.split, ref)


@pytest.mark.parametrize("spec", ALL_SPECS)
def test_each_source_trajectory_appears_once(labelled, rollout, spec):
    out = labelled[spec].trajs
    assert out.n_traj == rollout.n_traj
    np.testing.assert_array_equal(out.traj_id, rollout.traj_id)
    np.testing.assert_array_equal(out.t, rollout.t)
    assert len(np.unique(out.ids)) == out.n_traj
    np.testing.assert_array_equal(np.sort(out.ids), np.sort(rollout.ids))
    # only the fed columns are kept
    assert list(out.columns) == SCHEMA.fed_columns


@pytest.mark.parametrize("spec", ALL_SPECS)
def test_label0_trajectories_are_byte_identical(labelled, rollout, spec):
    d = labelled[spec]
    keep = d.label[rollout.row_traj] == 0
    for c in SCHEMA.fed_columns:
        assert d.trajs.columns[c].dtype == np.float32
        assert d.trajs.columns[c][keep].tobytes() == rollout.columns[c][keep].tobytes(), c


def test_source_is_not_mutated(rollout, labelled):
    sim = BilliardSim()
    fresh = simulate(sim, GaussianPolicy(sim, std=2.0), N_TRAJ, np.random.default_rng(0), batch=50)
    for c in fresh.columns:
        np.testing.assert_array_equal(rollout.columns[c], fresh.columns[c])


def test_identity_changes_nothing(labelled, rollout):
    d = labelled["identity"]
    for c in SCHEMA.fed_columns:
        assert d.trajs.columns[c].tobytes() == rollout.columns[c].tobytes()


@pytest.mark.parametrize("spec", list(DETERMINISTIC))
def test_label1_is_the_transform_of_the_source(labelled, rollout, spec):
    g = DETERMINISTIC[spec]
    d = labelled[spec]
    moved = d.label[rollout.row_traj] == 1
    assert moved.any()
    for cols in (("x0", "y0"), ("vx0", "vy0")):
        src = np.stack([rollout.columns[c][moved].astype(np.float64) for c in cols], -1)
        got = np.stack([d.trajs.columns[c][moved] for c in cols], -1)
        want = (src @ g.T).astype(np.float32)  # signed permutations: exact
        np.testing.assert_array_equal(got, want)


def test_c8_label1_is_a_45_degree_rotation(labelled, rollout):
    d = labelled["c8"]
    moved = d.label[rollout.row_traj] == 1
    a = np.pi / 4
    g = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    for cols in (("x0", "y0"), ("vx0", "vy0")):
        src = np.stack([rollout.columns[c][moved].astype(np.float64) for c in cols], -1)
        got = np.stack([d.trajs.columns[c][moved] for c in cols], -1)
        np.testing.assert_allclose(got, src @ g.T, atol=1e-6)


def test_rotate_label1_is_one_rotation_per_trajectory(labelled, rollout):
    d = labelled["rotate"]
    idx = np.flatnonzero(d.label == 1)
    angles = []
    for i in idx:
        rows = slice(rollout.offsets[i], rollout.offsets[i + 1])
        src_p = np.stack([rollout.columns[c][rows] for c in ("x0", "y0")], -1).astype(np.float64)
        got_p = np.stack([d.trajs.columns[c][rows] for c in ("x0", "y0")], -1).astype(np.float64)
        src_v = np.stack([rollout.columns[c][rows] for c in ("vx0", "vy0")], -1).astype(np.float64)
        got_v = np.stack([d.trajs.columns[c][rows] for c in ("vx0", "vy0")], -1).astype(np.float64)
        # least-squares linear map over positions and velocities together
        X, Y = np.concatenate([src_p, src_v]), np.concatenate([got_p, got_v])
        M, *_ = np.linalg.lstsq(X, Y, rcond=None)
        R = M.T
        np.testing.assert_allclose(R @ R.T, np.eye(2), atol=1e-5)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-5)
        np.testing.assert_allclose(X @ R.T, Y, atol=1e-5)
        angles.append(np.arctan2(R[1, 0], R[0, 0]))
    angles = np.array(angles)
    # the angles really differ between trajectories and cover the circle
    assert np.std(angles) > 1.0
    assert angles.min() < -2.0 and angles.max() > 2.0


def test_rotate_matches_the_transform_stream(labelled, rollout):
    """Label-1 rows equal Schema.apply with elements drawn from the documented 'transform' stream."""
    spec = "rotate"
    tr = parse_transform(spec, SCHEMA)
    d = labelled[spec]
    chosen = d.label == 1
    sub = rollout.select(chosen)
    R, b = tr.sample(sub.n_traj, rng_for(SEED, "transform", spec), sub.initial(["x0", "y0"]))
    want = SCHEMA.apply(sub.columns, R, b, sub.row_traj)
    rows = chosen[rollout.row_traj]
    for c in SCHEMA.fed_columns:
        np.testing.assert_array_equal(d.trajs.columns[c][rows], want[c])


@pytest.mark.parametrize("axis", ["x", "y"])
def test_translate_label1_shifts_one_axis(labelled, rollout, axis):
    d = labelled[f"translate_{axis}"]
    other = {"x": "y", "y": "x"}[axis]
    moved = d.label == 1
    for c in ("vx0", "vy0", f"{other}0"):
        np.testing.assert_array_equal(d.trajs.columns[c], rollout.columns[c])
    shift = per_traj(d.trajs, f"{axis}0").astype(np.float64) - per_traj(rollout, f"{axis}0")
    assert np.all(shift[~moved] == 0.0)
    # a constant shift per trajectory, with the start wrapped into the box
    np.testing.assert_allclose(shift[moved], shift[moved][:, :1] * np.ones_like(shift[moved]), atol=1e-5)
    start = per_traj(d.trajs, f"{axis}0")[moved, 0]
    assert np.all((start >= -1.0) & (start <= 1.0))
    assert np.abs(shift[moved, 0]).max() > 0.5


@pytest.mark.parametrize("spec", ["identity", "c4", "rotate", "translate_x"])
def test_labelled_file_not_larger_than_rollout(tmp_path, rollout, labelled, spec):
    rpath = write_trajectories(tmp_path / "rollout.parquet", rollout)
    d = labelled[spec]
    out = Trajectories(d.trajs.traj_id, d.trajs.t, d.trajs.columns, meta={**d.trajs.meta, "kind": "labelled", "transform": spec})
    rows = out.row_traj
    lpath = write_trajectories(tmp_path / "labelled.parquet", out, extra={"label": d.label[rows], "split": d.split[rows]})
    assert lpath.stat().st_size <= rpath.stat().st_size
    # and it reads back to the same dataset
    back = read_labelled(lpath, SCHEMA)
    np.testing.assert_array_equal(back.label, d.label)
    np.testing.assert_array_equal(back.split, d.split)
    for c in SCHEMA.fed_columns:
        np.testing.assert_array_equal(back.trajs.columns[c], d.trajs.columns[c])
    assert read_trajectories(lpath, columns=SCHEMA.fed_columns).meta["n_traj"] == N_TRAJ


def test_variable_length_trajectories(rollout):
    rng = np.random.default_rng(4)
    cut = rng.integers(5, 65, size=rollout.n_traj)
    step = np.arange(rollout.n_rows) - np.repeat(rollout.offsets[:-1], rollout.lengths)
    keep = step < cut[rollout.row_traj]
    var = Trajectories(rollout.traj_id[keep], rollout.t[keep], {k: v[keep] for k, v in rollout.columns.items()})
    np.testing.assert_array_equal(var.lengths, cut)
    d = label_and_transform(var, SCHEMA, parse_transform("c4", SCHEMA), SEED, FRACTIONS)
    moved = d.label[var.row_traj] == 1
    np.testing.assert_array_equal(d.trajs.columns["x0"][moved], -var.columns["y0"][moved])
    np.testing.assert_array_equal(d.trajs.columns["y0"][moved], var.columns["x0"][moved])
    assert d.trajs.columns["x0"][~moved].tobytes() == var.columns["x0"][~moved].tobytes()


def test_too_few_trajectories(rollout):
    tiny = rollout.select(np.arange(rollout.n_traj) < 5)
    with pytest.raises(DataError, match="at least 6"):
        label_and_transform(tiny, SCHEMA, parse_transform("c4", SCHEMA), SEED, FRACTIONS)


def test_bad_fractions(rollout):
    with pytest.raises(DataError, match="positive"):
        label_and_transform(rollout, SCHEMA, parse_transform("c4", SCHEMA), SEED, {"train": 1, "val": 0, "test": 1})
