"""More trajectories for an undecided cell (``data.max_traj``): planned sizes, Bonferroni over
them, refused for datasets, and end to end through a sweep."""

from __future__ import annotations

import numpy as np
import pytest

from symsweep.stages.discriminate import CellResult
from symsweep.stages.scoring import outcome
from symsweep.stages.spec import VerdictSpec
from symsweep.sweep.cell import rerun_key
from symsweep.sweep.looks import planned_sizes, shares
from symsweep.sweep.systems import resolve_cell
from symsweep.util.errors import ConfigError
from symsweep.verdicts.discriminator import History
from tests.helpers.cli import read_table, run_cli
from tests.helpers.config import compose_config


@pytest.mark.parametrize("n, most, sizes", [(2000, None, [2000]), (2000, 2000, [2000]), (2000, 8000, [2000, 4000, 8000]),
                                            (2000, 5000, [2000, 4000, 5000]), (2000, 3000, [2000, 3000])])
def test_sizes_double_up_to_the_most(n, most, sizes):
    assert planned_sizes(n, most) == sizes
    assert sum(shares(len(sizes))) == pytest.approx(1.0)


def test_auto_is_two_doublings_and_the_first_size_spends_half_the_level():
    assert planned_sizes(2000, "auto") == [2000, 4000, 8000]
    assert shares(3) == [0.5, 0.25, 0.25] and shares(1) == [1.0]


@pytest.mark.parametrize("most", [1000, 2.5, True, "many", "Auto"])
def test_a_bad_max_traj_is_refused_naming_the_field(most):
    with pytest.raises(ConfigError, match="data.max_traj"):
        planned_sizes(2000, most)


def test_every_look_is_the_same_cell_at_a_larger_size_and_knows_how_many_there_are(tmp_path):
    spec = resolve_cell(compose_config(f"paths.data={tmp_path}", "data.n_traj=1000", "data.max_traj=4000"))
    assert [look.source.n_traj for look in spec.looks] == [2000, 4000]
    assert spec.test.look_share == 0.5 and [look.test.look_share for look in spec.looks] == [0.25, 0.25]
    assert not any(look.looks for look in spec.looks)
    assert len({spec.key} | {look.source.key for look in spec.looks}) == 3  # its own rollout at each size
    plain = resolve_cell(compose_config(f"paths.data={tmp_path}", "data.n_traj=1000"))
    assert plain.test.look_share == 1.0 and not plain.looks and plain.key != spec.key


def test_a_re_run_planned_to_grow_has_a_key_of_its_own(tmp_path):
    """A re-run that may grow spends a share of the level at each size, so it is another
    procedure than one test at the whole level: its key must differ, or a sweep would reuse a
    re-run recorded the other way. With no data.max_traj the key is the one it always was."""
    def cell(*overrides):
        return resolve_cell(compose_config(f"paths.data={tmp_path}", "transform=translate_x", *overrides))

    plain = cell("data.n_traj=1000")
    assert plain.intervened_key and rerun_key((plain,), plain.intervened_key) == plain.intervened_key
    ladder = (spec := cell("data.n_traj=1000", "data.max_traj=4000"), *spec.looks)
    keys = [rerun_key(ladder[i:], ladder[i].intervened_key) for i in range(3)]
    assert len(set(keys)) == 3 and plain.intervened_key not in keys
    # Started at the last size, at its quarter of the level, it is still not that size's plain re-run,
    # though it tests the same data the same way.
    last = cell("data.n_traj=4000")
    assert ladder[2].intervened_key == last.intervened_key and keys[2] != last.intervened_key


@pytest.mark.parametrize("most, refused", [("9000", True), ("auto", False)])
def test_a_dataset_stays_as_given(tmp_path, most, refused):
    cfg = compose_config("env=parquet", "policy=recorded", f"env.path={tmp_path}/x.parquet", f"data.max_traj={most}",
                         "env.schema={frame: {dim: 2d, axes: [x, y]}, fields: {p: {kind: point, columns: [x, y]}}}")
    (tmp_path / "x.parquet").write_bytes(b"")
    if refused:
        with pytest.raises(ConfigError, match="data.max_traj"):
            resolve_cell(cfg)
    else:
        spec = resolve_cell(cfg)
        assert not spec.looks and spec.test.look_share == 1.0


def test_every_p_value_pays_for_its_share_of_the_level():
    rng = np.random.default_rng(0)
    labels = np.repeat([0, 1], 200)
    found = (outcome("gru", rng.normal(size=400) + 0.25 * labels, labels, VerdictSpec(), 0),)
    one, three = (CellResult(test=found[0].result, history=History(), init=None, n_train=1, n_val=1,
                             discriminators=found, look_share=w) for w in (1.0, 0.25))
    assert 0 < one.p_asymmetry < 0.2 and three.p_asymmetry == pytest.approx(4 * one.p_asymmetry)
    assert 0 < one.p_equivalence < 0.2 and three.p_equivalence == pytest.approx(4 * one.p_equivalence)


@pytest.mark.slow
def test_an_undecided_cell_is_rolled_out_again_at_every_planned_size(workdir):
    """Without its planted control identity can never read symmetric, so it stays undecided
    and takes every planned size; C3 (broken by billiard's square walls) decides where it can.
    Each row says how many trajectories decided it, and a rerun trains nothing."""
    cells = ["transform=identity,c3", "data.n_traj=80", "data.max_traj=640", "discriminator.min_steps=40",
             "discriminator.max_steps=120", "sensitivity.enabled=false", "hydra/launcher=basic",
             "control.initial_state=false", "experiment_name=looks"]
    r = run_cli(["-m", "symsweep", *cells, "-m"], workdir)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    table = read_table(workdir / "outputs/looks/table.csv")
    identity, c3 = table[("billiard", "random", "identity")], table[("billiard", "random", "c3")]
    assert identity["verdict"] != "asymmetric" and int(identity["n_traj"]) == 640, identity
    out = r.stdout + r.stderr
    assert all(f"rolling out {n}" in out for n in (160, 320, 640)), out[-3000:]
    assert c3["verdict"] == "asymmetric" and int(c3["n_traj"]) in (80, 160, 320, 640), c3
    again = run_cli(["-m", "symsweep", *cells, "-m"], workdir)
    assert again.returncode == 0 and ", ran)" not in again.stdout, again.stdout[-2000:]
