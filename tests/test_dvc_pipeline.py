"""`dvc repro` runs the real four-stage pipeline on a fresh copy of the project."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers.cli import ROOT, read_table

pytestmark = pytest.mark.slow

DVC = shutil.which("dvc", path=str(Path(sys.executable).parent)) or shutil.which("dvc")


def _copy_project(dest: Path) -> None:
    files = subprocess.run(
        ["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split()
    for f in files:
        src = ROOT / f
        if src.is_file():
            (dest / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / f)


@pytest.mark.skipif(DVC is None, reason="dvc is not installed: pip install -e '.[dvc]'")
def test_dvc_repro_quick(tmp_path):
    _copy_project(tmp_path)
    (tmp_path / "params.yaml").write_text(
        'experiment: quick\noverrides: "data.n_traj=200 transform=identity,c4 discriminator.max_steps=9 data.folds=1 data.max_traj=null"\npolicies: []\n'
    )
    # dvc.yaml's stages call `python`, as a user's activated environment would: put this
    # interpreter's environment first on PATH, since CI does not activate it.
    env = {**os.environ, "CI": "true", "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    env.pop("MLFLOW_TRACKING_URI", None)
    run = lambda *a: subprocess.run(a, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)  # noqa: E731
    for cmd in (["git", "init", "-q"], ["git", "add", "-A"],
                ["git", "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "fresh clone"]):
        assert run(*cmd).returncode == 0
    r = run(DVC, "repro")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    for stage in ("rollout", "transform", "discriminate", "report"):
        assert f"Running stage '{stage}'" in r.stdout
    table = read_table(tmp_path / "outputs/quick/table.csv")
    assert set(table) == {("billiard", "random", "identity"), ("billiard", "random", "c4")}
    assert list((tmp_path / "data/rollouts").rglob("*.parquet"))
    assert (tmp_path / "dvc.lock").exists()
    again = run(DVC, "repro")
    assert again.returncode == 0
    assert "didn't change" in again.stdout or "up to date" in again.stdout, again.stdout
    shown = run(DVC, "exp", "show", "--no-pager", "--md")
    assert shown.returncode == 0, shown.stderr[-2000:]
    assert "workspace" in shown.stdout and "experiment" in shown.stdout  # params.yaml's columns
