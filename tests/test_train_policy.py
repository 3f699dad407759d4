"""Training policies on symsweep's own simulators: the VecEnv, the train stage, the SB3 policy."""

from __future__ import annotations

import json

import numpy as np
import pytest

from symsweep.envs.uav_wind import UAVWindSim
from symsweep.envs.vec_env import BatchedVecEnv
from symsweep.util.errors import SchemaError
from tests.helpers.cli import ONE_SPLIT
from tests.helpers.config import compose_config

_cfg = compose_config


def test_vec_env_resets_each_copy_when_its_own_episode_ends():
    sim = UAVWindSim(horizon=5)
    venv = BatchedVecEnv(sim, 4, seed=0)
    obs = venv.reset()
    assert obs.shape == (4, len(sim.state_columns)) and obs.dtype == np.float32
    for _ in range(5):
        obs, reward, done, infos = venv.step(np.zeros((4, 4), dtype=np.float32))
        assert reward.shape == (4,)
    # The horizon ended every episode at step 5: truncated, with the last observation kept.
    assert done.all()
    assert all(info["TimeLimit.truncated"] for info in infos)
    terminal = np.stack([info["terminal_observation"] for info in infos])
    assert not np.allclose(terminal, obs)  # the returned obs is the new episode's first
    assert set(infos[0]["episode_metrics"]) == {"reached_any", "reached_both", "crashed", "final_distance_to_next"}
    np.testing.assert_array_equal(obs[:, sim.state_columns.index("battery")], 1.0)


def test_vec_env_is_reproducible_from_its_seed():
    runs = []
    for _ in range(2):
        venv = BatchedVecEnv(UAVWindSim(), 3)
        venv.seed(7)
        seq = [venv.reset()]
        for _ in range(3):
            seq.append(venv.step(np.ones((3, 4), dtype=np.float32))[0])
        runs.append(np.stack(seq))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_vec_env_reward_is_the_simulators():
    sim = UAVWindSim()
    venv = BatchedVecEnv(sim, 8, seed=1)
    venv.reset()
    prev = venv._state
    action = np.random.default_rng(0).normal(size=(8, 4)).astype(np.float32)
    _, reward, _, _ = venv.step(action)
    np.testing.assert_allclose(reward, sim.reward(prev, action.astype(np.float64), venv._state), rtol=1e-6)


def test_uav_reward_pays_for_progress_and_targets():
    sim = UAVWindSim()
    s = sim.reset(2, np.random.default_rng(0))
    toward = (s.target1 - s.pos) / np.linalg.norm(s.target1 - s.pos, axis=1, keepdims=True) * 10.0
    s_toward = sim.step(s, np.column_stack([toward, np.zeros(2)]))
    s_away = sim.step(s, np.column_stack([-toward, np.zeros(2)]))
    assert np.all(sim.reward(s, None, s_toward) > sim.reward(s, None, s_away))
    from dataclasses import replace

    at_target = replace(s, pos=s.target1.copy())
    reached = sim.step(at_target, np.zeros((2, 4)))
    assert np.all(reached.reached[:, 0]) and np.all(sim.reward(at_target, None, reached) > 9.0)


def test_train_stage_writes_a_policy_that_acts_and_skips_an_unchanged_recipe(tmp_path, caplog, monkeypatch):
    import tempfile

    from symsweep.policies.sb3 import SB3Policy
    from symsweep.sweep.systems import make_sim
    from symsweep.train import train_from_config as train_policy

    overrides = ["+train=uav_rl", f"paths.data={tmp_path}", "train.total_timesteps=512", "train.n_envs=4",
                 "train.hyperparams.n_steps=64", "train.hyperparams.batch_size=64", "train.hyperparams.n_epochs=1",
                 "train.log_every=256"]
    cfg = _cfg(*overrides)
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))  # where SB3's default logger makes its directory
    out = train_policy(cfg)
    assert out == tmp_path / "policies/uav_rl.zip"
    assert not list(scratch.glob("SB3-*"))  # training leaves nothing behind in the temp dir
    record = json.loads((tmp_path / "policies/uav_rl.json").read_text())
    assert record["algo"] == "PPO" and record["timesteps"] >= 512
    # What says whether two trainings should match, and the curve a plot draws.
    assert record["stopped_by"] == "total_timesteps" and record["total_timesteps"] == 512
    assert record["num_threads"] == 1 and record["torch"].startswith("2.")
    steps = [p["steps"] for p in record["curve"]]
    assert steps == sorted(steps) and steps[0] >= 256 and len(steps) >= 2
    assert {"steps", "seconds", "return"} <= set(record["curve"][-1])  # no episode ends in 512 steps: no task measure yet
    assert (tmp_path / "policies/uav_rl.vecnormalize.pkl").is_file()
    stamp = out.stat().st_mtime_ns
    caplog.set_level("INFO")
    assert train_policy(cfg) == out
    assert out.stat().st_mtime_ns == stamp and "up to date" in caplog.text
    # A changed recipe retrains.
    train_policy(_cfg(*overrides, "train.hyperparams.learning_rate=0.001"))
    assert out.stat().st_mtime_ns != stamp

    sim = make_sim(cfg.env)
    policy = SB3Policy(sim, str(out))
    assert policy.normalizer is not None
    obs = sim.observe(sim.reset(5, np.random.default_rng(0)))
    a1 = policy.act(obs, np.random.default_rng(3))
    a2 = policy.act(obs, np.random.default_rng(3))
    assert a1.shape == (5, 4)
    np.testing.assert_array_equal(a1, a2)  # stochastic, but seeded by the rollout's rng


