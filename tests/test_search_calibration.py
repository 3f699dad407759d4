"""What the search's calibration benchmark counts as "outside the true group".

``benchmarks/search_calibration.py`` reports the rate at which a seed certifies an element
outside each system's true group; that rate is the issue's bar (at most 1 in 20). The count is
only as good as the classification, so each system's group is checked here on the names the
search proposes: the elements of the group, the same elements a half degree off, and the
elements the physics breaks.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from symsweep.sweep.grid import config_dir
from symsweep.sweep.systems import make_schema

ROOT = Path(__file__).resolve().parents[1]


def _benchmark():
    spec = importlib.util.spec_from_file_location("search_calibration", ROOT / "benchmarks/search_calibration.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


CASES = {
    "search_billiard_turned": (
        ["identity", "mirror30_z", "mirror75_z", "mirror120_z", "mirror165_z", "rot90_z", "rot180_z", "rot270_z"],
        ["mirror30.5_z", "mirror0_z", "mirror90_z", "rot45_z", "rot90.5_z", "rotate", "translate_x"],
    ),
    "search_billiard_gravity": (
        ["identity", "mirror90_z", "reflect_x"],
        ["mirror90.5_z", "mirror0_z", "reflect_y", "rot180_z", "c2", "rotate", "translate_y"],
    ),
    "search_pusher": (
        ["identity", "mirror0_z", "mirror45_z", "mirror90_z", "mirror135_z", "rot90_z", "c4"],
        ["mirror44.5_z", "mirror22.5_z", "rot45_z", "c8", "rotate"],
    ),
    "search_pendulum": (
        ["identity", "mirror0", "reflect_y"],
        ["mirror0.5", "mirror179.5", "mirror90", "reflect_x", "rot180", "c2", "rotate"],
    ),
    "search_uav": (
        ["identity", "rotate_z", "c4_z", "reflect_x", "rotate_z+reflect_x", "translate_x", "translate_z",
         "translate_x+translate_y+translate_z"],
        ["reflect_z", "rotate_x", "rotate_tilt10az0", "rotate_tilt0.5az0", "rotate_x+translate_x"],
    ),
}


@pytest.mark.parametrize("experiment", sorted(CASES))
def test_the_true_group_holds_its_elements_and_nothing_a_half_degree_off(experiment):
    bench = _benchmark()
    assert set(CASES) == set(bench.TRUE_GROUPS)
    group, translations = bench.TRUE_GROUPS[experiment]
    with initialize_config_dir(str(config_dir()), version_base="1.3"):
        cfg = compose("search", [f"+experiment={experiment}"])
    frame = make_schema(cfg.env, cfg.policy).frame
    members, strangers = CASES[experiment]
    for name in members:
        assert bench.inside(name, frame, group, translations), (experiment, name)
    for name in strangers:
        assert not bench.inside(name, frame, group, translations), (experiment, name)


# ---------------------------------------------------------------------- the record

def test_the_procedure_is_the_config_less_its_seed_and_paths():
    """Two seeds of one calibration share a key; a changed setting (here the certificate's
    growth, data.max_traj) is another procedure, whose seeds are never mixed with the first's."""
    bench = _benchmark()
    base = bench.procedure("search_billiard_turned", ["data.n_traj=4000"])
    assert base == bench.procedure("search_billiard_turned", ["seed=7", "data.n_traj=4000", "paths.data=/elsewhere",
                                                             "mlflow.tracking_uri=sqlite:///x.db"])
    assert base != bench.procedure("search_billiard_turned", ["data.n_traj=4000", "data.max_traj=null"])
    assert base != bench.procedure("search_billiard_gravity", ["data.n_traj=4000"])
    bench.SEARCH_SCHEME += 1  # a changed search is another procedure too
    assert base != bench.procedure("search_billiard_turned", ["data.n_traj=4000"])


def _entry(seed: int, key: str, outside: bool = False, whole: bool = True) -> dict:
    return {"experiment": "search_billiard_turned", "overrides": [], "seed": seed, "outside": outside,
            "whole": whole, "certified": ["identity"], "out": [], "line": f"seed {seed}: ...", "wall_s": 1.0,
            "procedure": key, "commit": "abc1234"}


