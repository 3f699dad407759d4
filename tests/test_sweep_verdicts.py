"""The quick sweep's physics, asserted end to end: Hydra multirun (joblib) -> MLflow -> table.csv.

Billiard in a square box is exactly D4-symmetric, so without gravity identity, C2, C4 and the
axis reflections must come out symmetric, while C3, C8 and a general rotation must not. Gravity
along -y leaves only the x reflection. Starts drawn in a disc are not translation-invariant,
so translate_x must be flagged confounded. Billiard starts from given states, so the sweep re-runs
it interventionally (``translate_x@intervened``), where the initial-state control must go quiet,
and runs no matched cell.

The first test runs the README's own command, so it also holds the README's quick table
(written by ``scripts/doc_tables.py`` from that command's table.csv) to what a fresh run gives.
"""

from __future__ import annotations

import pytest
import torch
from mlflow.tracking import MlflowClient

from scripts.doc_tables import read_block
from tests.helpers.cli import ROOT, read_table, run_cli

# The README's quick table against a fresh run: verdicts exactly; accuracies within what they
# moved across two machines (docs/billiard.md#across-machines: at most 0.9 points for a GRU
# cell that trains through the step floor, 6.0 for one decided early, which reports the
# accuracy at the evaluation that decided it; the trees did not move).
GRU_TOLERANCE = {"asymmetric": 8.0}  # percentage points, by verdict
GRU_TOLERANCE_DEFAULT = 1.5
TREES_TOLERANCE = 1.5

# For the gravity sweep: the quick sweep's sizes before it grew, with a larger test split:
# 2,250 test trajectories put the 95% interval's half-width near 0.021, so a symmetric cell is
# called symmetric ~99% of the time. The discriminators keep their defaults.
SIZES = ["data.n_traj=5000", "data.splits.train=0.45", "data.splits.val=0.1", "data.splits.test=0.45"]

pytestmark = pytest.mark.slow


def _pct(text: str) -> float:
    return float(text.strip("*"))


def assert_like_the_readme(table: dict[tuple[str, str, str], dict[str, str]]) -> None:
    """The README's quick table, as a fresh run of its command gives it (within the tolerances)."""
    readme = read_block(ROOT / "README.md", "outputs/quick/table.csv")
    fresh = {t: row for (_, _, t), row in table.items()}
    assert set(readme) == set(fresh), (sorted(readme), sorted(fresh))
    for t, shown in readme.items():
        row = fresh[t]
        assert shown["verdict"] == row["verdict"], (t, shown, row)
        gru = GRU_TOLERANCE.get(row["verdict"], GRU_TOLERANCE_DEFAULT)
        assert abs(_pct(shown["GRU accuracy (%)"]) - 100 * float(row["accuracy"])) <= gru, (t, shown, row)
        assert abs(_pct(shown["trees (%)"]) - 100 * float(row["trees_accuracy"])) <= TREES_TOLERANCE, (t, shown, row)


