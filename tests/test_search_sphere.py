"""The search on the sphere (symsweep.search.sphere): rotation axes, mirror normals, translation lines.

Checked on points whose symmetries are known by construction: a 3d Gaussian, flattened along an
axis tilted 30 degrees from z (towards azimuth 60), so that its symmetries are every rotation
about that axis, every mirror through it (normals on the great circle perpendicular to it) and
the mirror across the plane perpendicular to it (normal: the axis itself), and nothing else.
"""

from __future__ import annotations

import numpy as np
import pytest

from symsweep.data.trajectories import Trajectories
from symsweep.schema.fields import Field, Frame, Schema
from symsweep.schema.geometry import direction_vector
from symsweep.schema.transforms import parse_transform
from symsweep.search.families import families
from symsweep.search.objective import SummaryMMD
from symsweep.search.sphere import (
    SphereFamily,
    SphereMinimum,
    SphereResult,
    angle_between,
    fit_circle,
    hemisphere,
    local_minima,
    read_sphere,
    search_sphere,
    spacing,
    spec_direction,
    tilt_direction,
    whole_about,
    whole_sphere_spec,
)
from symsweep.util.errors import ConfigError

FRAME = Frame(dim=3, axes=("x", "y", "z"), bounds={"x": (-3.0, 3.0), "y": (-3.0, 3.0), "z": (-3.0, 3.0)},
              anchor="pos")
SPACE = Schema(FRAME, (Field("pos", "point", ("x", "y", "z")),))
AXIS = np.asarray(direction_vector(30.0, 60.0, FRAME))


