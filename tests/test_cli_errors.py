"""Bad input through the real command line: a clear message, a non-zero exit, nothing half-written."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import torch
from mlflow.tracking import MlflowClient

from tests.helpers.cli import ONE_SPLIT, ROOT, read_table, run_cli

pytestmark = pytest.mark.slow

TINY = ["data.n_traj=60", "discriminator.max_steps=6", "experiment_name=tiny", *ONE_SPLIT]


@pytest.fixture(scope="module")
def seeded(tmp_path_factory) -> Path:
    """A directory holding one finished tiny cell, hence a cached rollout file."""
    d = tmp_path_factory.mktemp("seeded")
    r = run_cli(["-m", "symsweep", "transform=identity", *TINY], d)
    assert r.returncode == 0, r.stderr[-3000:]
    return d


@pytest.fixture
def work(seeded, tmp_path) -> Path:
    d = tmp_path / "w"
    shutil.copytree(seeded, d)
    return d


def rollout_file(d: Path) -> Path:
    (path,) = (d / "data/rollouts/billiard/random").glob("*.parquet")
    return path


def labelled_files(d: Path, transform: str) -> list[Path]:
    return list((d / "data/labelled/billiard/random" / transform).glob("*.parquet"))


def assert_clean_failure(r, d: Path, *needles: str) -> None:
    out = r.stdout + r.stderr
    assert r.returncode != 0, out[-2000:]
    for n in needles:
        assert n in out, (n, out[-2000:])
    assert "Traceback" not in out, out[-3000:]
    assert not list(d.rglob("*.tmp")), "a temporary file was left behind"


def test_unknown_transform_token(tmp_path):
    r = run_cli(["-m", "symsweep", "transform=custom", "transform.spec=c4+foo", *TINY], tmp_path)
    assert_clean_failure(r, tmp_path, "unknown transform 'foo'")
    assert not (tmp_path / "data").exists(), "work was done before the transform was checked"
    assert not (tmp_path / "mlflow.db").exists(), "a tracking store was made for a cell that cannot run"


def test_unknown_transform_config(tmp_path):
    r = run_cli(["-m", "symsweep", "transform=c5", *TINY], tmp_path)
    assert r.returncode != 0
    assert "transform" in r.stderr and "c5" in r.stderr


def test_unknown_transform_config_in_a_multirun_stops_before_any_cell(tmp_path):
    # Hydra turns a callback's exception into a warning; the sweep must still stop, non-zero.
    r = run_cli(["-m", "symsweep", "transform=identity,c5", *TINY, "-m"], tmp_path)
    assert r.returncode == 2, r.stdout[-2000:] + r.stderr[-2000:]
    assert "transform/c5" in r.stderr and "cannot start" in r.stderr
    assert not (tmp_path / "data").exists() and not (tmp_path / "mlflow.db").exists()


def test_any_cn_from_config(tmp_path):
    r = run_cli(["-m", "symsweep", "transform=cn", "transform.n=5", *TINY], tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "billiard/random/c5/seed0" in r.stdout


def test_rotation_about_x_in_2d(tmp_path):
    r = run_cli(["-m", "symsweep", "transform=rotate_x", *TINY], tmp_path)
    assert_clean_failure(r, tmp_path, "2d frame", "rotate_x")
    assert not (tmp_path / "data").exists() and not (tmp_path / "mlflow.db").exists()


def test_bad_cell_fails_the_sweep_before_any_work(tmp_path):
    r = run_cli(["-m", "symsweep", "transform=identity,c4,rotate_x", *TINY, "-m"], tmp_path)
    assert r.returncode != 0
    assert "rotate_x" in r.stderr and "2d frame" in r.stderr
    assert not (tmp_path / "data").exists() and not (tmp_path / "mlflow.db").exists()


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a machine without a GPU")
def test_cuda_without_a_gpu_stops_before_any_work_naming_the_field(tmp_path):
    r = run_cli(["-m", "symsweep", "transform=c4", "discriminator.device=cuda", *TINY], tmp_path)
    assert_clean_failure(r, tmp_path, "discriminator.device=cuda", "no GPU")
    assert r.returncode == 2 and not (tmp_path / "data").exists() and not (tmp_path / "mlflow.db").exists()
    r = run_cli(["-m", "symsweep", "transform=identity,c4", "discriminator.device=cuda", *TINY, "-m"], tmp_path)
    assert r.returncode == 2, r.stdout[-2000:] + r.stderr[-2000:]
    assert "discriminator.device=cuda" in r.stderr and not (tmp_path / "data").exists()


def test_sweep_without_identity_control_is_refused(tmp_path):
    r = run_cli(["-m", "symsweep", "transform=c2,c4", *TINY, "-m"], tmp_path)
    assert r.returncode != 0
    assert "identity control" in r.stderr


def _rerun_c2(d: Path):
    return run_cli(["-m", "symsweep", "transform=c2", *TINY], d)


def test_corrupt_parquet(work):
    path = rollout_file(work)
    path.write_bytes(b"PAR1 this is not parquet at all")
    r = _rerun_c2(work)
    assert_clean_failure(r, work, str(path.relative_to(work)), "not a readable Parquet file")
    assert labelled_files(work, "c2") == []


def _rewrite(path: Path, mutate) -> None:
    table = pq.read_table(path)
    pq.write_table(mutate(table), path)


def test_missing_column(work):
    path = rollout_file(work)
    _rewrite(path, lambda t: t.drop(["vx0"]))
    r = _rerun_c2(work)
    assert_clean_failure(r, work, "missing column(s) vx0", path.name)
    assert labelled_files(work, "c2") == []


def test_nan_value(work):
    path = rollout_file(work)

    def poison(t):
        x = t.column("x0").to_numpy().copy()
        x[7] = np.nan
        return t.set_column(t.schema.get_field_index("x0"), "x0", pa.array(x))

    _rewrite(path, poison)
    r = _rerun_c2(work)
    assert_clean_failure(r, work, "'x0'", "NaN", path.name)
    assert labelled_files(work, "c2") == []


def test_empty_dataset(work):
    path = rollout_file(work)
    _rewrite(path, lambda t: t.slice(0, 0))
    r = _rerun_c2(work)
    assert_clean_failure(r, work, "no rows", path.name)
    assert labelled_files(work, "c2") == []


def test_failed_cell_is_recorded_and_the_others_carry_on(work):
    # Make c4's labelled dataset, then corrupt it: the c4 job fails, identity still runs.
    r = run_cli([str(ROOT / "pipeline/transform.py"), "transform=c4", *TINY], work)
    assert r.returncode == 0, r.stderr[-2000:]
    (bad,) = labelled_files(work, "c4")
    bad.write_bytes(b"garbage")
    r = run_cli(["-m", "symsweep", "transform=identity,c4", "experiment_name=tiny2", *TINY[:2], "-m"], work)
    assert r.returncode != 0
    assert "1 cell(s) failed" in r.stderr
    table = read_table(work / "outputs/tiny2/table.csv")
    assert table[("billiard", "random", "c4")]["verdict"] == "failed"
    assert "not a readable Parquet file" in table[("billiard", "random", "c4")]["error"]
    assert table[("billiard", "random", "identity")]["verdict"] != "failed"
    client = MlflowClient(f"sqlite:///{work}/mlflow.db")
    exp = client.get_experiment_by_name("tiny2")
    runs = client.search_runs([exp.experiment_id])
    status = {x.data.tags.get("symsweep.transform", "sweep"): x.info.status for x in runs}
    assert status == {"identity": "FINISHED", "c4": "FAILED", "sweep": "FAILED"}
