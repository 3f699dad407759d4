"""Faults a long sweep meets: many parallel writers on sqlite, a diverging cell, reruns.

(Kill -9 mid-sweep and resume is tests/test_resume.py.)
"""

from __future__ import annotations

from collections import Counter

import pytest
from mlflow.tracking import MlflowClient

from tests.helpers.cli import ONE_SPLIT, read_table, run_cli

pytestmark = pytest.mark.slow

TINY = ["data.n_traj=200", "discriminator.max_steps=6", *ONE_SPLIT]


def _cells(workdir, experiment: str) -> list:
    client = MlflowClient(f"sqlite:///{workdir}/mlflow.db")
    exp = client.get_experiment_by_name(experiment)
    return [r for r in client.search_runs([exp.experiment_id], max_results=1000)
            if r.data.tags.get("symsweep.role") == "cell"]


def test_twenty_parallel_cells_on_sqlite_all_log_without_lock_errors(fresh_workdir):
    workdir = fresh_workdir  # the store is created (and migrated) by this sweep, before its parallel jobs
    # 5 transforms x 4 seeds = 20 cells, two joblib workers writing to one sqlite store.
    transforms = "identity,c2,c3,c4,c8"
    r = run_cli(["-m", "symsweep", "+experiment=quick", f"transform={transforms}", "seed=0,1,2,3",
                 "experiment_name=parallel", *TINY, "-m"], workdir)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-3000:]
    assert "database is locked" not in out
    cells = _cells(workdir, "parallel")
    assert {x.info.status for x in cells} == {"FINISHED"}
    # Every cell once. A cell whose start control fires by chance (at most alpha each: the starts
    # are alike under every element here; c2's did on seed 2) adds its @intervened re-run, logged too.
    raw = [x for x in cells if "@" not in x.data.tags["symsweep.transform"]]
    assert Counter(x.info.status for x in raw) == {"FINISHED": 20}
    assert len({(x.data.tags["symsweep.transform"], x.data.tags["symsweep.seed"]) for x in raw}) == 20
    assert all("test_accuracy" in x.data.metrics for x in cells)


def test_a_diverging_cell_is_recorded_failed_with_its_reason_and_marked_in_the_report(workdir):
    # Adam with lr 1e38 blows the weights up to float32 overflow: the loss is no longer finite.
    r = run_cli(["-m", "symsweep", "+experiment=quick", "transform=identity,c4", "discriminator.lr=1e38",
                 "experiment_name=diverge", *TINY, "-m"], workdir)
    assert r.returncode == 1, r.stdout[-2000:] + r.stderr[-2000:]
    assert "cell(s) failed" in r.stderr
    cells = _cells(workdir, "diverge")
    assert {x.info.status for x in cells} == {"FAILED"}
    assert all("training loss became" in x.data.tags.get("symsweep.error", "") for x in cells)
    table = read_table(workdir / "outputs/diverge/table.csv")
    assert {row["verdict"] for row in table.values()} == {"failed"}
    assert "✗" in (workdir / "outputs/diverge/table.md").read_text()


def test_the_same_seed_gives_identical_accuracies_in_a_fresh_rerun(tmp_path):
    """Two fresh runs of one sweep (two parallel jobs each) agree on every number of every cell."""
    accs, metrics = [], []
    for d in ("first", "second"):
        (tmp_path / d).mkdir()
        r = run_cli(["-m", "symsweep", "+experiment=quick", "transform=identity,c3", *TINY, "-m"], tmp_path / d)
        assert r.returncode == 0, r.stderr[-2000:]
        table = read_table(tmp_path / d / "outputs/quick/table.csv")
        accs.append({k: (row["accuracy"], row["ci_low"], row["p_value"]) for k, row in table.items()})
        metrics.append({c.data.tags["symsweep.transform"]: c.data.metrics for c in _cells(tmp_path / d, "quick")})
        assert (tmp_path / d / "data").exists()
    assert accs[0] == accs[1]
    assert metrics[0] == metrics[1] and set(metrics[0]) == {"identity", "c3"}  # losses, curves' ends, controls
