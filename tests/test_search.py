"""The search (symsweep.search): its families, its objective, its minimiser and its read-off.

The objective is checked on trajectories whose symmetries are known by construction: points
drawn from a Gaussian stretched along the line at 30 degrees, whose symmetries are the mirrors
across that line and across its normal (120 degrees) and the half turn, and nothing else.
"""

from __future__ import annotations

import numpy as np
import pytest

from symsweep.data.trajectories import Trajectories
from symsweep.schema.fields import Field, Frame, Schema
from symsweep.schema.transforms import parse_transform
from symsweep.search.families import Family, families, whole_spec
from symsweep.search.objective import SummaryMMD, directions, support
from symsweep.search.optimise import (
    FamilyResult,
    descend,
    prefer_named,
    profile_minima,
    read_lattice,
    search_family,
)
from symsweep.util.errors import ConfigError, DataError
from tests.helpers.cli import ONE_SPLIT, run_cli

PLANE = Schema(Frame(dim=2, axes=("x", "y")), (Field("pos", "point", ("x", "y")),))
SPACE = Schema(Frame(dim=3, axes=("x", "y", "z")), (Field("pos", "point", ("x", "y", "z")),))


def mirror(deg: float) -> np.ndarray:
    c, s = np.cos(np.deg2rad(2 * deg)), np.sin(np.deg2rad(2 * deg))
    return np.array([[c, s], [s, -c]])


def stretched(n_traj: int = 1600, steps: int = 8, seed: int = 0, deg: float = 30.0, ratio: float = 0.4) -> Trajectories:
    """i.i.d. points of a Gaussian with standard deviations 1 and ``ratio`` along the line at ``deg``."""
    rng = np.random.default_rng(seed)
    z = rng.normal(size=(n_traj * steps, 2)) * np.array([1.0, ratio])
    c, s = np.cos(np.deg2rad(deg)), np.sin(np.deg2rad(deg))
    xy = z @ np.array([[c, s], [-s, c]])
    ids = np.repeat(np.arange(n_traj), steps)
    t = np.tile(np.arange(steps), n_traj).astype(np.float32)
    return Trajectories(ids, t, {"x": xy[:, 0].astype(np.float32), "y": xy[:, 1].astype(np.float32)})


@pytest.fixture(scope="module")
def objective() -> SummaryMMD:
    return SummaryMMD(stretched(), PLANE, seed=1)


# ---------------------------------------------------------------------- families


def test_family_points_are_the_named_transforms():
    mirrors, rots = families(PLANE, ["mirror", "rot"])
    assert mirrors.spec(31.8) == "mirror31.8" and mirrors.spec(210.0) == "mirror30" and rots.spec(90) == "rot90"
    R, _ = parse_transform(mirrors.spec(31.8), PLANE).sample(1, np.random.default_rng(0))
    np.testing.assert_allclose(R[0], mirror(31.8), atol=1e-12)
    assert mirrors.distance(179.0, 1.0) == pytest.approx(2.0) and rots.distance(350.0, 10.0) == pytest.approx(20.0)
    assert whole_spec(rots) == "rotate" and whole_spec(mirrors) == "rotate+reflect_x"


def test_3d_families_turn_about_the_rotation_axis():
    mirrors, rots = families(SPACE, ["mirror", "rot"])
    assert rots.spec(90) == "rot90_z" and mirrors.spec(45) == "mirror45_z" and whole_spec(rots) == "rotate_z"
    R, _ = parse_transform(mirrors.spec(45), SPACE).sample(1, np.random.default_rng(0))
    np.testing.assert_allclose(R[0] @ [0, 0, 1], [0, 0, 1], atol=1e-12)  # the plane contains z


def test_families_refuse_what_the_frame_cannot_have():
    with pytest.raises(ConfigError, match="unknown family 'shear'"):
        families(PLANE, ["shear"])
    line = Schema(Frame(dim=1, axes=("x",)), (Field("p", "point", ("x",)),))
    with pytest.raises(ConfigError, match="1d frame"):
        families(line, ["mirror"])


