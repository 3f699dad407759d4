"""Bring your own system: a gymnasium env by ID, a foreign Parquet dataset, an SB3 policy file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import yaml

from symsweep.util.seeding import file_hash
from tests.helpers.cli import ONE_SPLIT, read_table, run_cli

pytestmark = pytest.mark.slow

TINY = ["data.n_traj=300", "discriminator.max_steps=9", *ONE_SPLIT]


def test_gymnasium_env_by_id_end_to_end(workdir):
    # In-process (the basic launcher): the experiment's joblib launcher is tested by test_sweep_verdicts.py.
    r = run_cli(["-m", "symsweep", "+experiment=mountain_car", "transform=identity,reflect_x,translate_x", *TINY,
                 "hydra/launcher=basic", "-m"], workdir)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    table = read_table(workdir / "outputs/mountain_car/table.csv")
    assert {t for (_, _, t) in table} >= {"identity", "reflect_x", "translate_x"}
    assert all(row["env"] == "mountain_car" for row in table.values())
    assert all(row["verdict"] != "failed" for row in table.values())


def _foreign_dataset(path: Path, n: int = 400, T: int = 30, cossin_scale: float = 1.0) -> None:
    """A 2d random walk with a heading, written with plain pyarrow under foreign column names."""
    rng = np.random.default_rng(1)
    steps = rng.normal(scale=0.1, size=(n, T, 2))
    pos = np.cumsum(steps, axis=1)
    heading = np.arctan2(steps[..., 1], steps[..., 0])
    table = pa.table({
        "episode": np.repeat(np.arange(n), T),
        "time": np.tile(np.arange(T) * 0.1, n),
        "px": pos[..., 0].ravel(), "py": pos[..., 1].ravel(),
        "hc": cossin_scale * np.cos(heading).ravel(), "hs": cossin_scale * np.sin(heading).ravel(),
        "battery": np.linspace(1, 0, T)[None].repeat(n, 0).ravel(),
    })
    pq.write_table(table, path)


SCHEMA = {
    "frame": {"dim": "2d", "axes": ["x", "y"]},
    "fields": {
        "pos": {"kind": "point", "columns": ["px", "py"]},
        "heading": {"kind": "angle", "columns": ["hc", "hs"]},
        "battery": {"kind": "scalar", "columns": ["battery"]},
    },
}


def _parquet_args(workdir: Path, schema: dict, data: str = "walk.parquet") -> list[str]:
    (workdir / "schema.yaml").write_text(yaml.safe_dump({"schema": schema}))
    return ["-m", "symsweep", "env=parquet", "policy=recorded", f"env.path={workdir / data}",
            f"env.schema={workdir / 'schema.yaml'}", "env.traj_id_column=episode", "env.t_column=time",
            "experiment_name=foreign"]


def test_foreign_parquet_dataset_end_to_end(workdir):
    _foreign_dataset(workdir / "walk.parquet")
    r = run_cli([*_parquet_args(workdir, SCHEMA), "transform=identity,c4,reflect_y", *TINY, "-m"], workdir)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    table = read_table(workdir / "outputs/foreign/table.csv")
    assert {t for (_, _, t) in table} == {"identity", "c4", "reflect_y"}
    assert all(row["policy"] == "recorded" and int(row["n_test"]) > 0 for row in table.values())


def test_sb3_policy_file(workdir):
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", "MountainCarContinuous-v0", n_steps=64, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=64)
    model.save(workdir / "car_ppo.zip")
    args = ["-m", "symsweep", "env=mountain_car", "policy=sb3", f"policy.agent.path={workdir / 'car_ppo.zip'}",
            "transform=identity", "data.n_traj=60", "discriminator.max_steps=6", "experiment_name=sb3", *ONE_SPLIT]
    r = run_cli(args, workdir)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "mountain_car/sb3/identity/seed0" in r.stdout
    # The file is a pickle: the run says which one it unpickled, by content hash.
    assert f"(sha256 {file_hash(workdir / 'car_ppo.zip')}): a pickle" in r.stdout + r.stderr
    (rollout,) = (workdir / "data/rollouts/mountain_car/sb3").glob("*.parquet")
    # Retraining (a changed file) gives new rollouts, not the cached ones.
    model.learn(total_timesteps=64)
    model.save(workdir / "car_ppo.zip")
    r = run_cli(args, workdir)
    assert r.returncode == 0, r.stderr[-2000:]
    assert len(list((workdir / "data/rollouts/mountain_car/sb3").glob("*.parquet"))) == 2


def _expect_error(r, *needles):
    out = r.stdout + r.stderr
    assert r.returncode == 2, out[-2000:]
    for n in needles:
        assert n in out, (n, out[-2000:])
    assert "Traceback" not in out


def test_obs_index_out_of_range(workdir):
    r = run_cli(["-m", "symsweep", "env=mountain_car", "env.schema.fields.position.obs=[5]", *TINY[:2]], workdir)
    _expect_error(r, "'position'", "obs index 5", "out of range", "2 entries")


def test_point_with_wrong_dimension(workdir):
    _foreign_dataset(workdir / "walk.parquet")
    bad = {**SCHEMA, "fields": {**SCHEMA["fields"], "pos": {"kind": "point", "columns": ["px"]}}}
    r = run_cli([*_parquet_args(workdir, bad), *TINY[:2]], workdir)
    _expect_error(r, "pos", "needs 2 columns, got 1")


def test_angle_pair_not_unit_norm(workdir):
    _foreign_dataset(workdir / "walk.parquet", cossin_scale=1.5)
    r = run_cli([*_parquet_args(workdir, SCHEMA), *TINY[:2]], workdir)
    _expect_error(r, "'heading'", "not 1", "walk.parquet")


def test_unknown_kind(workdir):
    _foreign_dataset(workdir / "walk.parquet")
    bad = {**SCHEMA, "fields": {**SCHEMA["fields"], "battery": {"kind": "pseudoscalar", "columns": ["battery"]}}}
    r = run_cli([*_parquet_args(workdir, bad), *TINY[:2]], workdir)
    _expect_error(r, "battery", "'pseudoscalar'", "known kinds")


def test_unregistered_env_id(workdir):
    r = run_cli(["-m", "symsweep", "env=mountain_car", "env.id=NoSuchEnv-v0", *TINY[:2]], workdir)
    out = r.stdout + r.stderr
    assert r.returncode == 2, out[-2000:]
    assert "NoSuchEnv-v0" in out and "not registered" in out


def test_schema_help_prints_a_skeleton(workdir):
    r = run_cli(["-m", "symsweep.schema", "MountainCarContinuous-v0"], workdir)
    assert r.returncode == 0, r.stderr
    assert "obs_1: [-0.07, 0.07]" in r.stdout
    spec = yaml.safe_load(r.stdout)
    from symsweep.schema.parse import parse_schema

    assert [f.columns for f in parse_schema(spec["schema"]).fields] == [("obs_0",), ("obs_1",), ("action_0",)]
    missing = run_cli(["-m", "symsweep.schema", "NoSuchEnv-v0"], workdir)
    assert missing.returncode == 2 and "not registered" in missing.stderr


def test_discrete_env_with_variable_lengths(workdir):
    """CartPole: discrete actions permuted under reflection, episodes of different lengths."""
    r = run_cli(["-m", "symsweep", "env=cartpole", "transform=identity,reflect_x", "experiment_name=cartpole",
                 *TINY, "-m"], workdir)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    table = read_table(workdir / "outputs/cartpole/table.csv")
    assert {t for (_, _, t) in table} == {"identity", "reflect_x"}
    from symsweep.data.store import read_trajectories

    (rollout,) = (workdir / "data/rollouts/cartpole/random").glob("*.parquet")
    trajs = read_trajectories(rollout, ["obs_0", "action_0"])
    assert len(set(trajs.lengths.tolist())) > 1
    assert set(np.unique(trajs.columns["action_0"])) == {0.0, 1.0}


def test_missing_env_package_is_named():
    from symsweep.envs.gymnasium_sim import GymnasiumSim
    from symsweep.util.errors import SchemaError

    with pytest.raises(SchemaError, match=r"needs the Python package 'no_such_envs_pkg': pip install no_such_envs_pkg"):
        GymnasiumSim(id="no_such_envs_pkg/Thing-v0", imports=["no_such_envs_pkg"])
    with pytest.raises(SchemaError, match=r"not registered.*env.imports"):
        GymnasiumSim(id="no_such_envs_pkg/Thing-v0")