def test_policy_file_and_its_statistics_are_inputs_of_the_cell(tmp_path):
    from symsweep.sweep.inputs import input_files

    cfg = _cfg("env=uav_wind", "policy=rl_uav", f"paths.data={tmp_path}")
    assert [p.name for p in input_files(cfg)] == ["uav_rl.zip", "uav_rl.vecnormalize.pkl", "uav_rl.canonical.yaml"]


def test_unknown_algorithm_and_missing_recipe_are_clear_errors(tmp_path):
    from symsweep.train import train_from_config as train_policy

    with pytest.raises(SchemaError, match="train.algo 'NOPE'"):
        train_policy(_cfg("+train=uav_rl", f"paths.data={tmp_path}", "train.algo=NOPE"))
    with pytest.raises(SchemaError, match=r"\+train="):
        train_policy(_cfg(f"paths.data={tmp_path}"))


def test_random_policy_does_not_feed_fields_it_never_observes():
    from symsweep.sweep.systems import make_schema

    cfg = _cfg("env=uav_wind", "policy=random_uav")
    fed = {f.name for f in make_schema(cfg.env, cfg.policy).fed_fields}
    assert "pos" in fed and not {"target1", "target2"} & fed
    assert {"target1", "target2"} <= {f.name for f in make_schema(cfg.env).fed_fields}
    bad = _cfg("env=uav_wind", "policy=random_uav", "policy.unobserved=[nowhere]")
    with pytest.raises(SchemaError, match="unobserved field 'nowhere'"):
        make_schema(bad.env, bad.policy)


@pytest.mark.slow
def test_tiny_uav_sweep_with_a_trained_policy_end_to_end(workdir):
    """Train a tiny policy with the real stage, then sweep random and rl through MLflow to table.csv."""
    from tests.helpers.cli import read_table, run_cli

    r = run_cli(["-m", "symsweep.train", "+train=uav_rl", "train.total_timesteps=2048", "train.n_envs=8",
                 "train.hyperparams.n_steps=64", "train.hyperparams.batch_size=128"], workdir)
    assert r.returncode == 0, r.stderr[-3000:]
    assert (workdir / "data/policies/uav_rl.zip").is_file()
    # In-process (the basic launcher): the experiment's joblib launcher, and a rollout pool inside
    # one of its jobs, are tested by test_uav_wind.py's tiny sweep.
    r = run_cli(["-m", "symsweep", "+experiment=uav_wind", "transform=identity,rotate_z", "data.n_traj=300",
                 "discriminator.max_steps=9", "hydra/launcher=basic", *ONE_SPLIT, "-m"], workdir)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    table = read_table(workdir / "outputs/uav_wind/table.csv")
    assert {(p, t) for (_, p, t) in table} >= {(p, t) for p in ("random", "rl") for t in ("identity", "rotate_z")}
    assert all(row["verdict"] != "failed" for row in table.values())
    assert list((workdir / "data/rollouts/uav_wind/rl").glob("*.parquet"))


def test_training_is_reproducible_from_the_recipe_seed(tmp_path):
    import torch

    from symsweep.policies.sb3 import load_model
    from symsweep.train import train_from_config as train_policy

    tiny = ["+train=uav_rl", "train.total_timesteps=256", "train.n_envs=4", "train.hyperparams.n_steps=32",
            "train.hyperparams.batch_size=64", "train.hyperparams.n_epochs=2"]
    params = []
    for d in ("a", "b"):
        out = train_policy(_cfg(*tiny, f"paths.data={tmp_path / d}"))
        params.append(load_model(out, "PPO").policy.state_dict())
    for k in params[0]:
        torch.testing.assert_close(params[0][k], params[1][k], rtol=0, atol=0)


