"""Beyond one process: Hydra's submitit launcher, and a shared `mlflow server` with a SQL backend."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from mlflow.tracking import MlflowClient

from symsweep.sweep import config_dir
from tests.helpers.cli import read_table, run_cli

TINY = ["transform=identity,c4", "data.n_traj=200", "discriminator.max_epochs=2"]


def test_slurm_launcher_config_composes_to_hydras_submitit_slurm_launcher():
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose("config", overrides=["+experiment=uav_wind", "hydra/launcher=slurm",
                                           "hydra.launcher.partition=cpu"], return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_ == "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"
    assert launcher.partition == "cpu" and launcher.cpus_per_task == 2 and launcher.array_parallelism == 64


@pytest.mark.slow
def test_sweep_through_submitit_local_runs_each_cell_as_a_submitit_job(workdir):
    r = run_cli(["-m", "symsweep", "+experiment=quick", "hydra/launcher=submitit_local", *TINY, "-m"], workdir)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    table = read_table(workdir / "outputs/quick/table.csv")
    assert {t for (_, _, t) in table} == {"identity", "c4"}
    # submitit kept each job's pickled call and logs: the cells really went through it.
    jobs = list(workdir.glob("multirun/quick/*/.submitit/*/*_result.pkl"))
    assert len(jobs) == 2, sorted(p.name for p in workdir.rglob("*"))[:50]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def mlflow_server(tmp_path):
    port = _free_port()
    mlflow = Path(sys.executable).with_name("mlflow")
    cmd = [str(mlflow) if mlflow.exists() else "mlflow", "server", "--host", "127.0.0.1", "--port", str(port),
           "--backend-store-uri", f"sqlite:///{tmp_path / 'server.db'}",
           "--artifacts-destination", str(tmp_path / "server-artifacts"), "--workers", "1"]
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True, env={**os.environ, "MLFLOW_TRACKING_URI": ""})
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.time() + 120
        while time.time() < deadline:
            try:
                with urllib.request.urlopen(f"{url}/health", timeout=2) as resp:
                    if resp.status == 200:
                        break
            except OSError:
                time.sleep(0.5)
        else:
            pytest.fail("mlflow server did not come up")
        yield url, tmp_path
    finally:
        os.killpg(proc.pid, 15)
        proc.wait(timeout=30)


@pytest.mark.slow
def test_sweep_logs_to_a_real_mlflow_server(mlflow_server):
    url, tmp_path = mlflow_server
    work = tmp_path / "work"
    work.mkdir()
    r = run_cli(["-m", "symsweep", "+experiment=quick", f"mlflow.tracking_uri={url}", *TINY, "-m"], work)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert not (work / "mlflow.db").exists()  # nothing went to a local store
    client = MlflowClient(url)
    exp = client.get_experiment_by_name("quick")
    runs = client.search_runs([exp.experiment_id])
    cells = [x for x in runs if x.data.tags.get("symsweep.role") == "cell"]
    assert {x.data.tags["symsweep.transform"] for x in cells} == {"identity", "c4"}
    assert all(x.info.status == "FINISHED" and "test_accuracy" in x.data.metrics for x in cells)
    # Artifacts went through the server to its own destination.
    assert list((tmp_path / "server-artifacts").rglob("learning_curve.png"))
    # The report and compare read from the server as well.
    r = run_cli(["-m", "symsweep.report", "quick", "--tracking-uri", url], work)
    assert r.returncode == 0 and (work / "outputs/quick/table.csv").exists()