# ---------------------------------------------------------------------- objective


def test_support_is_the_largest_projection():
    trajs = Trajectories(np.array([0, 0, 1]), np.array([0, 1, 0], dtype=np.float32),
                         {"x": np.array([1.0, -2.0, 0.0], np.float32), "y": np.array([0.0, 0.0, 3.0], np.float32)})
    u = directions(2)
    expected = np.stack([np.maximum(u @ [1.0, 0.0], u @ [-2.0, 0.0]), u @ [0.0, 3.0]])
    np.testing.assert_allclose(support(trajs, PLANE), expected, rtol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(directions(3), axis=1), 1.0)


def test_objective_reads_the_known_symmetries(objective):
    """The mirrors across the long and short axes and the half turn read as the null does; the
    frame's own mirrors and the quarter turn do not."""
    for spec in ("mirror30", "mirror120", "rot180"):
        assert objective.p_value(spec, 100) > 0.01, spec
    for spec in ("mirror0", "mirror90", "rot90", "rotate"):
        assert objective.p_value(spec, 100) < 0.01, spec
    assert objective("mirror30") < objective("mirror35") < objective("mirror45")


def test_objective_is_a_fixed_function(objective):
    """Common random numbers: the same candidate always scores the same (random angles too)."""
    assert objective("rotate") == objective("rotate") and objective("mirror31") == objective("mirror31")


def test_objective_needs_trajectories():
    with pytest.raises(DataError, match="search.n_traj"):
        SummaryMMD(stretched(n_traj=10), PLANE, seed=0)


# ---------------------------------------------------------------------- minimiser and read-off


def test_descend_and_profile_minima():
    values = np.array([3.0, 1.0, 2.0, 5.0, 4.0, 0.5, 6.0])
    assert descend(values, 3) == 1 and descend(values, 4) == 5 and descend(values, 6) == 5
    assert profile_minima(values) == [1, 5]


def test_read_lattice_fits_dihedral_lines_and_cyclic_turns():
    mirrors, rots = Family("mirror", 180.0, "", ()), Family("rot", 360.0, "", ())
    text, specs = read_lattice(mirrors, [30.3, 74.6, 120.2, 165.4], 0.5, 2.0, ACCEPT_ALL)
    assert text == "4 lines at 30 + k*45" and specs == ["mirror30", "mirror75", "mirror120", "mirror165"]
    text, specs = read_lattice(rots, [359.9, 89.2, 180.7, 270.3], 0.5, 2.0, ACCEPT_ALL)
    assert text.startswith("C4") and specs == ["rot90", "rot180", "rot270"]
    # Two lines 40 degrees apart are no dihedral pattern: each is proposed alone.
    text, specs = read_lattice(mirrors, [10.2, 50.1], 0.5, 2.0, ACCEPT_ALL)
    assert text == "no lattice" and specs == ["mirror10", "mirror50"]
    assert read_lattice(rots, [0.3], 0.5, 2.0, ACCEPT_ALL) == ("", [])


def ACCEPT_ALL(spec: str) -> bool:
    return True


def test_a_lattice_beside_the_named_lines_is_proposed_as_the_named_lines():
    """The pusher's seed 4: minima a few tenths off the pen's lines whose fitted offset rounds to
    0.5. Proposing the fitted lattice beside the named one certified both, and D360 with them."""
    mirrors = families(PLANE, ["mirror"])[0]
    text, specs = read_lattice(mirrors, [0.31, 45.4, 90.28, 135.3], 0.5, 1.0, ACCEPT_ALL)
    assert specs == ["mirror0", "mirror45", "mirror90", "mirror135"] and text.startswith("4 lines at 0 + k*45 (named")
    # One named line the objective's own test rejects, and the fitted lattice stands, alone.
    tested = []
    def rejects_45(spec: str) -> bool:
        tested.append(spec)
        return spec != "mirror45"
    text, specs = read_lattice(mirrors, [0.31, 45.4, 90.28, 135.3], 0.5, 1.0, rejects_45)
    assert specs == ["mirror0.5", "mirror45.5", "mirror90.5", "mirror135.5"] and text == "4 lines at 0.5 + k*45"
    assert "mirror45" in tested
    # Lines no named line is near (the billiard turned by 30 degrees) are not tested at all.
    tested.clear()
    text, specs = read_lattice(mirrors, [30.3, 74.6, 120.2, 165.4], 0.5, 1.0, rejects_45)
    assert specs == ["mirror30", "mirror75", "mirror120", "mirror165"] and tested == []


