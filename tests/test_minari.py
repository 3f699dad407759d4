"""env=minari: reading Minari datasets, their spaces, the errors, keys and the recovered env.

Datasets are written with ``minari.create_dataset_from_buffers`` (no jax) under a tmp
``MINARI_DATASETS_PATH``. The end-to-end runs are in ``test_minari_sweep.py``.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from omegaconf import OmegaConf

from symsweep.data.minari_store import dataset_dir
from symsweep.data.record_minari import record
from symsweep.data.store import read_trajectories
from symsweep.envs.minari_sim import MinariSim
from symsweep.envs.spaces import layout
from symsweep.schema.help import main as schema_main
from symsweep.stages.import_minari import read_minari
from symsweep.stages.rollout import ensure_trajectories
from symsweep.stages.spec import MinariSpec
from symsweep.stages.transform import ensure_labelled, read_labelled
from symsweep.sweep.systems import resolve_cell, resolve_source, validate
from symsweep.util.errors import ConfigError, DataError, SchemaError
from tests.helpers.config import compose_config

minari = pytest.importorskip("minari")
from minari.data_collector import EpisodeBuffer  # noqa: E402 - only once minari is known to be there


@pytest.fixture
def root(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    return tmp_path / "minari"


def _mcc(dataset_id: str, episodes: int = 12, steps: int = 15, **kw):
    return record(dataset_id, "MountainCarContinuous-v0", episodes, steps, seed=3, **kw)


def _write(dataset_id: str, obs_space: gym.Space, obs: list, act_space: gym.Space | None = None) -> None:
    """A dataset without an env spec, of the given per-episode observations (T + 1 each)."""
    act_space = act_space or gym.spaces.Box(-1, 1, (1,), np.float32)
    buffers = [EpisodeBuffer(id=i, observations=o, actions=np.zeros((len(o) - 1, 1), np.float32),
                             rewards=[0.0] * (len(o) - 1), terminations=[False] * (len(o) - 1),
                             truncations=[False] * (len(o) - 2) + [True]) for i, o in enumerate(obs)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        minari.create_dataset_from_buffers(dataset_id, buffers, observation_space=obs_space, action_space=act_space)


def _cfg(*overrides: str):
    return compose_config("env=minari_mountain_car", "policy=recorded", *overrides)


# ---------------------------------------------------------------------- spaces


def test_a_dict_space_is_flattened_by_key_in_the_spaces_own_order():
    space = gym.spaces.Dict({"velocity": gym.spaces.Box(-1, 1, (2,)), "arm": gym.spaces.Dict(
        {"q": gym.spaces.Box(-1, 1, (1,)), "mode": gym.spaces.Discrete(3)}), "goal": gym.spaces.Box(-1, 1, (1,))})
    flat = layout(space)
    # gymnasium sorts a plain dict's keys: arm (mode, q), goal, velocity
    assert flat.labels() == ["arm.mode[0]", "arm.q[0]", "goal[0]", "velocity[0]", "velocity[1]"]
    assert flat.columns("obs") == ("obs_0", "obs_1", "obs_2", "obs_3", "obs_4")
    value = {"velocity": np.array([[5.0, 6.0]]), "goal": np.array([[4.0]]),
             "arm": {"q": np.array([[3.0]]), "mode": np.array([2])}}
    np.testing.assert_array_equal(flat.flatten(value, 1), [[2.0, 3.0, 4.0, 5.0, 6.0]])


@pytest.mark.parametrize("space, words", [
    (gym.spaces.Box(0, 255, (8, 8, 3), np.uint8), "an image"),
    (gym.spaces.Box(0, 255, (16, 16), np.uint8), "an image"),
    (gym.spaces.Text(5), "Box and Discrete"),
    (gym.spaces.Dict({"pixels": gym.spaces.Box(0, 255, (4, 4, 3), np.uint8)}), "pixels is"),
])
def test_spaces_a_schema_cannot_take_are_named(space, words):
    with pytest.raises(SchemaError, match=words):
        layout(space, "Minari dataset 'x/y-v0': observation space")


# ---------------------------------------------------------------------- reading


def test_rows_are_observations_t_with_actions_t_and_the_final_observation_is_dropped(root, tmp_path):
    _mcc("tests/mcc-v0", parquet=tmp_path / "twin.parquet")
    trajs = read_minari("tests/mcc-v0")
    dataset = minari.load_dataset("tests/mcc-v0")
    episodes = list(dataset.iterate_episodes())
    assert trajs.n_traj == len(episodes) == 12
    np.testing.assert_array_equal(trajs.lengths, [len(e) for e in episodes])
    for i, e in enumerate(episodes):
        rows = slice(trajs.offsets[i], trajs.offsets[i + 1])
        np.testing.assert_array_equal(trajs.columns["obs_0"][rows], e.observations[:-1, 0])
        np.testing.assert_array_equal(trajs.columns["obs_1"][rows], e.observations[:-1, 1])
        np.testing.assert_array_equal(trajs.columns["action_0"][rows], e.actions[:, 0])
        np.testing.assert_array_equal(trajs.t[rows], np.arange(len(e)))
    # The same episodes as env=parquet reads them (t_column=null: steps 0, 1, ...).
    twin = read_trajectories(tmp_path / "twin.parquet", ["obs_0", "obs_1", "action_0"], t_column=None)
    np.testing.assert_array_equal(twin.traj_id, trajs.traj_id)
    np.testing.assert_array_equal(twin.t, trajs.t)
    for c in trajs.columns:
        np.testing.assert_array_equal(twin.columns[c], trajs.columns[c])


def test_a_cell_labels_the_same_data_through_minari_and_through_parquet(root, tmp_path):
    """What the discriminators see is the same bytes either way, so the verdicts are too."""
    _mcc("tests/mcc-v0", parquet=tmp_path / "twin.parquet")
    common = ("transform=reflect_x", f"paths.data={tmp_path / 'data'}")
    via_minari = resolve_cell(_cfg("env.dataset_id=tests/mcc-v0", *common))
    schema = {"schema": OmegaConf.to_container(_cfg().env.schema)}
    (tmp_path / "schema.yaml").write_text(yaml.safe_dump(schema))
    via_parquet = resolve_cell(compose_config("env=parquet", "policy=recorded", f"env.path={tmp_path / 'twin.parquet'}",
                                              "env.t_column=null", f"env.schema={tmp_path / 'schema.yaml'}", *common))
    data = []
    for cell in (via_minari, via_parquet):
        source = ensure_trajectories(cell.source)
        data.append(read_labelled(ensure_labelled(cell.labels, source, cell.source.key), cell.labels.schema))
    a, b = data
    np.testing.assert_array_equal(a.label, b.label)
    np.testing.assert_array_equal(a.split, b.split)
    np.testing.assert_array_equal(a.trajs.t, b.trajs.t)
    assert a.trajs.columns.keys() == b.trajs.columns.keys()
    for c in a.trajs.columns:
        np.testing.assert_array_equal(a.trajs.columns[c], b.trajs.columns[c])


def test_a_dict_dataset_reads_as_its_box_twin(root):
    _mcc("tests/mcc-v0")
    _mcc("tests/mcc-dict-v0", dict_keys={"velocity": [1], "position": [0]})
    box, named = read_minari("tests/mcc-v0"), read_minari("tests/mcc-dict-v0")
    assert named.meta["obs_labels"] == ["position[0]", "velocity[0]"]
    for c in box.columns:
        np.testing.assert_array_equal(box.columns[c], named.columns[c])


def test_the_recovered_env_replays_a_recorded_episode_exactly(root):
    """Row t's action, applied to row t's state, gives row t+1: the alignment, checked by physics."""
    _mcc("tests/mcc-dict-v0", dict_keys={"position": [0], "velocity": [1]})
    trajs = read_minari("tests/mcc-dict-v0")
    sim = MinariSim("tests/mcc-dict-v0")
    assert (sim.env_id, sim.horizon, sim.state_columns) == ("MountainCarContinuous-v0", 15, ("obs_0", "obs_1"))
    first = trajs.offsets[:-1]
    state = sim.reset_to(trajs.initial(["obs_0", "obs_1"]).astype(np.float64), np.random.default_rng(0))
    for t in range(3):
        act = trajs.columns["action_0"][first + t][:, None].astype(np.float64)
        state = sim.step(state, act)
        want = np.stack([trajs.columns[c][first + t + 1] for c in ("obs_0", "obs_1")], axis=-1)
        np.testing.assert_allclose(sim.observe(state), want, rtol=0, atol=1e-6)


# ---------------------------------------------------------------------- errors before any work


def test_an_unknown_id_lists_the_local_datasets(root):
    _mcc("tests/mcc-v0")
    with pytest.raises(DataError, match=r"'tests/nope-v0': no such Minari dataset .*the local ones are: tests/mcc-v0"):
        validate(_cfg("env.dataset_id=tests/nope-v0"))
    with pytest.raises(ConfigError, match="not a Minari dataset ID"):
        validate(_cfg("env.dataset_id=no version"))


def test_a_dataset_of_an_unsupported_minari_version_is_named(root):
    _mcc("tests/mcc-v0")
    meta = dataset_dir("tests/mcc-v0") / "data" / "metadata.json"
    doc = json.loads(meta.read_text())
    meta.write_text(json.dumps(doc | {"minari_version": "0.3.1"}))
    with pytest.raises(DataError, match=r"'tests/mcc-v0' was written by Minari 0.3.1, which the installed Minari"):
        validate(_cfg("env.dataset_id=tests/mcc-v0"))


def test_an_image_observation_space_is_refused_naming_the_dataset(root):
    frames = np.zeros((4, 8, 8, 3), np.uint8)
    _write("tests/pixels-v0", gym.spaces.Box(0, 255, (8, 8, 3), np.uint8), [frames, frames])
    with pytest.raises(SchemaError, match=r"Minari dataset 'tests/pixels-v0': observation space.*an image"):
        validate(_cfg("env.dataset_id=tests/pixels-v0"))


def test_a_dataset_with_no_episodes_is_refused(root):
    _write("tests/empty-v0", gym.spaces.Box(-2, 2, (2,), np.float32), [])
    with pytest.raises(DataError, match="'tests/empty-v0' has no episodes"):
        validate(_cfg("env.dataset_id=tests/empty-v0"))


def test_schema_columns_the_dataset_lacks_are_named(root):
    _mcc("tests/mcc-v0")
    with pytest.raises(SchemaError, match="obs index 5, which is out of range"):
        validate(_cfg("env.dataset_id=tests/mcc-v0", "env.schema.fields.position.obs=[5]"))


def test_the_policy_must_fit_the_test(root):
    _mcc("tests/mcc-v0")
    with pytest.raises(SchemaError, match="would never run in the observational test; use policy=recorded"):
        validate(_cfg("env.dataset_id=tests/mcc-v0", "policy=random"))
    with pytest.raises(SchemaError, match="has none: name one, e.g. policy=random"):
        validate(_cfg("env.dataset_id=tests/mcc-v0", "test=interventional"))
    validate(_cfg("env.dataset_id=tests/mcc-v0", "test=replay"))  # replay needs no policy
    validate(_cfg("env.dataset_id=tests/mcc-v0", "test=interventional", "policy=random"))


def test_without_an_env_spec_the_interventional_tests_are_refused(root):
    rng = np.random.default_rng(0)
    _write("tests/nospec-v0", gym.spaces.Box(-2, 2, (2,), np.float32), [rng.normal(size=(6, 2)).astype(np.float32)] * 3)
    validate(_cfg("env.dataset_id=tests/nospec-v0"))  # observational: fine
    for mode in ("interventional", "replay"):
        with pytest.raises(SchemaError, match="records no environment spec.*use test=observational"):
            validate(_cfg("env.dataset_id=tests/nospec-v0", f"test={mode}", "policy=random"))


def test_an_env_without_a_reset_hook_is_refused(root):
    _mcc("tests/mcc-v0")
    with pytest.raises(SchemaError, match="env.reset_to 'nowhere:hook' does not import"):
        validate(_cfg("env.dataset_id=tests/mcc-v0", "test=replay", "env.reset_to=nowhere:hook"))


# ---------------------------------------------------------------------- keys


def test_the_source_key_covers_the_datasets_files(root):
    _mcc("tests/mcc-v0")
    cfg = _cfg("env.dataset_id=tests/mcc-v0")
    before = resolve_source(cfg)
    assert isinstance(before, MinariSpec) and before.dataset_id == "tests/mcc-v0"
    assert resolve_source(cfg).key == before.key  # stable
    dataset = minari.load_dataset("tests/mcc-v0")
    dataset.update_dataset_from_buffer([EpisodeBuffer(
        id=None, observations=np.zeros((3, 2), np.float32), actions=np.zeros((2, 1), np.float32),
        rewards=[0.0, 0.0], terminations=[False, True], truncations=[False, False])])
    after = resolve_source(cfg)
    assert after.key != before.key and after.digest != before.digest and after.path != before.path


def test_interventional_labels_depend_on_the_policy_that_closes_the_loop(root):
    _mcc("tests/mcc-v0")
    cells = [resolve_cell(_cfg("env.dataset_id=tests/mcc-v0", "test=interventional", "policy=random",
                               "transform=reflect_x", f"policy.agent.std={s}")) for s in (1.0, 2.0)]
    assert cells[0].source.key == cells[1].source.key  # the same recorded data
    assert cells[0].labels.key != cells[1].labels.key
    assert cells[0].labels.intervention.stride == 1


def test_the_schema_helper_describes_a_dataset(root, capsys):
    _mcc("tests/mcc-dict-v0", dict_keys={"position": [0], "velocity": [1]})
    assert schema_main(["--minari", "tests/mcc-dict-v0"]) == 0
    out = capsys.readouterr().out
    assert "12 episodes" in out and "recorded from MountainCarContinuous-v0" in out
    assert "obs_1: [-0.07, 0.07]  (velocity[0])" in out
    assert "obs_0: {kind: scalar, obs: [0]}   # position[0]" in out
