"""An interrupted sweep, rerun, skips the work already done and loses nothing.

The sweep is killed with SIGKILL (no cleanup of any kind) once its first cell has finished;
the rerun must resume the same parent run, train only the missing cells, leave exactly one
FINISHED child per cell, mark the run the kill left behind as KILLED, and leave no temporary
file of a killed writer anywhere under data/ or outputs/.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections import Counter

import pytest
from mlflow.tracking import MlflowClient

from tests.helpers.cli import ONE_SPLIT, run_cli

pytestmark = pytest.mark.slow

ARGS = ["-m", "symsweep", *ONE_SPLIT, "transform=identity,c2,c4,c8", "data.n_traj=400", "discriminator.max_steps=12",
        "experiment_name=killed", "-m"]


def _children(client: MlflowClient) -> list:
    exp = client.get_experiment_by_name("killed")
    if exp is None:
        return []
    return [r for r in client.search_runs([exp.experiment_id]) if r.data.tags.get("symsweep.role") == "cell"]


def test_sigkill_then_rerun_loses_and_duplicates_nothing(workdir):
    env = {**os.environ, "CI": "true"}
    env.pop("MLFLOW_TRACKING_URI", None)
    proc = subprocess.Popen([sys.executable, *ARGS], cwd=workdir, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    client = MlflowClient(f"sqlite:///{workdir}/mlflow.db")
    deadline = time.time() + 300
    try:
        while time.time() < deadline:
            time.sleep(0.5)
            if (workdir / "mlflow.db").exists():
                try:
                    if any(r.info.status == "FINISHED" for r in _children(client)):
                        break
                except Exception:  # the sweep may hold the write lock for a moment
                    continue
        else:
            pytest.fail("the sweep never finished a cell")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    before = _children(client)
    assert 1 <= sum(r.info.status == "FINISHED" for r in before) < 4
    # What a writer killed mid-write leaves, whether or not the kill above caught one: its
    # temporary beside the shared rollout (which the rerun reuses), in this version's form and
    # in the nested form older versions left (<name>.<pid>.tmp.<pid>.tmp), named by the dead pid.
    rollout = next((workdir / "data" / "rollouts").rglob("*.parquet"))
    orphans = [rollout.with_name(f".{rollout.name}.{proc.pid}.tmp"),
               rollout.with_name(f"..{rollout.name}.{proc.pid}.tmp.{proc.pid}.tmp")]
    for orphan in orphans:
        orphan.write_bytes(b"half a file")

    r = run_cli(ARGS, workdir)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "resuming interrupted sweep" in r.stdout + r.stderr
    after = _children(client)
    finished = Counter(x.data.tags["symsweep.transform"] for x in after if x.info.status == "FINISHED")
    assert finished == {"identity": 1, "c2": 1, "c4": 1, "c8": 1}
    assert {x.info.status for x in after} <= {"FINISHED", "KILLED"}
    parents = [x for x in client.search_runs([client.get_experiment_by_name("killed").experiment_id])
               if x.data.tags.get("symsweep.role") == "sweep"]
    assert len(parents) == 1 and parents[0].info.status == "FINISHED"
    assert all(x.data.tags["mlflow.parentRunId"] == parents[0].info.run_id for x in after)
    left = list(workdir.rglob("*.tmp*"))  # find data outputs ... -name "*.tmp*" finds nothing
    assert not left, left
    # The cells finished before the kill were skipped, not retrained.
    assert r.stdout.count("skipped)") == sum(x.info.status == "FINISHED" for x in before)