def test_a_lone_minimum_beside_a_named_point_is_proposed_as_it_unless_rejected():
    mirrors, rots = families(PLANE, ["mirror", "rot"])
    assert read_lattice(mirrors, [89.72], 0.5, 1.0, ACCEPT_ALL) == ("1 line at 90 + k*180 (named; fitted 89.72)",
                                                                   ["mirror90"])
    assert read_lattice(mirrors, [89.72], 0.5, 1.0, lambda spec: False)[1] == ["mirror89.5"]
    assert read_lattice(mirrors, [179.6], 0.5, 1.0, ACCEPT_ALL) == ("1 line at 0 + k*180 (named; fitted -0.40)",
                                                                   ["mirror0"])
    # a turn that fits no cyclic lattice: each alone, the named one where it is near and accepted
    assert read_lattice(rots, [88.9, 200.2], 0.5, 2.0, ACCEPT_ALL) == ("no lattice", ["rot90", "rot200"])
    assert prefer_named(mirrors, [30.0, 75.0], 1.0, ACCEPT_ALL) is None


def test_search_family_finds_the_stretched_axes(objective):
    mirrors = families(PLANE, ["mirror"])[0]
    threshold = float(np.quantile(objective.null("identity", 100)[1], 0.99))
    result = search_family(objective, lambda s: objective.p_value(s, 100), mirrors, 5.0, 2,
                           np.random.default_rng(0), threshold, 0.01, 0.5)
    kept = sorted(m.deg for m in result.kept)
    assert len(kept) == 2 and abs(kept[0] - 30.0) < 2.0 and abs(kept[1] - 120.0) < 2.0
    assert result.lattice.startswith("2 lines at") and not result.whole
    assert result.proposals == [mirrors.spec(float(result.lattice.split()[3])),
                                mirrors.spec(float(result.lattice.split()[3]) + 90.0)]


def test_minima_far_above_the_line_are_not_refined_and_change_nothing():
    """A discriminator's profile: four sharp lines at 30 + k*45 (0 at the line, 3 acceptance
    lines a degree away) and, everywhere else, a rippled plateau 20 lines up whose many minima
    no symmetry explains. Refining only minima within 10 lines keeps the same minima and the
    same proposals, and spends no evaluation on the plateau's minima."""
    mirrors = families(PLANE, ["mirror"])[0]
    lines = np.array([30.0, 75.0, 120.0, 165.0])

    def value(spec: str) -> float:
        deg = float(spec.removeprefix("mirror").removesuffix("_z"))
        off = np.min(np.abs((deg - lines + 90.0) % 180.0 - 90.0))
        return float(min(3.0 * off, 20.0 + np.sin(np.radians(deg) * 40.0)))

    def run(refine_within: float):
        calls = []
        result = search_family(lambda s: calls.append(s) or value(s), lambda s: 0.5 if value(s) < 1.0 else 0.0,
                               mirrors, 1.0, 4, np.random.default_rng(0), 1.0, 0.01, 0.5,
                               refine_within=refine_within)
        return result, len(calls)

    every, cost_every = run(np.inf)
    gated, cost_gated = run(10.0)
    assert every.unrefined == [] and len(every.minima) > len(lines)  # the plateau's minima were refined too
    assert [m.deg for m in gated.kept] == [m.deg for m in every.kept]
    assert gated.proposals == every.proposals == [mirrors.spec(d) for d in lines]
    assert len(gated.minima) == len(lines) and len(gated.unrefined) == len(every.minima) - len(lines)
    assert all(value(mirrors.spec(d)) > 10.0 for d in gated.unrefined)
    assert cost_gated < cost_every
    cached = FamilyResult.from_dict(gated.to_dict(), mirrors)
    assert cached.unrefined == gated.unrefined