def test_a_rerun_skips_the_recorded_seeds_of_its_procedure_only(tmp_path):
    bench = _benchmark()
    record = tmp_path / "records" / "calibration.jsonl"
    assert bench.read_record(record) == []
    for entry in (_entry(0, "p"), _entry(1, "p", outside=True), _entry(2, "q"), _entry(1, "p")):
        bench.append_record(record, entry)
    assert [json.loads(line)["seed"] for line in record.read_text().splitlines()] == [0, 1, 2, 1]
    beside = sorted(p.name for p in record.parent.iterdir())
    assert beside == ["calibration.jsonl", "calibration.jsonl.lock"]  # no temporary left beside it
    done = bench.recorded(bench.read_record(record), "p")
    assert sorted(done) == [0, 1] and done[1]["outside"] is False  # a seed's last entry counts
    results, todo = bench.plan([0, 1, 2, 3], done)
    assert [e["seed"] for e in results] == [0, 1] and todo == [2, 3]  # seed 2 is another procedure's
    assert bench.plan([0, 1], {}) == ([], [0, 1])  # --fresh
    assert "2 seeds (0, 1)" in bench.rates("search_billiard_turned", results)
    assert bench.rates("search_billiard_turned", []) == "search_billiard_turned: no seeds"
    assert ": 0/2 (exact 95% interval [0.000, 0.842]); exact group is the true group: 2/2" in bench.rates(
        "search_billiard_turned", results)


def test_the_uavs_whole_group_asks_for_its_translations_too():
    """groups.md's exact group is the group about the axis; a seed that left a translation
    uncertified found O(2) but not the whole true group, and the row says which it missed."""
    bench = _benchmark()
    rotations = ["identity", "rotate_z", "rotate_z+reflect_x"]
    seeds = [_entry(0, "p") | {"experiment": "search_uav", "certified": [*rotations, "translate_x", "translate_y",
                                                                          "translate_z"]},
             _entry(1, "p") | {"experiment": "search_uav", "certified": [*rotations, "translate_y", "translate_z"]},
             _entry(2, "p", whole=False) | {"experiment": "search_uav", "certified": ["identity"]}]
    row = bench.rates("search_uav", seeds)
    assert "exact group is the true group: 2/3" in row
    assert "every translation (translate_x, translate_y, translate_z) certified too: 1/3" in row
    assert "seed 1 missed translate_x" in row and "seed 2 missed translate_x, translate_y, translate_z" in row
    assert "translation" not in bench.rates("search_billiard_turned", [_entry(0, "p")])


def test_a_row_recorded_under_an_older_scheme_is_reported_by_its_key(tmp_path):
    """A changed scheme gives the current code another key, so a row measured before it is
    reported by the key it was recorded under; running seeds under an old key is refused, as
    is --report with --fresh (one runs nothing, the other everything)."""
    bench = _benchmark()
    record = tmp_path / "calibration.jsonl"
    for seed in (3, 4):
        bench.append_record(record, _entry(seed, "oldkey"))
    cmd = [sys.executable, str(ROOT / "benchmarks" / "search_calibration.py"), "--experiment", "search_billiard_turned",
           "--record", str(record)]
    shown = subprocess.run([*cmd, "--report", "--procedure", "oldkey"], capture_output=True, text=True, timeout=300)
    assert shown.returncode == 0, shown.stderr[-2000:]
    assert "search_billiard_turned, 2 seeds (3, 4): certified an element outside D4: 0/2" in shown.stdout
    for refused in (["--procedure", "oldkey"], ["--report", "--fresh"]):
        r = subprocess.run([*cmd, *refused], capture_output=True, text=True, timeout=300)
        assert r.returncode == 2 and ("--procedure" in r.stderr or "not allowed with" in r.stderr), r.stderr[-2000:]


def test_a_damaged_record_is_named_with_its_line(tmp_path):
    bench = _benchmark()
    record = tmp_path / "calibration.jsonl"
    record.write_text(json.dumps(_entry(0, "p")) + "\n{not json\n")
    with pytest.raises(SystemExit, match=r"calibration.jsonl:2: not a JSON line"):
        bench.read_record(record)


def test_the_record_keeps_each_familys_kept_minima():
    """Circles by degrees, the sphere by unit vectors; a minimum the test rejected is not kept."""
    import numpy as np

    from symsweep.schema.fields import Frame
    from symsweep.search.families import Family
    from symsweep.search.optimise import FamilyResult, Minimum
    from symsweep.search.sphere import SphereFamily, SphereMinimum, SphereResult

    bench = _benchmark()
    circle = FamilyResult(Family("mirror", 180.0, "", ()), np.zeros(1), np.zeros(1), 0.0,
                          [Minimum(30.12345, 0.0, 0.5, ("named",)), Minimum(80.0, 0.1, 1e-9, ("random",))], 0.01)
    sphere = SphereResult(SphereFamily("axis", Frame(dim=3, axes=("x", "y", "z"))), np.zeros((0, 3)), np.zeros(0),
                          0.0, [SphereMinimum((0.0, 0.001, 1.0), 0.0, 0.3, ("named",))], 0.01)
    assert bench.kept_minima([circle, sphere]) == {"mirror": [30.123], "axis": [[0.0, 0.001, 1.0]]}