@pytest.mark.slow
def test_tiny_pusher_sweep_trains_its_two_policies_side_by_side_then_sweeps(workdir):
    """From nothing: the sweep trains rl1 and rl2 (tiny budgets, in parallel; each clones the
    scripted pusher first), then runs random, the scripted pusher, rl1 and rl2 through rollout,
    transform, MLflow and the report."""
    from tests.helpers.cli import read_table, run_cli

    tiny_training = ('policy_training.overrides=["train.total_timesteps=512","train.n_envs=4",'
                     '"train.pretrain.episodes=32","train.pretrain.epochs=1"]')
    # identity alone: the sweep is about training then sweeping; what each transform reads is
    # tested in tests/test_pusher.py.
    r = run_cli(["-m", "symsweep", "+experiment=pusher", "transform=identity", "data.n_traj=120",
                 "discriminator.max_steps=6", tiny_training, *ONE_SPLIT, "-m"], workdir)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-4000:]
    for name in ("pusher_rl1", "pusher_rl2"):
        assert (workdir / f"data/policies/{name}.zip").is_file()
        assert json.loads((workdir / f"data/policies/{name}.json").read_text())["timesteps"] >= 512
    assert "training it with recipe pusher_rl1" in out and "training it with recipe pusher_rl2" in out
    table = read_table(workdir / "outputs/pusher/table.csv")
    policies = ("random", "expert", "rl1", "rl2")
    assert {(p, t) for (_, p, t) in table} == {(p, "identity") for p in policies}
    assert all(row["verdict"] != "failed" for row in table.values())


PUSHER_TINY = ["+train=pusher_rl1", "train.total_timesteps=256", "train.n_envs=4", "train.hyperparams.n_steps=32",
               "train.hyperparams.batch_size=64", "train.hyperparams.n_epochs=1", "train.pretrain.episodes=160",
               "train.pretrain.epochs=30", "train.pretrain.batch_size=256"]


@pytest.mark.slow  # worker processes or training: minutes, not seconds
def test_pretraining_clones_the_demonstrator_reproducibly(tmp_path):
    """A pusher recipe starts PPO from a clone of the scripted pusher: the clone acts like it
    (far closer than a fresh network), the record says so, and the recipe's seed fixes it all."""
    import torch

    from symsweep.envs.pusher import PusherSim
    from symsweep.policies.push_expert import PushExpert
    from symsweep.policies.sb3 import SB3Policy, load_model
    from symsweep.stages.pretrain import demonstrations
    from symsweep.train import train_from_config as train_policy

    outs = [train_policy(_cfg(*PUSHER_TINY, f"paths.data={tmp_path / d}")) for d in ("a", "b")]
    record = json.loads(outs[0].with_suffix(".json").read_text())
    assert record["pretrain"]["demonstration_steps"] == 160 * 100
    assert record["pretrain"]["expert"]["success"] > 0.2
    a, b = (load_model(o, "PPO").policy.state_dict() for o in outs)
    for k in a:
        torch.testing.assert_close(a[k], b[k], rtol=0, atol=0)
    assert float(a["log_std"].max()) < -1.0  # PPO explores close to the demonstration

    sim = PusherSim()  # held-out demonstrations, drawn as the fitted ones were (other seed)
    expert = PushExpert(sim)
    states, want, _, _ = demonstrations(sim, expert, 32, exec_noise=0.2, gamma=0.99, rng=np.random.default_rng(2))
    clone = SB3Policy(sim, str(outs[0]), deterministic=True).act(states, np.random.default_rng(0))
    fresh_cfg = _cfg(*PUSHER_TINY, f"paths.data={tmp_path / 'c'}", "train.pretrain.epochs=0")
    fresh = SB3Policy(sim, str(train_policy(fresh_cfg)), deterministic=True).act(states, np.random.default_rng(0))
    assert np.mean((clone - want) ** 2) < 0.8 * np.mean((fresh - want) ** 2)
    sim.close()


def test_pretraining_needs_an_actor_critic_and_an_importable_extractor(tmp_path):
    from symsweep.train import train_from_config as train_policy

    sac = _cfg(*PUSHER_TINY, f"paths.data={tmp_path}", "train.algo=SAC", "~train.hyperparams.n_steps",
               "~train.hyperparams.n_epochs", "~train.hyperparams.gae_lambda", "~train.hyperparams.clip_range",
               "~train.hyperparams.ent_coef")
    with pytest.raises(SchemaError, match="Gaussian actor-critic"):
        train_policy(sac)
    bad = _cfg(*PUSHER_TINY, f"paths.data={tmp_path}",
               "train.hyperparams.policy_kwargs.features_extractor_class=symsweep.nowhere.Features")
    with pytest.raises(SchemaError, match="features_extractor_class: cannot import"):
        train_policy(bad)


def test_demonstrations_refuse_a_simulator_whose_episodes_end_early():
    """CartPole falls over within a few dozen random steps: cloning past that would be wrong."""
    from symsweep.policies.random import GaussianPolicy
    from symsweep.stages.pretrain import demonstrations
    from symsweep.sweep.systems import make_sim

    sim = make_sim(_cfg("env=cartpole").env)
    with pytest.raises(SchemaError, match="fixed-length episodes"):
        demonstrations(sim, GaussianPolicy(sim), 8, exec_noise=0.0, gamma=0.99, rng=np.random.default_rng(0))