# ---------------------------------------------------------------------- end to end


@pytest.mark.slow
def test_search_cli_finds_the_turned_billiards_lines(workdir):
    """``python -m symsweep.search`` on the billiard recorded 30 degrees off, at a tiny size:
    the four mirror lines at 30 + 45k (within 1 degree) and the quarter turn are proposed, and
    every proposal, the identity control and SO(2) run as cells of one MLflow parent, with the
    sweep's report and groups.md written for them."""
    from mlflow.tracking import MlflowClient  # lazy: the fast tests above need no MLflow

    r = run_cli(["-m", "symsweep.search", "+experiment=search_billiard_turned", "search.n_traj=600",
                 "data.n_traj=300", "search.grid_deg={mirror:5,rot:10}", "search.n_perm=50",
                 "discriminator.max_steps=9", "data.rollout_workers=1",
                 "sensitivity.enabled=false", "control.initial_state=false", "trees.max_iter=20", *ONE_SPLIT], workdir)
    assert r.returncode == 0, r.stderr[-3000:]
    out = workdir / "outputs" / "search_billiard_turned"
    lines = (out / "search.md").read_text()
    found = [line for line in lines.splitlines() if line.startswith("- mirror:")][0]
    offset = float(found.split("lines at ")[1].split(" ")[0])
    assert abs(offset - 30.0) <= 1.0, found
    assert "- rot: C4: rotations by k*90; proposed: rot90 (c4), rot180 (c2), rot270" in lines  # with the sweep names
    table = (out / "table.csv").read_text()
    for spec in ("identity", "rotate", "rot90", "rot180", "rot270"):
        assert f",{spec}," in table
    assert (out / "groups.md").exists() and (out / "search.png").stat().st_size > 0
    client = MlflowClient(tracking_uri=f"sqlite:///{workdir / 'mlflow.db'}")
    parents = [p for e in client.search_experiments() for p in client.search_runs(
        [e.experiment_id], filter_string="tags.`symsweep.role` = 'sweep'")]
    assert len(parents) == 1
    children = client.search_runs([parents[0].info.experiment_id],
                                  filter_string=f"tags.`mlflow.parentRunId` = '{parents[0].info.run_id}'")
    assert len(children) == 9  # identity, 4 mirrors, 3 rotations, rotate
    assert "search.png" in [a.path for a in client.list_artifacts(parents[0].info.run_id)]
    assert len(list((workdir / "data" / "search" / "billiard_turned" / "random").glob("*.json"))) == 1
    # group.yaml as for a sweep: export reads the search's parent. At this size nothing is
    # certified, so it refuses the trivial group, naming the search's system (a certified
    # search's group.yaml, D1 from mirror90 on the gravity billiard: docs/search.md).
    r = run_cli(["-m", "symsweep.export", "search_billiard_turned", "--env", "billiard_turned", "--policy", "random"],
                workdir)
    assert r.returncode == 2 and "billiard_turned/random (observational)" in r.stderr and "trivial" in r.stderr, r.stderr


