"""What the MLflow UI shows, read back through the MLflow client from one real sweep.

The sweep logs to a real ``mlflow server`` on 127.0.0.1 behind MLflow's basic-auth app, with the
credentials in MLflow's own environment variables, so the same run also proves that a shared
server can keep out whoever has no account.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from urllib.parse import urlparse

import pytest
from mlflow.exceptions import MlflowException
from mlflow.tracking import MlflowClient

from symsweep.verdicts.rule import VERDICT_CODES
from tests.helpers.cli import ONE_SPLIT, read_table, run_cli
from tests.helpers.mlflow_server import ADMIN, PASSWORD, mlflow_server

pytestmark = pytest.mark.slow

TINY = ["transform=identity,c4", "data.n_traj=200", "discriminator.max_steps=6", *ONE_SPLIT]
CREDENTIALS = {"MLFLOW_TRACKING_USERNAME": ADMIN, "MLFLOW_TRACKING_PASSWORD": PASSWORD}


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """(server URL, working directory) after one tiny quick sweep logged to the server."""
    root = tmp_path_factory.mktemp("server")
    work = root / "work"
    work.mkdir()
    with mlflow_server(root, auth=True) as url:
        r = run_cli(["-m", "symsweep", "+experiment=quick", f"mlflow.tracking_uri={url}", *TINY, "-m"], work,
                    env=CREDENTIALS)
        assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
        yield url, work, root


@pytest.fixture(scope="module")
def client(served, request):
    old = {k: os.environ.get(k) for k in CREDENTIALS}
    os.environ.update(CREDENTIALS)
    request.addfinalizer(lambda: [os.environ.pop(k, None) if v is None else os.environ.__setitem__(k, v)
                                  for k, v in old.items()])
    return MlflowClient(served[0])


@pytest.fixture(scope="module")
def runs(client):
    exp = client.get_experiment_by_name("quick")
    everything = client.search_runs([exp.experiment_id])
    parents = [r for r in everything if r.data.tags.get("symsweep.role") == "sweep"]
    cells = [r for r in everything if r.data.tags.get("symsweep.role") == "cell"]
    assert len(parents) == 1 and len(cells) == 2
    return exp, parents[0], cells


def test_an_unauthenticated_client_is_refused(served, monkeypatch):
    url, work, root = served
    for k in CREDENTIALS:
        monkeypatch.delenv(k, raising=False)
    with pytest.raises(MlflowException, match="401|[Uu]nauthori[sz]ed|credentials"):
        MlflowClient(url).search_experiments()
    # and a sweep without credentials fails, instead of logging anywhere else
    r = run_cli(["-m", "symsweep", "+experiment=quick", f"mlflow.tracking_uri={url}", "experiment_name=intruder",
                 *TINY, "-m"], work)
    assert r.returncode != 0
    assert not (work / "mlflow.db").exists()  # nothing went to a local store either


def test_artifacts_went_through_the_server(served):
    _, work, root = served
    assert not (work / "mlflow.db").exists()
    assert list((root / "server-artifacts").rglob("learning_curve.png"))
    assert {t for (_, _, t) in read_table(work / "outputs/quick/table.csv")} == {"identity", "c4"}


def test_the_experiment_is_tagged_for_and_links_to_the_model_training_view(runs):
    exp, _, _ = runs
    assert exp.tags["mlflow.experimentKind"] == "custom_model_development"
    note = exp.tags["mlflow.note.content"]
    assert "python -m symsweep +experiment=quick -m" in note
    # MLflow 3.18 picks the view per browser, so the description links to the model-training one.
    assert f"#/experiments/{exp.experiment_id}?workflowType=machine_learning" in note


def test_cell_names_lead_with_the_transform_and_the_verdict_is_a_metric(runs):
    _, _, cells = runs
    assert {c.info.run_name for c in cells} == {"identity · billiard/random · s0", "c4 · billiard/random · s0"}
    for c in cells:
        m, tags = c.data.metrics, c.data.tags
        assert m["verdict_code"] == VERDICT_CODES[tags["symsweep.verdict"]]
        assert m["distance_from_chance"] == pytest.approx(abs(m["test_accuracy"] - 0.5))
        assert tags["mlflow.user"] and tags["mlflow.source.name"]


def test_every_setting_that_decides_a_cell_is_a_flat_param(runs):
    _, _, cells = runs
    p = cells[0].data.params
    assert p["data.n_traj"] == "200" and p["discriminator.max_steps"] == "6"
    assert p["env.sim.horizon"] == "64" and p["policy.agent.std"] == "2.0"
    assert p["control.matching"] == "auto" and p["verdict.margin"] == "0.05"
    assert p["data.splits.test"] == "0.4" and p["env.schema.fields.pos.kind"] == "point"
    assert "labelled_hash" not in p  # opaque hashes are tags (and dataset digests), not params


def test_cells_log_their_files_as_dataset_inputs(runs):
    _, _, cells = runs
    for c in cells:
        inputs = {i.tags[0].value: i.dataset for i in c.inputs.dataset_inputs}
        assert set(inputs) == {"rollout", "labelled"}
        assert inputs["rollout"].digest == c.data.tags["symsweep.data_hash"]
        assert inputs["labelled"].digest == c.data.tags["symsweep.labelled_hash"]
        for ds in inputs.values():
            path = Path(urlparse(json.loads(ds.source)["uri"]).path)
            assert path.is_file() and path.suffix == ".parquet" and ds.name == path.name


def test_the_parent_run_carries_the_sweep(client, runs):
    _, parent, cells = runs
    m = parent.data.metrics
    assert m["n_cells"] == 2 and m["n_failed"] == 0 and m["wall_time_s"] > 0
    verdicts = [c.data.tags["symsweep.verdict"] for c in cells]
    assert sum(m[f"n_{v}"] for v in VERDICT_CODES) == 2
    assert all(m[f"n_{v}"] == verdicts.count(v) for v in VERDICT_CODES)
    note = parent.data.tags["mlflow.note.content"]
    assert "python -m symsweep +experiment=quick" in note and "| transform | random |" in note
    assert parent.data.params["experiment"] == "quick" and parent.data.params["n_cells"] == "2"
    artifacts = {a.path for a in client.list_artifacts(parent.info.run_id)}
    assert {"table.md", "table.csv", "table.png"} <= artifacts
