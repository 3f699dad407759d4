"""A confounded cell re-runs interventionally by itself, end to end: Hydra -> MLflow -> table.csv.

Billiard's starts lie in a disc, so translate_x moves them where none lie: observationally it
can only read confounded. Billiard can start from given states, so the sweep re-runs the cell
as ``translate_x@intervened`` (class 1 simulated anew from the translated starts), which reads
asymmetric (a translated ball bounces where no wall is), and it runs no ``@matched`` cell. A
rerun reuses the finished re-run; with ``control.intervene=off`` matching is the re-run again.
"""

from __future__ import annotations

import pytest
from mlflow.tracking import MlflowClient

from tests.helpers.cli import ONE_SPLIT, read_table, run_cli

pytestmark = pytest.mark.slow

# Small: two transforms, 600 trajectories (240 test), a short training budget, one process.
# No planted control, so nothing can read symmetric; the test is about the confounded cell.
TINY = [*ONE_SPLIT, "transform=identity,translate_x", "data.n_traj=600", "discriminator.min_steps=40",
        "discriminator.max_steps=120", "sensitivity.enabled=false", "hydra/launcher=basic",
        "experiment_name=intervened"]


def _cells(workdir, parent_id: str) -> dict[str, object]:
    client = MlflowClient(f"sqlite:///{workdir}/mlflow.db")
    exp = client.get_experiment_by_name("intervened")
    runs = client.search_runs([exp.experiment_id], filter_string=f"tags.`mlflow.parentRunId` = '{parent_id}'")
    return {r.data.tags["symsweep.transform"]: r for r in runs}


def _parent(workdir) -> str:
    client = MlflowClient(f"sqlite:///{workdir}/mlflow.db")
    exp = client.get_experiment_by_name("intervened")
    (latest,) = client.search_runs([exp.experiment_id], filter_string="tags.`symsweep.role` = 'sweep'",
                                   order_by=["attributes.start_time DESC"], max_results=1)
    return latest.info.run_id


def test_a_confounded_billiard_cell_is_decided_interventionally_and_not_matched(workdir):
    r = run_cli(["-m", "symsweep", *TINY, "-m"], workdir)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    table = read_table(workdir / "outputs/intervened/table.csv")
    assert set(table) == {("billiard", "random", t) for t in ("identity", "translate_x", "translate_x@intervened")}
    raw, rerun = table[("billiard", "random", "translate_x")], table[("billiard", "random", "translate_x@intervened")]
    assert raw["verdict"] == "confounded" and raw["best_answer"] == "False", raw
    assert rerun["verdict"] == "asymmetric" and rerun["best_answer"] == "True", rerun
    # Both classes start from the translated starts, so the starts no longer tell them apart.
    assert abs(float(rerun["init_accuracy"]) - 0.5) < 0.1, rerun
    assert int(rerun["n_test"]) == int(raw["n_test"])  # every trajectory, where matching keeps a part
    # Holm counts the re-run in the cell's own family, as it counts a matched one.
    assert {row["holm_family"] for row in table.values()} == {"3"}
    assert {row["test"] for row in table.values()} == {"observational"}
    assert "translate_x@intervened" in (workdir / "outputs/intervened/groups.md").read_text()
    assert "broken (the better discriminator's accuracy, %): translate_x@intervened" in (
        workdir / "outputs/intervened/groups.md").read_text()

    # MLflow: a child run of the sweep beside the raw cell, named so, that ran the interventional test.
    parent = _parent(workdir)
    cells = _cells(workdir, parent)
    assert set(cells) == {"identity", "translate_x", "translate_x@intervened"}
    intervened = cells["translate_x@intervened"]
    assert intervened.info.run_name == "translate_x@intervened · billiard/random · s0"
    assert intervened.info.status == "FINISHED" and intervened.data.tags["symsweep.verdict"] == "asymmetric"
    assert intervened.data.params["test.mode"] == "interventional"
    assert cells["translate_x"].data.params["test.mode"] == "observational"
    assert {"starts_altered_fraction", "n_restarted"} <= set(intervened.data.metrics)
    # made by the sweep, beside (not inside) data/labelled, the DVC transform stage's output
    assert list((workdir / "data/reruns/billiard/random/translate_x").glob("interventional/seed0-*.parquet"))
    assert not (workdir / "data/labelled/billiard/random/translate_x/interventional").exists()

    # A rerun trains nothing: the finished re-run is reused like any cell.
    again = run_cli(["-m", "symsweep", *TINY, "-m"], workdir)
    assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-3000:]
    assert "billiard/random/translate_x@intervened/seed0: asymmetric" in again.stdout
    assert again.stdout.count(", reused)") == 3 and ", ran)" not in again.stdout, again.stdout[-2000:]

    # Without interventions, matching is the re-run again (the fallback recorded data gets).
    off = run_cli(["-m", "symsweep", *TINY, "control.intervene=off", "-m"], workdir)
    assert off.returncode == 0, off.stdout[-3000:] + off.stderr[-3000:]
    table = read_table(workdir / "outputs/intervened/table.csv")
    assert set(table) == {("billiard", "random", t) for t in ("identity", "translate_x", "translate_x@matched")}
    assert table[("billiard", "random", "translate_x@matched")]["best_answer"] == "True"
    assert "billiard/random/translate_x/seed0: confounded" in off.stdout and ", reused)" in off.stdout