@pytest.mark.slow
def test_the_search_runs_on_a_gymnasium_id(tmp_path):
    """The search on an env given by its gymnasium ID alone (Pendulum-v1, through env=gymnasium's
    GymnasiumSim), without the certificate: gravity leaves the pendulum one mirror, the vertical
    line (mirror0, reflect_y), and no rotation, and that is what it proposes: one line within a
    degree of 0, proposed as the named line mirror0 (scheme 3: in place of the fitted one,
    which at this size may round to 179.5)."""
    from symsweep.search.run import run_search

    cfg = _search_config("+experiment=search_pendulum", "search.n_traj=600", "search.n_perm=50",
                         "search.certify=false", "data.rollout_workers=1", f"paths.data={tmp_path}/data",
                         f"paths.outputs={tmp_path}/outputs")
    assert cfg.env.id == "Pendulum-v1" and cfg.env.sim._target_.endswith("GymnasiumSim")
    outcome = run_search(cfg)
    found = {r.family.name: r for r in outcome.results}
    mirror, rot = found["mirror"], found["rot"]
    assert [mirror.family.distance(m.deg, 0.0) < 1.0 for m in mirror.kept] == [True], mirror.kept
    assert mirror.proposals == ["mirror0"] and not rot.proposals
    assert outcome.transforms[0] == "identity" and outcome.transforms[-1] == "rotate"


# ---------------------------------------------------------------------- the edge


def _search_config(*overrides: str):
    from hydra import compose, initialize_config_dir

    from symsweep.sweep.grid import config_dir

    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose("search", overrides=list(overrides))


def test_a_certified_cell_is_the_sweeps_cell():
    """A proposal's cell has the key a sweep of the same transform computes, so a cell a sweep
    already ran is reused, and the search's own settings never change a cell's key."""
    from symsweep.search.certify import cell_config
    from symsweep.sweep.systems import cell_key
    from tests.helpers.config import compose_config

    cfg = _search_config("+experiment=search_billiard_turned", "search.n_traj=123")
    swept = compose_config("+experiment=search_billiard_turned", "transform=custom", "transform.spec=mirror30")
    assert cfg.env.sim.frame_deg == 30.0 and cfg.search.n_traj == 123
    assert cell_key(cell_config(cfg, "mirror30")) == cell_key(swept)
    assert cell_key(cell_config(cfg, "mirror30")) != cell_key(cell_config(cfg, "mirror31"))


def test_the_pusher_searchs_identity_is_the_pusher_sweeps_cell():
    """The pusher's search certifies at the sweep's size and growth (data.max_traj), so the
    cells both run (the identity and rotate) are one: a search after ``+experiment=pusher``
    reuses them.
    (Its max_traj once differed, null against auto, and the two keys with it.)"""
    from symsweep.search.certify import cell_config
    from symsweep.sweep.systems import cell_key
    from tests.helpers.config import compose_config

    cfg = _search_config("+experiment=search_pusher")
    for spec in ("identity", "rotate"):
        swept = compose_config("+experiment=pusher", "policy=random_pusher", f"transform={spec}")
        assert cfg.data.max_traj == swept.data.max_traj == "auto"
        assert cell_key(cell_config(cfg, spec)) == cell_key(swept), spec


