"""Property tests for the transform library (symsweep.schema.transforms) acting through Schema.apply."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from symsweep.schema.fields import Frame, Schema, wrap_angle
from symsweep.schema.parse import parse_schema
from symsweep.schema.transforms import parse_transform
from symsweep.util.errors import SchemaError, TransformError

SETTINGS = settings(max_examples=60, deadline=None)

SPEC_2D = {
    "frame": {
        "dim": "2d",
        "axes": ["x", "y"],
        "bounds": {"x": [-1.0, 1.0], "y": [-2.0, 3.0]},
        "anchor": "pos",
    },
    "fields": {
        "pos": {"kind": "point", "columns": ["x", "y"]},
        "goal": {"kind": "point", "columns": ["gx", "gy"]},
        "vel": {"kind": "vector", "columns": ["vx", "vy"]},
        "acc": {"kind": "vector", "columns": ["ax", "ay"]},
        "heading": {"kind": "angle", "columns": ["th"]},
        "dir": {"kind": "angle", "columns": ["dc", "ds"]},  # cossin by arity
        "rel": {"kind": "relative_angle", "columns": ["phi"]},
        "omega": {"kind": "angular_rate", "columns": ["w"]},
        "mass": {"kind": "scalar", "columns": ["m"]},
    },
}

SPEC_3D = {
    "frame": {
        "dim": "3d",
        "axes": ["x", "y", "z"],
        "bounds": {"x": [-1.0, 1.0], "y": [-2.0, 2.0], "z": [0.0, 4.0]},
        "anchor": "pos",
    },
    "fields": {
        "pos": {"kind": "point", "columns": ["x", "y", "z"]},
        "vel": {"kind": "vector", "columns": ["vx", "vy", "vz"]},
        "acc": {"kind": "vector", "columns": ["ax", "ay", "az"]},
        "spin": {"kind": "axial", "columns": ["wx", "wy", "wz"]},
        "yaw": {"kind": "angle", "columns": ["yaw"], "about": "z"},
        "yawrate": {"kind": "angular_rate", "columns": ["r"], "about": "z"},
    },
}

SPEC_3D_NOANGLE = {
    "frame": {"dim": "3d", "axes": ["x", "y", "z"]},
    "fields": {
        "pos": {"kind": "point", "columns": ["x", "y", "z"]},
        "vel": {"kind": "vector", "columns": ["vx", "vy", "vz"]},
        "acc": {"kind": "vector", "columns": ["ax", "ay", "az"]},
        "spin": {"kind": "axial", "columns": ["wx", "wy", "wz"]},
    },
}

S2 = parse_schema(SPEC_2D)
S3 = parse_schema(SPEC_3D)
S3N = parse_schema(SPEC_3D_NOANGLE)


# ----------------------------------------------------------------------------- helpers


def make_data(schema, seed: int, lengths: list[int], point_range: float = 3.0):
    """Random float32 columns for every field, plus row_traj for the given trajectory lengths."""
    rng = np.random.default_rng(seed)
    n_rows = int(sum(lengths))
    row_traj = np.repeat(np.arange(len(lengths)), lengths)
    cols: dict[str, np.ndarray] = {}
    for f in schema.fields:
        k = len(f.columns)
        if f.kind == "point":
            vals = rng.uniform(-point_range, point_range, size=(n_rows, k))
        elif f.kind in ("angle", "relative_angle"):
            phi = rng.uniform(-np.pi, np.pi, size=n_rows)
            vals = np.stack([np.cos(phi), np.sin(phi)], -1) if f.encoding == "cossin" else phi[:, None]
        else:
            vals = rng.normal(scale=2.0, size=(n_rows, k))
        for i, c in enumerate(f.columns):
            cols[c] = vals[:, i].astype(np.float32)
    return cols, row_traj


def first_rows(row_traj: np.ndarray) -> np.ndarray:
    return np.flatnonzero(np.concatenate([[True], np.diff(row_traj) != 0]))


def anchor_starts(schema, cols, row_traj):
    f = schema.field(schema.frame.anchor)
    first = first_rows(row_traj)
    return np.stack([cols[c][first] for c in f.columns], -1).astype(np.float64)


def act(schema, spec, cols, row_traj, seed=0, R=None, b=None):
    """Apply ``spec`` (or given elements) to ``cols``; returns the new columns and (R, b)."""
    n = int(row_traj.max()) + 1
    if R is None:
        tr = parse_transform(spec, schema)
        anchor0 = anchor_starts(schema, cols, row_traj) if schema.frame.anchor else None
        R, b = tr.sample(n, np.random.default_rng(seed), anchor0)
    return schema.apply(cols, R, b, row_traj), (R, b)


def vec(cols, f):
    return np.stack([np.asarray(cols[c], np.float64) for c in f.columns], -1)


def angle_of(cols, f):
    if f.encoding == "cossin":
        return np.arctan2(np.asarray(cols[f.columns[1]], np.float64), np.asarray(cols[f.columns[0]], np.float64))
    return np.asarray(cols[f.columns[0]], np.float64)


def angdiff(a, b):
    """Circular distance between angles, in [0, pi]."""
    return np.abs(wrap_angle(np.asarray(a, np.float64) - np.asarray(b, np.float64)))


def assert_same_state(schema, a, b, atol=1e-4):
    """Fields equal: coordinates componentwise, angles circularly, cossin as pairs."""
    for f in schema.fields:
        if f.kind in ("angle", "relative_angle"):
            assert np.all(angdiff(angle_of(a, f), angle_of(b, f)) < atol), f.name
            if f.encoding == "cossin":
                np.testing.assert_allclose(vec(a, f), vec(b, f), atol=atol, err_msg=f.name)
        else:
            np.testing.assert_allclose(vec(a, f), vec(b, f), atol=atol, rtol=0, err_msg=f.name)


lengths_st = st.lists(st.integers(1, 6), min_size=1, max_size=5)
seed_st = st.integers(0, 2**32 - 1)


# ----------------------------------------------------------------------------- Cn^n = identity


@SETTINGS
@given(seed=seed_st, lengths=lengths_st, n=st.one_of(st.integers(2, 8), st.integers(9, 60)))
def test_cn_to_the_n_is_identity_2d(seed, lengths, n):
    cols, rt = make_data(S2, seed, lengths)
    tr = parse_transform(f"c{n}", S2)
    R, b = tr.sample(len(lengths), np.random.default_rng(0))
    cur = cols
    for _ in range(n):
        cur, _ = act(S2, None, cur, rt, R=R, b=b)
    assert_same_state(S2, cur, cols, atol=2e-4)


@SETTINGS
@given(seed=seed_st, lengths=lengths_st, n=st.one_of(st.integers(2, 8), st.integers(9, 40)))
def test_cn_to_the_n_is_identity_3d(seed, lengths, n):
    cols, rt = make_data(S3, seed, lengths)
    R, b = parse_transform(f"c{n}", S3).sample(len(lengths), np.random.default_rng(0))
    cur = cols
    for _ in range(n):
        cur, _ = act(S3, None, cur, rt, R=R, b=b)
    assert_same_state(S3, cur, cols, atol=2e-4)


@pytest.mark.parametrize("axis", ["x", "y", "z"])
@pytest.mark.parametrize("n", [2, 3, 5, 8])
def test_cn_about_each_axis_is_identity_3d_no_angles(axis, n):
    cols, rt = make_data(S3N, 7, [5, 3])
    R, b = parse_transform(f"c{n}_{axis}", S3N).sample(2, np.random.default_rng(0))
    cur = cols
    for _ in range(n):
        cur, _ = act(S3N, None, cur, rt, R=R, b=b)
    assert_same_state(S3N, cur, cols, atol=1e-4)


@pytest.mark.parametrize("n", [2, 3, 4, 6, 8, 12])
def test_cn_rotates_by_2pi_over_n(n):
    cols = {c: np.zeros(1, np.float32) for c in S2.columns}
    cols["vx"][:] = 1.0
    cols["th"][:] = 0.0
    cols["dc"][:], cols["ds"][:] = 1.0, 0.0
    out, (R, b) = act(S2, f"c{n}", cols, np.zeros(1, int))
    a = 2 * np.pi / n
    np.testing.assert_allclose([out["vx"][0], out["vy"][0]], [np.cos(a), np.sin(a)], atol=1e-6)
    assert angdiff(out["th"][0], a) < 1e-6
    np.testing.assert_allclose([out["dc"][0], out["ds"][0]], [np.cos(a), np.sin(a)], atol=1e-6)
    np.testing.assert_allclose(np.linalg.det(R), 1.0)
    np.testing.assert_array_equal(b, 0.0)


# ----------------------------------------------------------------------------- reflections


@SETTINGS
@given(seed=seed_st, lengths=lengths_st, axis=st.sampled_from(["x", "y"]))
def test_reflections_are_involutions_2d(seed, lengths, axis):
    cols, rt = make_data(S2, seed, lengths)
    once, _ = act(S2, f"reflect_{axis}", cols, rt)
    twice, _ = act(S2, f"reflect_{axis}", once, rt)
    assert_same_state(S2, twice, cols, atol=1e-5)
    # reflect really changes the state: the reflected coordinate is negated exactly
    np.testing.assert_array_equal(once[f"v{axis}"], -cols[f"v{axis}"])
    np.testing.assert_array_equal(once[axis], -cols[axis])


@SETTINGS
@given(seed=seed_st, lengths=lengths_st, axis=st.sampled_from(["x", "y", "z"]))
def test_reflections_are_involutions_3d(seed, lengths, axis):
    cols, rt = make_data(S3, seed, lengths)
    once, _ = act(S3, f"reflect_{axis}", cols, rt)
    twice, _ = act(S3, f"reflect_{axis}", once, rt)
    assert_same_state(S3, twice, cols, atol=1e-5)


# ----------------------------------------------------------------------------- rotations preserve geometry


@SETTINGS
@given(seed=seed_st, lengths=lengths_st, spec=st.sampled_from(["c3", "c4", "c6", "c7", "rotate", "rotate+c5"]))
def test_rotations_preserve_norms_and_inner_products_2d(seed, lengths, spec):
    cols, rt = make_data(S2, seed, lengths)
    out, (R, _) = act(S2, spec, cols, rt, seed=seed)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    v, a = vec(cols, S2.field("vel")), vec(cols, S2.field("acc"))
    v2, a2 = vec(out, S2.field("vel")), vec(out, S2.field("acc"))
    np.testing.assert_allclose(np.linalg.norm(v2, axis=1), np.linalg.norm(v, axis=1), rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose((v2 * a2).sum(1), (v * a).sum(1), rtol=1e-5, atol=1e-4)
    # the 2d cross product (orientation) is preserved by a proper rotation
    cross = v[:, 0] * a[:, 1] - v[:, 1] * a[:, 0]
    cross2 = v2[:, 0] * a2[:, 1] - v2[:, 1] * a2[:, 0]
    np.testing.assert_allclose(cross2, cross, rtol=1e-5, atol=1e-4)
    # distances between points are preserved too
    p, g = vec(cols, S2.field("pos")), vec(cols, S2.field("goal"))
    p2, g2 = vec(out, S2.field("pos")), vec(out, S2.field("goal"))
    np.testing.assert_allclose(np.linalg.norm(p2 - g2, axis=1), np.linalg.norm(p - g, axis=1), rtol=1e-5, atol=1e-5)


@SETTINGS
@given(
    seed=seed_st,
    lengths=lengths_st,
    spec=st.sampled_from(["rotate_x", "rotate_y", "rotate_z", "rotate", "c3_x", "c5_y", "rotate_x+rotate_y+rotate_z"]),
)
def test_rotations_preserve_norms_and_inner_products_3d(seed, lengths, spec):
    cols, rt = make_data(S3N, seed, lengths)
    out, (R, _) = act(S3N, spec, cols, rt, seed=seed)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.einsum("nji,njk->nik", R, R), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    for name in ("vel", "acc", "spin"):
        u, u2 = vec(cols, S3N.field(name)), vec(out, S3N.field(name))
        np.testing.assert_allclose(np.linalg.norm(u2, axis=1), np.linalg.norm(u, axis=1), rtol=1e-5, atol=1e-5)
    v, a = vec(cols, S3N.field("vel")), vec(cols, S3N.field("acc"))
    v2, a2 = vec(out, S3N.field("vel")), vec(out, S3N.field("acc"))
    np.testing.assert_allclose((v2 * a2).sum(1), (v * a).sum(1), rtol=1e-5, atol=1e-4)
    # under a proper rotation, the axial v x a rotates like the axial field does
    np.testing.assert_allclose(np.cross(v2, a2), np.einsum("rij,rj->ri", R[rt], np.cross(v, a)), atol=1e-4)


@SETTINGS
@given(seed=seed_st, lengths=lengths_st, spec=st.sampled_from(["rotate_x", "rotate_y", "c4+rotate_z"]))
def test_random_rotations_draw_one_element_per_trajectory(seed, lengths, spec):
    tr = parse_transform(spec, S3N)
    assert tr.is_random
    R, b = tr.sample(len(lengths), np.random.default_rng(seed))
    assert R.shape == (len(lengths), 3, 3)
    np.testing.assert_array_equal(b, 0.0)
    if len(lengths) > 1:
        assert not np.allclose(R[0], R[1])


# ----------------------------------------------------------------------------- translations


@SETTINGS
@given(seed=seed_st, lengths=lengths_st, spec=st.sampled_from(["translate_x", "translate_y", "translate_x+translate_y"]))
def test_translations_only_move_points_along_their_axis_2d(seed, lengths, spec):
    cols, rt = make_data(S2, seed, lengths)
    out, (R, b) = act(S2, spec, cols, rt, seed=seed)
    np.testing.assert_array_equal(R, np.broadcast_to(np.eye(2), R.shape))
    moved_axes = {tok.split("_")[1] for tok in spec.split("+")}
    for c in ("vx", "vy", "ax", "ay", "w", "m"):
        np.testing.assert_array_equal(out[c], cols[c], err_msg=c)
    for f in ("heading", "dir", "rel"):
        assert np.all(angdiff(angle_of(out, S2.field(f)), angle_of(cols, S2.field(f))) < 1e-6)
    for i, ax in enumerate(("x", "y")):
        for c in (ax, "g" + ax):  # both point fields get the same shift
            d = out[c].astype(np.float64) - cols[c].astype(np.float64)
            if ax in moved_axes:
                np.testing.assert_allclose(d, b[rt, i], atol=1e-5)
            else:
                np.testing.assert_array_equal(d, 0.0)
                np.testing.assert_array_equal(b[:, i], 0.0)


@SETTINGS
@given(seed=seed_st, lengths=lengths_st, axis=st.sampled_from(["x", "y", "z"]))
def test_translations_leave_vectors_axial_and_angles_unchanged_3d(seed, lengths, axis):
    cols, rt = make_data(S3, seed, lengths)
    out, (_, b) = act(S3, f"translate_{axis}", cols, rt, seed=seed)
    for c in ("vx", "vy", "vz", "ax", "ay", "az", "wx", "wy", "wz", "r"):
        np.testing.assert_array_equal(out[c], cols[c], err_msg=c)
    assert np.all(angdiff(out["yaw"], cols["yaw"]) < 1e-6)
    k = "xyz".index(axis)
    for i, c in enumerate("xyz"):
        d = out[c].astype(np.float64) - cols[c].astype(np.float64)
        np.testing.assert_allclose(d, b[rt, i] if i == k else 0.0, atol=1e-5)


@SETTINGS
@given(
    seed=seed_st,
    lengths=lengths_st,
    spec=st.sampled_from(["translate_x", "translate_y", "translate_x+translate_y", "c4+translate_x", "reflect_y+translate_y"]),
    spread=st.sampled_from([0.5, 3.0, 20.0]),
)
def test_translated_anchor_start_stays_in_bounds(seed, lengths, spec, spread):
    cols, rt = make_data(S2, seed, lengths, point_range=spread)
    out, _ = act(S2, spec, cols, rt, seed=seed)
    first = first_rows(rt)
    for tok in spec.split("+"):
        if tok.startswith("translate_"):
            ax = tok.split("_")[1]
            lo, hi = S2.frame.bounds[ax]
            start = out[ax][first]
            assert np.all((start >= lo) & (start <= hi)), (ax, start)


def _ks_uniform(x, lo, hi):
    u = np.sort((np.asarray(x, np.float64) - lo) / (hi - lo))
    n = len(u)
    ecdf_hi = np.arange(1, n + 1) / n
    ecdf_lo = np.arange(0, n) / n
    return max(np.max(ecdf_hi - u), np.max(u - ecdf_lo))


@pytest.mark.parametrize("spec", ["translate_x", "translate_y", "translate_x+translate_y"])
def test_uniform_starts_stay_uniform_under_translation(spec):
    n = 20000
    rng = np.random.default_rng(1234)
    cols = {c: rng.normal(size=n).astype(np.float32) for c in S2.columns}
    (xlo, xhi), (ylo, yhi) = S2.frame.bounds["x"], S2.frame.bounds["y"]
    cols["x"] = rng.uniform(xlo, xhi, n).astype(np.float32)
    cols["y"] = rng.uniform(ylo, yhi, n).astype(np.float32)
    rt = np.arange(n)  # one row per trajectory: every row is a start
    out, (_, b) = act(S2, spec, cols, rt, seed=99)
    crit = 1.63 / np.sqrt(n)  # KS 1% critical value
    for ax, lo, hi in (("x", xlo, xhi), ("y", ylo, yhi)):
        assert _ks_uniform(out[ax], lo, hi) < crit, ax
        counts, _ = np.histogram(out[ax], bins=20, range=(lo, hi))
        assert counts.sum() == n  # nothing outside the box
        expected = n / 20
        chi2 = ((counts - expected) ** 2 / expected).sum()
        assert chi2 < 43.8, (ax, chi2)  # chi2(19) at 0.001
    # the offsets are genuinely random and span both signs, up to the domain width
    for i, ax in enumerate(("x", "y")):
        if ax in spec:
            w = S2.frame.bounds[ax][1] - S2.frame.bounds[ax][0]
            assert b[:, i].min() < -0.5 * w and b[:, i].max() > 0.5 * w
            assert np.all(np.abs(b[:, i]) <= w)


# ----------------------------------------------------------------------------- wrap_angle


@settings(max_examples=100, deadline=None)
@given(x=st.floats(-1e4, 1e4, allow_nan=False, allow_infinity=False))
def test_wrap_angle_range_idempotent_and_multiple_of_2pi(x):
    w = float(wrap_angle(np.float64(x)))
    assert -np.pi <= w < np.pi
    assert abs(float(wrap_angle(np.float64(w))) - w) <= 1e-12
    k = (x - w) / (2 * np.pi)
    assert abs(k - round(k)) < 1e-9 * max(1.0, abs(x))


def test_wrap_angle_known_values():
    xs = np.array([0.0, np.pi, -np.pi, 3 * np.pi, 2 * np.pi, -2 * np.pi, 1.0, 7.0])
    want = np.array([0.0, -np.pi, -np.pi, -np.pi, 0.0, 0.0, 1.0, 7.0 - 2 * np.pi])
    np.testing.assert_allclose(wrap_angle(xs), want, atol=1e-12)


def test_wrap_angle_just_below_minus_pi_stays_in_range():
    x = np.nextafter(-np.pi, -np.inf)
    w = float(wrap_angle(x))
    assert -np.pi <= w < np.pi


# ----------------------------------------------------------------------------- orientation-sensitive kinds


@pytest.mark.parametrize(
    "spec,expected",
    [("reflect_x", (1, -1, -1)), ("reflect_y", (-1, 1, -1)), ("reflect_z", (-1, -1, 1)), ("c2", (-1, -1, 1))],
)
def test_axial_vector_signs(spec, expected):
    cols, rt = make_data(S3, 3, [4, 2])
    out, _ = act(S3, spec, cols, rt)
    for c, s in zip(("wx", "wy", "wz"), expected, strict=True):
        np.testing.assert_array_equal(out[c], s * cols[c])
    # a polar vector only gets the plain matrix sign
    if spec.startswith("reflect"):
        k = "xyz".index(spec[-1])
        for i, c in enumerate(("vx", "vy", "vz")):
            np.testing.assert_array_equal(out[c], (-1 if i == k else 1) * cols[c])


@SETTINGS
@given(seed=seed_st, lengths=lengths_st, spec=st.sampled_from(["reflect_x", "reflect_y", "c4+reflect_x", "reflect_y+c3", "rotate+reflect_x"]))
def test_relative_angle_and_rate_negate_under_reflections_2d(seed, lengths, spec):
    cols, rt = make_data(S2, seed, lengths)
    out, (R, _) = act(S2, spec, cols, rt, seed=seed)
    np.testing.assert_allclose(np.linalg.det(R), -1.0, atol=1e-12)
    np.testing.assert_array_equal(out["w"], -cols["w"])
    assert np.all(angdiff(out["phi"], -cols["phi"].astype(np.float64)) < 1e-6)


@SETTINGS
@given(seed=seed_st, lengths=lengths_st, spec=st.sampled_from(["c2", "c3", "c4", "c8", "rotate", "rotate+c6"]))
def test_relative_angle_and_rate_unchanged_under_rotations_2d(seed, lengths, spec):
    cols, rt = make_data(S2, seed, lengths)
    out, _ = act(S2, spec, cols, rt, seed=seed)
    np.testing.assert_array_equal(out["w"], cols["w"])
    assert np.all(angdiff(out["phi"], cols["phi"]) < 1e-6)


@SETTINGS
@given(
    seed=seed_st,
    lengths=lengths_st,
    spec=st.sampled_from(["reflect_x", "reflect_y", "reflect_z", "c2_x", "c2_y", "c4", "rotate", "rotate_z+reflect_x", "c2_x+rotate"]),
)
def test_3d_yaw_and_yaw_rate_agree_with_vector_and_axial(seed, lengths, spec):
    """An angle about z moves like its heading vector, a rate about z like the axial z-component."""
    cols, rt = make_data(S3, seed, lengths)
    cols["vx"] = np.cos(cols["yaw"].astype(np.float64)).astype(np.float32)
    cols["vy"] = np.sin(cols["yaw"].astype(np.float64)).astype(np.float32)
    cols["vz"] = np.zeros_like(cols["vz"])
    cols["wz"] = cols["r"].copy()
    out, _ = act(S3, spec, cols, rt, seed=seed)
    np.testing.assert_allclose(out["vz"], 0.0, atol=1e-6)
    assert np.all(angdiff(out["yaw"], np.arctan2(out["vy"], out["vx"])) < 1e-5)
    np.testing.assert_allclose(out["r"], out["wz"], atol=1e-6)


def test_3d_reflections_of_yaw_rate():
    cols, rt = make_data(S3, 11, [3, 3])
    for spec, sign in (("reflect_x", -1), ("reflect_y", -1), ("reflect_z", 1), ("c4", 1), ("c2_x", -1)):
        out, _ = act(S3, spec, cols, rt)
        np.testing.assert_array_equal(out["r"], sign * cols["r"], err_msg=spec)


# ----------------------------------------------------------------------------- composition


@SETTINGS
@given(
    seed=seed_st,
    lengths=lengths_st,
    pair=st.sampled_from([("c4", "reflect_x"), ("reflect_y", "c3"), ("c2", "reflect_x"), ("c8", "c8"), ("reflect_x", "reflect_y")]),
)
def test_composition_applies_left_to_right(seed, lengths, pair):
    a, b = pair
    cols, rt = make_data(S2, seed, lengths)
    both, _ = act(S2, f"{a}+{b}", cols, rt)
    first, _ = act(S2, a, cols, rt)
    seq, _ = act(S2, b, first, rt)
    assert_same_state(S2, both, seq, atol=1e-5)


def test_c4_then_reflect_x_is_the_diagonal_swap():
    R, b = parse_transform("c4+reflect_x", S2).sample(3, np.random.default_rng(0))
    np.testing.assert_allclose(R, np.broadcast_to([[0.0, 1.0], [1.0, 0.0]], (3, 2, 2)), atol=1e-15)
    R2, _ = parse_transform("reflect_x+c4", S2).sample(1, np.random.default_rng(0))
    np.testing.assert_allclose(R2[0], [[0.0, -1.0], [-1.0, 0.0]], atol=1e-15)
    # spaces around '+' are canonicalised
    assert parse_transform(" c4 + reflect_x ", S2).spec == "c4+reflect_x"


@SETTINGS
@given(seed=seed_st, lengths=lengths_st, rseed=st.integers(0, 1000))
def test_composition_with_translation(seed, lengths, rseed):
    cols, rt = make_data(S2, seed, lengths)
    # translate then rotate: the same rng draw gives the same offset, which c4 then turns
    both, _ = act(S2, "translate_x+c4", cols, rt, seed=rseed)
    first, _ = act(S2, "translate_x", cols, rt, seed=rseed)
    seq, _ = act(S2, "c4", first, rt)
    assert_same_state(S2, both, seq, atol=1e-5)
    # rotate then translate: the wrap uses the rotated start
    both, _ = act(S2, "c4+translate_x", cols, rt, seed=rseed)
    first, _ = act(S2, "c4", cols, rt)
    seq, _ = act(S2, "translate_x", first, rt, seed=rseed)
    assert_same_state(S2, both, seq, atol=1e-5)


def test_identity_changes_nothing():
    cols, rt = make_data(S2, 5, [3, 4])
    tr = parse_transform("identity", S2)
    assert tr.is_identity and not tr.is_random
    out, _ = act(S2, "identity", cols, rt)
    for c in S2.columns:
        if c not in ("th", "phi"):
            np.testing.assert_array_equal(out[c], cols[c], err_msg=c)
    assert_same_state(S2, out, cols, atol=1e-6)


# ----------------------------------------------------------------------------- errors


@pytest.mark.parametrize(
    "schema,spec,needle",
    [
        (S2, "c4+foo", "foo"),
        (S2, "bogus", "bogus"),
        (S2, "c4_x", "c4_x"),
        (S2, "rotate_x", "rotate_x"),
        (S2, "c3_y", "3d frame"),
        (S2, "reflect_w", "'w'"),
        (S3, "reflect_w", "'w'"),
        (S3, "translate_w", "'w'"),
        (S3N, "translate_x", "bounds"),
        (S3, "rotate_x", "does not fit the frame"),
        (S3, "rotate_y", "does not fit the frame"),
        (S3, "c4_x", "does not fit the frame"),
        (S3, "c2_x+rotate_y", "does not fit the frame"),
        (S2, "c0", "n >= 1"),
    ],
)
def test_transform_errors(schema, spec, needle):
    with pytest.raises(TransformError) as ei:
        parse_transform(spec, schema)
    assert needle in str(ei.value)


def test_translate_without_bounds_in_2d_names_the_axis():
    spec = {"frame": {"dim": 2, "bounds": {"x": [-1, 1]}, "anchor": "p"}, "fields": {"p": {"kind": "point", "columns": ["a", "b"]}}}
    s = parse_schema(spec)
    parse_transform("translate_x", s)  # fine
    with pytest.raises(TransformError, match="'y'"):
        parse_transform("translate_y", s)


def test_translate_without_anchor():
    spec = {"frame": {"dim": 2, "bounds": {"x": [-1, 1]}}, "fields": {"p": {"kind": "point", "columns": ["a", "b"]}}}
    with pytest.raises(TransformError, match="anchor"):
        parse_transform("translate_x", parse_schema(spec))


def test_rotations_about_x_fit_a_3d_frame_without_angles():
    for spec in ("rotate_x", "c4_x", "rotate_y", "c3_y+rotate_z"):
        parse_transform(spec, S3N)
    for spec in ("c2_x", "c2_y", "rotate", "rotate_z", "c4_z", "reflect_z", "translate_z"):
        parse_transform(spec, S3)


def test_discrete_actions_follow_their_permutations():
    spec = {
        "frame": {"dim": "1d", "axes": ["x"], "bounds": {"x": [-1.0, 1.0]}, "anchor": "pos"},
        "fields": {
            "pos": {"kind": "point", "columns": ["p"]},
            "push": {"kind": "discrete", "columns": ["a"], "permutations": {"reflect_x": [2, 1, 0]}},
        },
    }
    schema = parse_schema(spec)
    assert parse_schema(schema.to_dict()) == schema
    cols = {"p": np.array([0.1, 0.2, 0.3], dtype=np.float32), "a": np.array([0, 1, 2], dtype=np.float32)}
    rows = np.arange(3)
    t = parse_transform("reflect_x", schema)
    R, b = t.sample(3, np.random.default_rng(0), np.zeros((3, 1)))
    np.testing.assert_array_equal(t.apply(cols, R, b, rows)["a"], [2, 1, 0])
    twice = parse_transform("reflect_x+reflect_x", schema)
    R, b = twice.sample(3, np.random.default_rng(0), np.zeros((3, 1)))
    np.testing.assert_array_equal(twice.apply(cols, R, b, rows)["a"], [0, 1, 2])
    shift = parse_transform("translate_x", schema)
    R, b = shift.sample(3, np.random.default_rng(0), cols["p"][:, None].astype(float))
    np.testing.assert_array_equal(shift.apply(cols, R, b, rows)["a"], [0, 1, 2])
    with pytest.raises(TransformError, match="no permutation for 'reflect_x'"):
        parse_transform("reflect_x", parse_schema({**spec, "fields": {**spec["fields"], "push": {"kind": "discrete", "columns": ["a"]}}}))
    bad = {**spec, "fields": {**spec["fields"], "push": {"kind": "discrete", "columns": ["a"], "permutations": {"reflect_x": [0, 0, 1]}}}}
    with pytest.raises(SchemaError, match="permutation of 0..2"):
        parse_schema(bad)


# Directions on the sphere: the names the search gives the elements it finds off the frame's axes.
def _frame3():
    frame = Frame(dim=3, axes=("x", "y", "z"), bounds={"x": (-1.0, 1.0), "y": (-1.0, 1.0), "z": (-2.0, 0.0)},
                  anchor="p", rotation_axis="z")
    return Schema(frame=frame, fields=())


def _element(spec: str, n: int = 4):
    t = parse_transform(spec, _frame3())
    return t.sample(n, np.random.default_rng(1), np.zeros((n, 3)))


@pytest.mark.parametrize("tilted, named", [
    ("rot90_tilt0az0", "rot90_z"), ("rot90_tilt90az0", "rot90_x"), ("rot90_tilt90az90", "rot90_y"),
    ("c4_tilt90az0", "c4_x"), ("reflect_tilt90az0", "reflect_x"), ("reflect_tilt0az0", "reflect_z"),
    ("reflect_tilt90az90", "reflect_y"), ("mirror30_tilt0az70", "mirror30_z"), ("shift0.5_tilt90az0", "shift0.5_x"),
    ("mirror0_tilt90az0", "reflect_y"),
])
def test_a_direction_on_an_axis_is_that_axis(tilted, named):
    (ra, ba), (rb, bb) = _element(tilted), _element(named)
    np.testing.assert_allclose(ra, rb, atol=1e-12)
    np.testing.assert_allclose(ba, bb, atol=1e-12)


def test_tilted_elements_keep_their_axis_and_normal():
    polar, azimuth = np.deg2rad(10.0), np.deg2rad(30.0)
    u = np.array([np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth), np.cos(polar)])
    for spec, image, det in (("rot90_tilt10az30", u, 1.0), ("rotate_tilt10az30", u, 1.0), ("c3_tilt10az30", u, 1.0),
                             ("reflect_tilt10az30", -u, -1.0), ("mirror20_tilt10az30", u, -1.0)):
        R, _ = _element(spec)
        np.testing.assert_allclose(np.einsum("nij,j->ni", R, u), np.broadcast_to(image, (4, 3)), atol=1e-12)
        np.testing.assert_allclose(np.einsum("nij,nkj->nik", R, R), np.broadcast_to(np.eye(3), (4, 3, 3)), atol=1e-12)
        np.testing.assert_allclose(np.linalg.det(R), det, atol=1e-12)
    R, _ = _element("rot90_tilt10az30", 1)
    assert not np.allclose(R, _element("rot90_z", 1)[0])  # and they are not the untilted ones


def test_a_translation_along_a_direction_moves_along_it_and_wraps():
    t = parse_transform("translate_tilt90az45", _frame3())
    start = np.zeros((500, 3))
    R, b = t.sample(500, np.random.default_rng(0), start)
    np.testing.assert_allclose(R, np.broadcast_to(np.eye(3), (500, 3, 3)))
    assert np.all(b[:, 2] == 0.0)  # no component along z: z is neither moved nor wrapped
    assert np.all((b[:, :2] >= -1.0) & (b[:, :2] < 1.0))  # wrapped into the x and y bounds
    np.testing.assert_allclose(b[:, 0], b[:, 1])  # from the origin, the diagonal's wraps stay on it


def test_directions_need_a_3d_frame_and_bounds():
    with pytest.raises(TransformError, match="3d frame"):
        parse_transform("rot90_tilt10az0", Schema(frame=Frame(dim=2, axes=("x", "y")), fields=()))

    unbounded = Schema(frame=Frame(dim=3, axes=("x", "y", "z"), bounds={"x": (-1.0, 1.0)}, anchor="p"), fields=())
    with pytest.raises(TransformError, match="schema.frame.bounds.y"):
        parse_transform("translate_tilt90az45", unbounded)
    assert parse_transform("rot0_tilt10az30", _frame3()).is_identity