def test_billiard_without_gravity(fresh_workdir):
    workdir = fresh_workdir  # from nothing, as the README's first command runs
    # The README's command, as it is: about 2 to 4 minutes on two quiet cores; 20 leave room for
    # a shared machine (it took over 10 beside five other engineers' sweeps).
    r = run_cli(["-m", "symsweep", "+experiment=quick", "-m"], workdir, timeout=1200)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    table = read_table(workdir / "outputs/quick/table.csv")
    verdict = {t: row["verdict"] for (_, _, t), row in table.items()}
    for t in ("identity", "c2", "c4", "reflect_x", "reflect_y"):
        assert verdict[t] == "symmetric", (t, table[("billiard", "random", t)])
    for t in ("c3", "c8", "rotate"):
        assert verdict[t] == "asymmetric", (t, table[("billiard", "random", t)])
    assert verdict["translate_x"] == "confounded"
    # The interventional re-run starts both classes from the translated starts (the
    # initial-state control goes quiet), and the translation must then read asymmetric: a
    # translated ball bounces where no wall is. It answers translate_x; matching is not run.
    intervened = table[("billiard", "random", "translate_x@intervened")]
    assert abs(float(intervened["init_accuracy"]) - 0.5) < 0.05, intervened
    assert intervened["verdict"] == "asymmetric", intervened
    # every test trajectory of the raw cell, where matching kept only a part
    assert int(intervened["n_test"]) == int(table[("billiard", "random", "translate_x")]["n_test"])
    assert intervened["best_answer"] == "True" and table[("billiard", "random", "translate_x")]["best_answer"] == "False"
    assert not any(t.endswith("@matched") for (_, _, t) in table)
    row = table[("billiard", "random", "identity")]
    assert float(row["ci_low"]) <= float(row["accuracy"]) <= float(row["ci_high"])
    assert int(row["n_test"]) == 4000  # the quick experiment's 10,000 trajectories, 40% test
    assert_like_the_readme(table)
    for f in ("table.md", "table.tex", "table.png", "sweep.json"):
        assert (workdir / "outputs/quick" / f).stat().st_size > 0
    assert "billiard" in r.stdout and "reflect_x" in r.stdout  # the table was printed
    assert "Joblib.Parallel(n_jobs=2" in r.stdout + r.stderr  # the experiment's launcher took effect

    # The report rebuilds the same table from MLflow on demand.
    csv_text = (workdir / "outputs/quick/table.csv").read_text()
    (workdir / "outputs/quick/table.csv").unlink()
    rep = run_cli(["-m", "symsweep.report", "quick"], workdir)
    assert rep.returncode == 0, rep.stderr[-2000:]
    assert (workdir / "outputs/quick/table.csv").read_text() == csv_text

    client = MlflowClient(f"sqlite:///{workdir}/mlflow.db")
    exp = client.get_experiment_by_name("quick")
    runs = client.search_runs([exp.experiment_id])
    parents = [x for x in runs if x.data.tags.get("symsweep.role") == "sweep"]
    children = [x for x in runs if x.data.tags.get("symsweep.role") == "cell"]
    assert len(parents) == 1 and parents[0].info.status == "FINISHED"
    assert len(children) == 10  # nine transforms plus the intervened translate_x
    assert all(c.data.tags["mlflow.parentRunId"] == parents[0].info.run_id for c in children)
    assert all(c.info.status == "FINISHED" for c in children)
    c4 = next(c for c in children if c.data.tags["symsweep.transform"] == "c4")
    assert c4.data.tags["symsweep.verdict"] == "symmetric"
    assert {"test_accuracy", "ci_low", "ci_high", "p_value", "init_accuracy"} <= set(c4.data.metrics)
    assert len(client.get_metric_history(c4.info.run_id, "val_accuracy")) >= 2
    # Decisive stopping: a symmetric-looking cell trains through the whole floor, a decided
    # one stops as soon as its validation accuracy is shown above 0.5 + margin.
    c3 = next(c for c in children if c.data.tags["symsweep.transform"] == "c3")
    assert c4.data.tags["symsweep.stop_reason"] in ("patience", "max_steps"), c4.data.tags
    assert c4.data.metrics["steps_run"] >= 600
    assert c3.data.tags["symsweep.stop_reason"] == "decided" and c3.data.metrics["steps_run"] < 600
    assert c3.data.tags["symsweep.device"] == c4.data.tags["symsweep.device"] == (
        "cuda:0" if torch.cuda.is_available() else "cpu")
    arts = {a.path for a in client.list_artifacts(c4.info.run_id)}
    assert {"config.yaml", "learning_curve.png"} <= arts
    # That a rerun trains nothing is tested on a smaller sweep in tests/test_resume.py.


def test_billiard_with_gravity(workdir):
    r = run_cli(
        ["-m", "symsweep", "+experiment=quick", "env=billiard_gravity",
         "transform=identity,reflect_x,reflect_y", *SIZES, "-m"],
        workdir,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    verdict = {t: row["verdict"] for (_, _, t), row in read_table(workdir / "outputs/quick/table.csv").items()}
    assert verdict["identity"] == "symmetric"
    assert verdict["reflect_x"] == "symmetric"
    # Gravity along -y breaks the y reflection (and with it C2 and C4, which contain it; the
    # quick sweep above covers those, and three cells keep this test inside CI's budget).
    assert verdict["reflect_y"] == "asymmetric"