# A confounded cell whose re-run cannot decide at the first size: a shift by 0.4 moves billiard's
# starts out of their disc (the initial-state control sees it at once), but over 4 steps of a
# slow ball (speed_std 0.1) almost none reaches a wall, so the shifted and the re-simulated
# balls move alike and, with no planted control, the re-run can only read inconclusive.
GROWS = [*ONE_SPLIT[:1], "transform=translate_by", "transform.offset=0,0.4", "env.sim.horizon=4",
         "env.sim.speed_std=0.1", "data.n_traj=100", "data.max_traj=400", "discriminator.min_steps=40",
         "discriminator.max_steps=120", "sensitivity.enabled=false", "hydra/launcher=basic",
         "experiment_name=intervened"]


def test_an_undecided_re_run_grows_as_the_raw_cell_does(workdir):
    """With ``data.max_traj`` set, an ``@intervened`` re-run left inconclusive is tested again at
    each larger planned size, spending at each the share of the level the raw cell's plan gave
    it (½ at n, ¼ at 2n and at 4n). The run records the share and the size that decided it, so
    the report pays for the looks; a rerun of the sweep trains nothing."""
    r = run_cli(["-m", "symsweep", *GROWS, "-m"], workdir)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    out = r.stdout + r.stderr
    assert "shift0.4_x@intervened/seed0: inconclusive among the sweep's 2 cells at 100 trajectories; rolling out 200" in out
    assert "shift0.4_x@intervened/seed0: inconclusive among the sweep's 2 cells at 200 trajectories; rolling out 400" in out
    table = read_table(workdir / "outputs/intervened/table.csv")
    raw, rerun = table[("billiard", "random", "shift0.4_x")], table[("billiard", "random", "shift0.4_x@intervened")]
    assert raw["verdict"] == "confounded" and int(raw["n_traj"]) == 100, raw  # a confounded raw cell is final
    assert rerun["verdict"] == "inconclusive" and int(rerun["n_traj"]) == 400, rerun
    cells = _cells(workdir, _parent(workdir))
    first, grown = cells["shift0.4_x"], cells["shift0.4_x@intervened"]
    assert first.data.metrics["look_share"] == 0.5 and grown.data.metrics["look_share"] == 0.25
    assert grown.data.params["test.mode"] == "interventional" and grown.data.params["n_traj"] == "400"
    assert grown.data.tags["symsweep.data_hash"] != first.data.tags["symsweep.data_hash"]  # the 4n rollout's

    again = run_cli(["-m", "symsweep", *GROWS, "-m"], workdir)
    assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-3000:]
    assert "billiard/random/shift0.4_x@intervened/seed0: inconclusive (" in again.stdout
    assert ", ran)" not in again.stdout, again.stdout[-2000:]
