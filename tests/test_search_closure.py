"""The search's closure round: with ``report.closure=true`` the elements the certified groups
predict and no cell ran are run as cells under the search's parent, as a sweep's closure
round runs them (tests/test_groups.py::test_closure_runs_the_predicted_elements_as_cells_of_the_same_sweep)."""

from __future__ import annotations

import csv

import pytest

from tests.helpers.cli import ONE_SPLIT, run_cli


@pytest.mark.slow
def test_a_search_of_the_mirrors_alone_runs_the_turns_they_generate(workdir):
    """The turned billiard searched on its mirror circle only: the four lines are proposed and
    certified, they generate D4, and its three turns, which no family searched, run as closure
    cells under the same parent and enter the report (and its Holm family). At 1,000
    trajectories a cell resolves about 15 points of accuracy, so the margin is set to that: the
    test is of the round, not of the verdicts' precision (docs/search.md#calibration is)."""
    from mlflow.tracking import MlflowClient

    r = run_cli(["-m", "symsweep.search", "+experiment=search_billiard_turned", "search.families=[mirror]",
                 "report.closure=true", "search.n_traj=600", "data.n_traj=1000", "search.grid_deg={mirror:5,rot:10}",
                 "search.n_perm=50", "discriminator.max_steps=150", "data.rollout_workers=1",
                 "control.initial_state=false", "trees.max_iter=20", "verdict.margin=0.15", *ONE_SPLIT], workdir)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "closure: 3 element(s) the certified groups predict and no cell ran: rot90_z, rot180_z, rot270_z" in r.stdout + r.stderr
    assert "; closure cells: rot90_z, rot180_z, rot270_z" in r.stdout
    with open(workdir / "outputs" / "search_billiard_turned" / "table.csv") as fh:
        cells = {row["transform"]: row for row in csv.DictReader(fh)}
    assert {"rot90_z", "rot180_z", "rot270_z"} <= set(cells)
    assert {row["holm_family"] for row in cells.values()} == {"8"}  # Holm over the proposals and the round
    groups = (workdir / "outputs" / "search_billiard_turned" / "groups.md").read_text()
    assert "**D4, order 8" in groups
    client = MlflowClient(tracking_uri=f"sqlite:///{workdir / 'mlflow.db'}")
    (parent,) = [p for e in client.search_experiments() for p in client.search_runs(
        [e.experiment_id], filter_string="tags.`symsweep.role` = 'sweep'")]
    children = client.search_runs([parent.info.experiment_id],
                                  filter_string=f"tags.`mlflow.parentRunId` = '{parent.info.run_id}'")
    assert len(children) == 8  # identity, four lines, three turns