def test_search_reads_a_recorded_datasets_search_part(tmp_path):
    """A recorded dataset is split, not refused: the search reads its search part only
    (tests/test_search_parquet.py tests the split and the certificate's part)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from symsweep.search.run import search_data, search_seed
    from symsweep.search.split import split_recorded

    xy = np.random.default_rng(0).normal(size=(2, 100 * 4))
    pq.write_table(pa.table({"traj_id": np.repeat(np.arange(100), 4), "t": np.tile(np.arange(4.0), 100),
                             "x": xy[0], "y": xy[1]}), tmp_path / "x.parquet")
    cfg = _search_config("env=parquet", "policy=recorded", f"env.path={tmp_path}/x.parquet", f"paths.data={tmp_path}",
                         "env.schema={frame: {dim: 2d, axes: [x, y]}, fields: {p: {kind: point, columns: [x, y]}}}")
    trajs, _ = search_data(cfg)
    assert trajs.n_traj == 40 and set(trajs.ids.tolist()) < set(range(100))
    cert = split_recorded(cfg).certificate
    assert not set(trajs.ids.tolist()) & set(pq.read_table(cert).column("traj_id").to_numpy().tolist())
    assert search_seed(0) != 0 and search_seed(0) == search_seed(0) < 2**31


def test_an_isotropic_cloud_is_the_whole_circle():
    """Where every angle reads as the null does, the family is reported as one set."""
    objective = SummaryMMD(stretched(n_traj=800, ratio=1.0), PLANE, seed=2)
    threshold = float(np.quantile(objective.null("identity", 100)[1], 0.99))
    for fam in families(PLANE, ["mirror", "rot"]):
        result = search_family(objective, lambda s: objective.p_value(s, 100), fam, 20.0, 2,
                               np.random.default_rng(0), threshold, 0.01, 0.5)
        assert result.whole and result.proposals == [] and result.minima == [], fam.name


def test_a_family_result_survives_its_cache(objective):
    from symsweep.search.optimise import FamilyResult

    mirrors = families(PLANE, ["mirror"])[0]
    result = search_family(objective, lambda s: 0.5, mirrors, 30.0, 1, np.random.default_rng(0), 1.0, 0.01, 0.5)
    back = FamilyResult.from_dict(result.to_dict(), mirrors)
    assert back.minima == result.minima and back.proposals == result.proposals and back.lattice == result.lattice
    np.testing.assert_array_equal(back.values, result.values)
    with pytest.raises(ValueError, match="not 'rot'"):
        FamilyResult.from_dict(result.to_dict(), families(PLANE, ["rot"])[0])


def test_tilted_cells_turn_each_proposal():
    from symsweep.search.optimise import FamilyResult
    from symsweep.search.run import tilted

    mirrors, rots = families(SPACE, ["mirror", "rot"])
    found = [FamilyResult(mirrors, np.zeros(1), np.zeros(1), 0.0, [], 0.01, proposals=["mirror179.5_z"]),
             FamilyResult(rots, np.zeros(1), np.zeros(1), 0.0, [], 0.01, proposals=["rot90_z"])]
    assert tilted(found, [1.0, 5.0]) == ["mirror0.5_z", "mirror4.5_z", "rot91_z", "rot95_z"]
    both = [FamilyResult(mirrors, np.zeros(1), np.zeros(1), 0.0, [], 0.01, proposals=["mirror89.5_z", "mirror90_z"])]
    assert tilted(both, [0.5, 1.0]) == ["mirror90_z", "mirror90.5_z", "mirror91_z"]  # each once


@pytest.mark.slow
def test_search_cli_bad_family_is_one_line(fresh_workdir):
    """A family the search does not have stops it before any rollout or MLflow store exists."""
    r = run_cli(["-m", "symsweep.search", "+experiment=search_billiard_turned", "search.families=[mirror,shear]"],
                fresh_workdir)
    assert r.returncode == 2, r.stderr[-2000:]
    assert "search.families: unknown family 'shear'; pick from mirror, rot" in r.stdout + r.stderr
    assert "Traceback" not in r.stderr
    assert not (fresh_workdir / "mlflow.db").exists() and not (fresh_workdir / "data").exists()


def test_a_proposal_a_sweep_names_otherwise_shows_that_name():
    """The search names elements by what they are (mirror0, rot90); a sweep names the same ones
    reflect_y and c4. search.md shows both, placed by the group algebra, not by string."""
    from symsweep.search.outputs import named

    space = SPACE.frame
    assert [named(s, PLANE.frame) for s in ("mirror0", "mirror90", "mirror45", "rot90", "rot180", "rot60", "rot30")] == [
        "mirror0 (reflect_y)", "mirror90 (reflect_x)", "mirror45", "rot90 (c4)", "rot180 (c2)", "rot60 (c6)", "rot30"]
    assert named("mirror0_z", space) == "mirror0_z (reflect_y)" and named("rotate_z", space) == "rotate_z"
    # about a found axis off the frame's, c4 (about z) is another element: no alias
    assert named("rot90_tilt30az60", space, "tilt30az60") == "rot90_tilt30az60"
    assert named("mirror0", None) == "mirror0"
    assert named("mirror90", Frame(dim=2, axes=("u", "v"))) == "mirror90 (reflect_u)"  # by the frame's axis names
