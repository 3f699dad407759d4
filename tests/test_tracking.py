"""The MLflow layer on a real sqlite store: batching past MLflow's request limits, flat params."""

from __future__ import annotations

from mlflow.exceptions import MlflowException

from symsweep.tracking.runs import Tracker, display_name
from symsweep.util.containers import flatten
from symsweep.verdicts.rule import VERDICT_CODES


def test_flatten_keeps_every_leaf_under_a_dotted_key():
    tree = {"sim": {"horizon": 64, "altitude": [20, 200]}, "name": "uav", "init_support": [{"field": "pos"}]}
    assert flatten(tree, "env") == {"env.sim.horizon": 64, "env.sim.altitude": [20, 200], "env.name": "uav",
                                    "env.init_support": [{"field": "pos"}]}
    assert flatten(3, "seed") == {"seed": 3}


def test_a_run_takes_more_params_metrics_and_tags_than_one_request_allows(tmp_path):
    tracker = Tracker(f"sqlite:///{tmp_path / 'mlflow.db'}")
    exp = tracker.ensure_experiment("limits", tmp_path / "artifacts")
    params = {f"env.p{i}": i for i in range(250)}  # MLflow takes 100 params per log_batch
    metrics = {f"m{i}": float(i) for i in range(1200)}  # and 1000 metrics
    tags = {f"t{i}": str(i) for i in range(150)}  # and 100 tags
    with tracker.cell_run(exp, None, display_name("billiard", "random", "c2", 0), {}) as run:
        run.log(params=params, metrics=metrics, tags=tags)
    (got,) = tracker.client.search_runs([exp])
    assert {k: v for k, v in got.data.params.items()} == {k: str(v) for k, v in params.items()}
    assert len(got.data.metrics) == 1200 and all(got.data.tags[k] == v for k, v in tags.items())
    assert got.info.run_name == "c2 · billiard/random · s0"


def test_a_failed_cell_carries_the_failed_verdict_code(tmp_path):
    tracker = Tracker(f"sqlite:///{tmp_path / 'mlflow.db'}")
    exp = tracker.ensure_experiment("fails", tmp_path / "artifacts")
    try:
        with tracker.cell_run(exp, None, "boom", {}):
            raise RuntimeError("diverged")
    except RuntimeError:
        pass
    (got,) = tracker.client.search_runs([exp])
    assert got.info.status == "FAILED" and got.data.tags["symsweep.verdict"] == "failed"
    assert got.data.metrics["verdict_code"] == VERDICT_CODES["failed"]
    assert "diverged" in got.data.tags["symsweep.error"]


def test_verdict_codes_order_by_the_difference_shown():
    assert sorted(VERDICT_CODES, key=VERDICT_CODES.get) == ["symmetric", "underpowered", "inconclusive",
                                                            "confounded", "asymmetric", "failed"]
    # Codes recorded before "underpowered" existed keep their values.
    assert [VERDICT_CODES[v] for v in ("symmetric", "inconclusive", "confounded", "asymmetric", "failed")] == [0, 1, 2, 3, 4]


def test_a_dataset_logged_by_two_jobs_at_once_is_retried_not_failed(tmp_path, monkeypatch):
    """MLflow's get-or-create of a dataset is not atomic: when two jobs log the same rollout file
    at once, the loser's insert hits the unique index. The retry then finds the row and links it."""
    tracker = Tracker(f"sqlite:///{tmp_path / 'mlflow.db'}")
    exp = tracker.ensure_experiment("race", tmp_path / "artifacts")
    data = tmp_path / "seed0-abc.parquet"
    data.write_bytes(b"PAR1")
    with tracker.cell_run(exp, None, "winner", {}) as run:
        run.log_datasets({"rollout": (data, "abc", {})})
    real, calls = tracker.client.log_inputs, []

    def lose_the_race_once(*args, **kwargs):
        calls.append(1)
        if len(calls) == 1:
            raise MlflowException("(sqlite3.IntegrityError) UNIQUE constraint failed: datasets.experiment_id, "
                                  "datasets.name, datasets.digest")
        return real(*args, **kwargs)

    monkeypatch.setattr(tracker.client, "log_inputs", lose_the_race_once)
    with tracker.cell_run(exp, None, "loser", {}) as run:
        run.log_datasets({"rollout": (data, "abc", {})})
    assert len(calls) == 2
    runs = {r.info.run_name: r for r in tracker.client.search_runs([exp])}
    assert runs["loser"].info.status == "FINISHED"
    assert [i.dataset.digest for i in runs["loser"].inputs.dataset_inputs] == ["abc"]
