"""The search on recorded data (``env=parquet``): the dataset split by trajectory into the
search's part and the certificate's part (symsweep.search.split), so the certificate never
tests a trajectory the search read."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import yaml

from symsweep.search.split import MIN_PART, certificate_config, draw, split_recorded
from symsweep.util.errors import DataError
from tests.helpers.cli import ONE_SPLIT, read_table, run_cli

PLANE = "{frame: {dim: 2d, axes: [x, y]}, fields: {p: {kind: point, columns: [x, y]}}}"


def _search_config(*overrides: str):
    from hydra import compose, initialize_config_dir

    from symsweep.sweep.grid import config_dir

    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose("search", overrides=list(overrides))


def _points(path: Path, n_traj: int, steps: int = 5) -> None:
    """``n_traj`` trajectories of Gaussian points, under foreign id and time column names."""
    rng = np.random.default_rng(0)
    pq.write_table(pa.table({
        "episode": np.repeat(np.arange(n_traj) * 3 + 7, steps),  # ids that are not 0..n-1
        "time": np.tile(np.arange(steps) * 0.1, n_traj),
        "x": rng.normal(size=n_traj * steps), "y": rng.normal(size=n_traj * steps),
    }), path)


def _recorded(tmp_path: Path, n_traj: int, *overrides: str):
    _points(tmp_path / "points.parquet", n_traj)
    return _search_config("env=parquet", "policy=recorded", f"env.path={tmp_path / 'points.parquet'}",
                          f"env.schema={PLANE}", "env.traj_id_column=episode", "env.t_column=time",
                          f"paths.data={tmp_path / 'data'}", *overrides)


def _ids(path: Path) -> set[int]:
    return set(pq.read_table(path, columns=["traj_id"]).column("traj_id").to_numpy().tolist())


def test_the_split_is_disjoint_complete_and_seeded(tmp_path):
    for n, f in ((500, 0.4), (101, 0.3)):
        a = draw(n, f, seed=0)
        assert a.sum() == round(f * n) and np.array_equal(a, draw(n, f, seed=0))
        assert not np.array_equal(a, draw(n, f, seed=1))
    cfg = _recorded(tmp_path, 300)
    split = split_recorded(cfg)
    search, cert = _ids(split.search), _ids(split.certificate)
    assert not search & cert and len(search | cert) == 300 and len(search) == 120
    assert split.search.parent == tmp_path / "data" / "search" / "split" / split.key
    before = {p: p.stat().st_mtime_ns for p in (split.search, split.certificate)}
    again = split_recorded(cfg)  # a rerun reuses the files, named by dataset, seed and fraction
    assert again == split and before == {p: p.stat().st_mtime_ns for p in (split.search, split.certificate)}
    other = split_recorded(_recorded(tmp_path, 300, "seed=1"))
    assert other.key != split.key and _ids(other.search) != search
    assert split_recorded(_recorded(tmp_path, 300, "search.parquet_fraction=0.5")).key != split.key
    assert not list(split.search.parent.glob(".*.tmp"))
    # The cells read the certificate part, in symsweep's own layout.
    cell = certificate_config(cfg)
    assert cell.env.path == str(split.certificate) and (cell.env.traj_id_column, cell.env.t_column) == ("traj_id", "t")
    assert cfg.env.path == str(tmp_path / "points.parquet")  # the search's config is left as it was


def test_too_few_trajectories_for_two_parts(tmp_path):
    cfg = _recorded(tmp_path, 40)
    with pytest.raises(DataError, match=r"env.path .*points.parquet.* has 40 trajectories: "
                                        r"search.parquet_fraction=0.4 leaves 16 for the search and 24") as e:
        split_recorded(cfg)
    assert f"at least {MIN_PART}" in str(e.value) and "Record more trajectories" in str(e.value)


def _billiard_dataset(workdir: Path, n_traj: int) -> tuple[Path, Path]:
    """A billiard rollout (symsweep's own simulator) as a recorded Parquet file and its schema."""
    from symsweep.stages.rollout import ensure_trajectories
    from symsweep.sweep.systems import resolve_source
    from symsweep.util.containers import plain
    from tests.helpers.config import compose_config

    cfg = compose_config("env=billiard", "policy=random", f"data.n_traj={n_traj}", "data.rollout_workers=1",
                         f"paths.data={workdir / 'sim'}", "env.sim.horizon=32")
    data, schema = workdir / "billiard.parquet", workdir / "schema.yaml"
    shutil.copyfile(ensure_trajectories(resolve_source(cfg)), data)
    schema.write_text(yaml.safe_dump({"schema": plain(cfg.env.schema)}))
    return data, schema


@pytest.mark.slow
def test_search_on_a_recorded_billiard_certifies_on_the_other_part(workdir):
    from mlflow.tracking import MlflowClient

    data, schema = _billiard_dataset(workdir, 500)
    r = run_cli(["-m", "symsweep.search", "env=parquet", "policy=recorded", f"env.path={data}",
                 f"env.schema={schema}", "experiment_name=search_recorded", "search.families=[rot]",
                 "search.grid_deg={rot:10}", "search.n_perm=50", "discriminator.max_steps=9",
                 "sensitivity.enabled=false", "control.initial_state=false", "trees.max_iter=20", *ONE_SPLIT],
                workdir)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    (where,) = (workdir / "data" / "search" / "split").iterdir()
    search, cert = _ids(where / "search.parquet"), _ids(where / "certificate.parquet")
    assert len(search) == 200 and len(cert) == 300 and not search & cert
    client = MlflowClient(tracking_uri=f"sqlite:///{workdir / 'mlflow.db'}")
    (parent,) = [p for e in client.search_experiments() for p in client.search_runs(
        [e.experiment_id], filter_string="tags.`symsweep.role` = 'sweep'")]
    children = client.search_runs([parent.info.experiment_id],
                                  filter_string=f"tags.`mlflow.parentRunId` = '{parent.info.run_id}'")
    assert "identity" in {c.data.params["transform"] for c in children} and len(children) >= 2
    assert {workdir / c.data.params["env.path"] for c in children} == {where / "certificate.parquet"}
    assert parent.data.params["search.parquet_fraction"] == "0.4"
    table = read_table(workdir / "outputs" / "search_recorded" / "table.csv")
    assert {row["n_traj"] for row in table.values()} == {"300"}  # the certificate part, whole


def test_a_minari_dataset_is_split_the_same_way(tmp_path, monkeypatch):
    """env=minari: the imported episodes are split alike, and the cells read the certificate
    part as a Parquet dataset (observational: a part has no simulator to re-run)."""
    pytest.importorskip("minari")
    from symsweep.data.record_minari import record
    from symsweep.search.certify import cell_config
    from symsweep.search.run import search_data
    from symsweep.stages.spec import DatasetSpec
    from symsweep.sweep.systems import resolve_cell
    from symsweep.util.errors import ConfigError

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    record("tests/mcc-v0", "MountainCarContinuous-v0", 60, 10, seed=3)
    cfg = _search_config("env=minari_mountain_car", "policy=recorded", "env.dataset_id=tests/mcc-v0",
                         f"paths.data={tmp_path / 'data'}")
    split = split_recorded(cfg)
    trajs, _ = search_data(cfg)
    assert trajs.n_traj == 24 and set(trajs.ids.tolist()) == _ids(split.search)
    assert not _ids(split.search) & _ids(split.certificate) and len(_ids(split.certificate)) == 36
    cell = resolve_cell(cell_config(certificate_config(cfg), "reflect_x"))
    assert isinstance(cell.source, DatasetSpec) and cell.source.files == (split.certificate,)
    assert cell.env_name == "tests/mcc-v0"
    with pytest.raises(ConfigError, match="test=replay cannot run there"):
        split_recorded(_search_config("env=minari_mountain_car", "policy=recorded", "env.dataset_id=tests/mcc-v0",
                                      f"paths.data={tmp_path / 'data'}", "test=replay"))


def test_a_recorded_search_is_keyed_without_the_rollout_size_it_does_not_use():
    """On a recorded dataset the search reads its split part, whatever search.n_traj says, so a
    changed n_traj must not redo it; on a simulator n_traj is the search's own rollout size."""
    from omegaconf import OmegaConf

    from symsweep.search.run import search_settings

    small, large = (OmegaConf.create({"n_traj": n, "parquet_fraction": 0.4, "certify": True, "tilts": []})
                    for n in (400, 4000))
    assert search_settings(small, recorded=True) == search_settings(large, recorded=True)
    assert "certify" not in search_settings(small, recorded=True)
    assert search_settings(small, recorded=False) != search_settings(large, recorded=False)