def flattened(n_traj: int = 800, steps: int = 6, seed: int = 0) -> Trajectories:
    """i.i.d. points of a Gaussian with standard deviations 1, 1 and 0.4, the last along AXIS."""
    rng = np.random.default_rng(seed)
    z = rng.normal(size=(n_traj * steps, 3)) * np.array([1.0, 1.0, 0.4])
    e1 = np.cross(AXIS, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    basis = np.stack([e1, np.cross(AXIS, e1), AXIS])
    xyz = z @ basis
    ids = np.repeat(np.arange(n_traj), steps)
    t = np.tile(np.arange(steps), n_traj).astype(np.float32)
    return Trajectories(ids, t, {c: xyz[:, i].astype(np.float32) for i, c in enumerate("xyz")})


@pytest.fixture(scope="module")
def objective() -> SummaryMMD:
    return SummaryMMD(flattened(), SPACE, seed=1)


@pytest.fixture(scope="module")
def threshold(objective) -> float:
    return float(np.quantile(objective.null("identity", 100)[1], 0.99))


def _search(objective, threshold, name: str, points: int = 60) -> SphereResult:
    return search_sphere(objective, lambda s: objective.p_value(s, 100), SphereFamily(name, FRAME), points, 4,
                         threshold, 0.01, 0.5, 2.0)


def test_names_round_trip_and_name_the_frame_axes():
    fam = SphereFamily("axis", FRAME)
    assert fam.spec(np.array([0.0, 0.0, 1.0])) == "rotate_z"
    assert fam.spec(np.array([0.0, 0.0, -1.0])) == "rotate_z"  # a line, up to sign
    assert fam.spec(np.array([1.0, 0.0, 0.0])) == "rotate_x" and fam.spec(np.array([0.0, -1.0, 0.0])) == "rotate_y"
    spec = fam.spec(AXIS)
    assert spec == "rotate_tilt30az60"
    np.testing.assert_allclose(spec_direction(fam, spec), AXIS, atol=1e-12)
    # Every lattice point's name parses back to its line, to the names' rounding.
    for u in hemisphere(40, fam):
        assert angle_between(spec_direction(fam, fam.spec(u, 3)), u) < 0.01
    assert angle_between(tilt_direction(fam, "rotate_z", 10.0), np.array([0.0, 0.0, 1.0])) == pytest.approx(10.0)
    assert angle_between(tilt_direction(fam, spec, 10.0), AXIS) == pytest.approx(10.0)


def test_the_lattice_covers_the_hemisphere_evenly():
    fam = SphereFamily("normal", FRAME)
    pts = hemisphere(200, fam)
    assert np.all(pts[:, 2] >= 0) and np.allclose(np.linalg.norm(pts, axis=1), 1.0)
    nearest = np.sort(np.degrees(np.arccos(np.clip(np.abs(pts @ pts.T), 0, 1))), axis=1)[:, 1]
    assert nearest.max() < 12.0  # no hole: every point has a neighbour within about one spacing
    # local minima of a function with one minimum (the angle from AXIS) are that one point
    values = np.array([angle_between(u, AXIS) for u in pts])
    assert [int(i) for i in local_minima(pts, values, 1.6 * spacing(200))] == [int(np.argmin(values))]


def test_fit_circle_finds_the_pole_of_lines_on_a_great_circle():
    e1, e2 = np.cross(AXIS, [1.0, 0.0, 0.0]), None
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(AXIS, e1)
    lines = [np.cos(a) * e1 + np.sin(a) * e2 for a in np.radians([3.0, 50.0, 101.0, 150.0])]
    pole, off, spread = fit_circle(lines)
    assert angle_between(pole, AXIS) < 1e-6 and off < 1e-6 and spread == pytest.approx(129.0)  # 180 less the widest gap, 101 to 150


@pytest.mark.slow
def test_the_axis_search_finds_the_tilted_axis(objective, threshold):
    result = _search(objective, threshold, "axis")
    assert not result.whole and result.best() is not None
    assert angle_between(result.best(), AXIS) < 2.0
    assert result.proposals[0].startswith("rotate_tilt")
    assert angle_between(spec_direction(result.family, result.proposals[0]), AXIS) < 2.0
    # nothing far from the axis is kept: the frame's own axes are not rotation axes here
    assert all(angle_between(np.asarray(m.u), AXIS) < 2.0 for m in result.kept)


@pytest.mark.slow
def test_the_normal_search_reports_the_circle_of_mirrors_and_the_axis(objective, threshold):
    result = _search(objective, threshold, "normal", points=80)
    assert result.circle is not None, result.lattice
    assert angle_between(np.asarray(result.circle), AXIS) < 2.0
    assert result.circle_fraction >= 0.9
    assert result.proposals[0].startswith("rotate_tilt") and "+reflect_" in result.proposals[0]
    # The set's cell is every mirror through the axis: each of its elements keeps the axis.
    t = parse_transform(result.proposals[0], SPACE)
    R, _ = t.sample(50, np.random.default_rng(0), np.zeros((50, 3)))
    pole = spec_direction(result.family, "reflect_" + result.proposals[0].split("+")[0].split("_", 1)[1])
    np.testing.assert_allclose(np.einsum("nij,j->ni", R, pole), np.broadcast_to(pole, (50, 3)), atol=1e-3)
    np.testing.assert_allclose(np.linalg.det(R), -1.0, atol=1e-9)
    # ... and the plane perpendicular to the axis is a mirror too, found off the circle
    off = [spec_direction(result.family, p) for p in result.proposals[1:] if "+" not in p]
    assert any(angle_between(u, AXIS) < 2.0 for u in off)


def test_whole_about_a_named_pole_uses_named_axes():
    assert whole_about(SphereFamily("normal", FRAME), np.array([0.0, 0.0, 1.0])) == "rotate_z+reflect_x"
    assert whole_about(SphereFamily("line", FRAME), np.array([0.0, 0.0, 1.0])) == "translate_x+translate_y"


def test_sphere_families_need_a_3d_frame():
    plane = Schema(Frame(dim=2, axes=("x", "y")), (Field("pos", "point", ("x", "y")),))
    with pytest.raises(ConfigError, match="sphere"):
        families(plane, ["axis", "mirror"])
    with pytest.raises(ConfigError, match="unknown family 'axes'"):
        families(SPACE, ["axes"])
    circles = families(SPACE, ["axis", "normal", "mirror", "rot"], about="tilt30az60")
    assert [f.spec(90.0) for f in circles] == ["mirror90_tilt30az60", "rot90_tilt30az60"]


def test_a_sphere_result_survives_its_cache():
    fam = SphereFamily("axis", FRAME)
    # A known bowl: the angle from AXIS; the refinement finds its bottom, and the cache keeps it.
    def bowl(spec: str) -> float:
        return angle_between(spec_direction(fam, spec), AXIS) / 90.0

    result = search_sphere(bowl, lambda spec: 0.5 if bowl(spec) < 0.01 else 0.001, fam, 40, 2, 0.01, 0.01, 0.5, 2.0)
    assert angle_between(result.best(), AXIS) < 0.2 and result.proposals == ["rotate_tilt30az60"]
    back = SphereResult.from_dict(result.to_dict(), result.family)
    assert back.proposals == result.proposals and back.minima == result.minima
    np.testing.assert_array_equal(back.values, result.values)


def test_lines_that_span_space_are_every_translation():
    fam = SphereFamily("line", FRAME)
    result = SphereResult(fam, np.zeros((0, 3)), np.zeros(0), 1.0,
                          [SphereMinimum(tuple(fam.vector(p, a)), 0.0, 0.5, ("profile",))
                           for p, a in ((83.4, 358.4), (84.6, 270.3), (7.0, 109.7))], 0.01)
    read_sphere(result, lambda u: 0.0, 0.5, 2.0, 0.9, lambda spec: True)
    assert result.whole and result.lattice.startswith("every translation")
    assert result.proposals == ["translate_x", "translate_y", "translate_z"]
    assert whole_sphere_spec(fam) == "translate_x+translate_y+translate_z"
    # two horizontal lines and nothing else: a plane, checked along its circle
    plane = SphereResult(fam, np.zeros((0, 3)), np.zeros(0), 1.0,
                         [SphereMinimum(tuple(fam.vector(90.0, a)), 0.0, 0.5, ("named",)) for a in (0.0, 90.0)], 0.01)
    read_sphere(plane, lambda u: 0.0, 0.5, 2.0, 0.9, lambda spec: True)
    assert not plane.whole and plane.proposals == ["translate_x+translate_y"]


def test_tilts_turn_a_found_axis_and_the_resolution_names_the_smallest_rejected():
    from types import SimpleNamespace

    from symsweep.search.outputs import resolution_rows
    from symsweep.search.run import tilted_pairs

    fam = SphereFamily("axis", FRAME)
    found = SphereResult(fam, np.zeros((0, 3)), np.zeros(0), 1.0, [], 0.01, proposals=["rotate_z"])
    whole = SphereResult(SphereFamily("line", FRAME), np.zeros((0, 3)), np.zeros(0), 1.0, [], 0.01, whole=True,
                         proposals=["translate_x"])
    pairs = tilted_pairs([found, whole], [2.0, 10.0])
    assert pairs == [("rotate_z", 2.0, "rotate_tilt2az0"), ("rotate_z", 10.0, "rotate_tilt10az0")]
    rows = [SimpleNamespace(transform=t, verdict=v, best_answer=b) for t, v, b in (
        ("rotate_z", "symmetric", True), ("rotate_tilt2az0", "inconclusive", True),
        ("rotate_tilt10az0", "confounded", False), ("rotate_tilt10az0@intervened", "asymmetric", True))]
    body = resolution_rows(pairs, rows)
    assert [r[4] for r in body] == ["inconclusive", "asymmetric"] and {r[5] for r in body} == {"10"}
    rows[1].verdict = "symmetric"
    rows[3].verdict = "symmetric"
    assert resolution_rows(pairs, rows)[0][5] == "none up to 10"


@pytest.mark.slow
def test_the_uav_search_finds_gravity_and_turns_its_circles_about_it(tmp_path):
    """The search as ``python -m symsweep.search +experiment=search_uav`` runs it, at a tiny size
    and without the certificate: the ``axis`` family finds z (within the 2° the issue asks), the
    circles then turn about it, and the cached search reads back the same."""
    from hydra import compose, initialize_config_dir

    from symsweep.search.run import run_search
    from symsweep.sweep.grid import config_dir

    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose("search", ["+experiment=search_uav", "search.n_traj=400", "search.sphere_points=40",
                                 "search.sphere_starts=1", "search.n_perm=40", "search.families=[axis,mirror]",
                                 "search.grid_deg={mirror:10}", "search.certify=false", "data.rollout_workers=1",
                                 f"paths.data={tmp_path}/data", f"paths.outputs={tmp_path}/outputs"])
    first = run_search(cfg)
    axis, mirror = first.results
    assert isinstance(axis, SphereResult) and angle_between(axis.best(), np.array([0.0, 0.0, 1.0])) < 2.0
    assert "rotate_z" in axis.proposals and mirror.family.suffix == "_z"
    again = run_search(cfg)  # from the cache
    assert again.transforms == first.transforms and again.results[0].minima == axis.minima
    assert first.about is again.about is None  # gravity is the frame's own axis: groups.md turns about z
    assert (tmp_path / "outputs" / "search_uav" / "search.png").is_file()


def test_the_group_turns_about_the_axis_the_circles_turned_about():
    """Circles turned about a direction the axis family found off z name the group's axis;
    circles about the frame's rotation axis (or no circles) leave it the frame's."""
    from symsweep.search.optimise import FamilyResult
    from symsweep.search.run import found_axis

    def result(about):
        fam = families(SPACE, ["mirror"], about)[0]
        return FamilyResult(fam, np.zeros(1), np.zeros(1), 0.0, [], 0.01)

    sphere = SphereResult(SphereFamily("axis", FRAME), np.zeros((1, 3)), np.zeros(1), 0.0, [], 0.01)  # no circle
    assert found_axis([sphere, result("tilt30az60")], FRAME) == "tilt30az60"
    assert found_axis([result("x")], FRAME) == "x"
    assert found_axis([result(None)], FRAME) is None and found_axis([result("z")], FRAME) is None
    assert found_axis([], FRAME) is None
