"""Rollouts shared out over worker processes: the same seed gives the same bytes, whatever the
number of workers, and each trajectory's episode metrics are those of the step it ended."""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from symsweep.data.store import read_trajectories
from symsweep.envs.billiard import BilliardSim
from symsweep.policies.random import GaussianPolicy
from symsweep.stages import rollout as stage
from symsweep.stages.rollout import ensure_rollout
from symsweep.stages.simulate import batch_sizes, simulate, simulate_rollout
from symsweep.stages.workers import rollout
from symsweep.sweep.grid import config_dir
from symsweep.sweep.systems import make_policy, make_sim, resolve_source, rollout_key, system
from symsweep.util.containers import plain
from symsweep.util.seeding import file_hash, rng_for

# A small UAV rollout with early ends (low starts and wild climb-rate commands fly some into
# the ground) and episodes that reach the horizon; 5 batches of 9 or 8 (a pool of 2 gets 3 + 2).
UAV = [
    "env=uav_wind",
    "policy=random_uav",
    "policy.agent.std=[3.0,3.0,4.0,0.5]",
    "data.n_traj=44",
    "data.rollout_batch=9",
    "data.stride=3",
    "env.sim.horizon=40",
    "env.sim.altitude=[0.3,2.0]",
    "seed=5",
]


def _cfg(overrides, tmp_path, workers):
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(
            "config",
            overrides=[*overrides, f"data.rollout_workers={workers}", f"paths.data={tmp_path}"],
        )


def _same(a, b):
    assert a.traj_id.tobytes() == b.traj_id.tobytes()
    assert a.t.tobytes() == b.t.tobytes()
    assert list(a.columns) == list(b.columns)
    for c in a.columns:
        assert a.columns[c].tobytes() == b.columns[c].tobytes(), c


def test_batch_sizes_are_even_and_cover():
    assert batch_sizes(5000, 4096) == [2500, 2500]
    assert batch_sizes(44, 9) == [9, 9, 9, 9, 8]
    assert batch_sizes(3, 10) == [3]
    assert batch_sizes(0, 10) == []
    for n, b in [(1, 1), (17, 4), (164_000, 4096)]:
        sizes = batch_sizes(n, b)
        assert sum(sizes) == n and max(sizes) <= b and max(sizes) - min(sizes) <= 1


@pytest.mark.slow  # worker processes or training: minutes, not seconds
def test_same_bytes_with_one_or_two_workers(tmp_path, monkeypatch):
    pids = []
    real = stage.rollout

    def spy(*args, **kwargs):
        out = real(*args, **kwargs)
        pids.append(out.batch_pids)
        return out

    monkeypatch.setattr(stage, "rollout", spy)
    cfg1, cfg2 = _cfg(UAV, tmp_path / "w1", 1), _cfg(UAV, tmp_path / "w2", 2)
    assert rollout_key(cfg1) == rollout_key(cfg2)  # the number of workers does not change the data
    s1, s2 = resolve_source(cfg1), resolve_source(cfg2)
    p1, p2 = ensure_rollout(s1), ensure_rollout(s2)
    assert s1.key == s2.key and p1.name == p2.name
    # this process, then a pool (which of its workers runs which batch is up to scheduling)
    assert pids[0] == [os.getpid()] * 5
    assert len(pids[1]) == 5 and os.getpid() not in pids[1]
    assert file_hash(p1) == file_hash(p2)  # byte-identical files
    sim = make_sim(cfg1.env)
    cols = list(sim.state_columns + sim.action_columns)
    a, b = read_trajectories(p1, cols), read_trajectories(p2, cols)
    _same(a, b)
    assert a.n_traj == 44
    assert (
        a.lengths.min() < a.lengths.max() == 14
    )  # some crashed, some flew the 40 steps (stride 3)
    # and a second call finds the file
    assert ensure_rollout(s2) == p2
    assert len(pids) == 2


class RendezvousSim(BilliardSim):
    """A billiard whose resets wait until ``parties`` processes have arrived: a pool of that
    many then surely shares the batches out, however slowly its workers start."""

    def __init__(self, rendezvous: str, parties: int, **kwargs) -> None:
        super().__init__(**kwargs)
        self.rendezvous, self.parties = Path(rendezvous), parties

    def reset(self, n, rng):
        (self.rendezvous / str(os.getpid())).touch()
        deadline = time.monotonic() + 120
        while len(list(self.rendezvous.iterdir())) < self.parties:
            assert time.monotonic() < deadline, "the other worker never came"
            time.sleep(0.01)
        return super().reset(n, rng)


@pytest.mark.slow  # worker processes or training: minutes, not seconds
def test_two_workers_share_the_batches_and_agree_with_one(tmp_path):
    def env(parties):
        (tmp_path / str(parties)).mkdir()
        sim = {
            "_target_": f"{__name__}.RendezvousSim",
            "rendezvous": str(tmp_path / str(parties)),
            "parties": parties,
        }
        return {"name": "rendezvous", "sim": sim}

    policy = {
        "name": "random",
        "agent": {"_target_": "symsweep.policies.random.GaussianPolicy", "std": 2.0},
    }
    one = rollout(system(env(1), policy), 40, 7, batch=10, workers=1)
    two = rollout(system(env(2), policy), 40, 7, batch=10, workers=2)
    assert one.batch_pids == [os.getpid()] * 4
    assert len(set(two.batch_pids)) == 2 and os.getpid() not in two.batch_pids
    _same(one.trajs, two.trajs)
    assert two.episode_metrics == {}


@pytest.mark.slow  # worker processes or training: minutes, not seconds
def test_scheduling_does_not_matter(tmp_path):
    cfg = _cfg(UAV, tmp_path, 3)
    args = (system(cfg.env, cfg.policy), 44, 5, 9, 3)
    one = rollout(*args, workers=1)
    many = rollout(*args, workers=3)  # 5 batches over 3 processes: completion order varies
    _same(one.trajs, many.trajs)
    assert one.episode_metrics.keys() == many.episode_metrics.keys()
    for k in one.episode_metrics:
        assert one.episode_metrics[k].tobytes() == many.episode_metrics[k].tobytes()
    # simulate() with the per-batch streams is the in-process rollout
    sim = make_sim(cfg.env)
    direct = simulate(
        sim, make_policy(cfg.policy, sim), 44, lambda b: rng_for(5, "rollout", str(b)), 9, 3
    )
    _same(direct, one.trajs)


def _reference_metrics(sim, policy, sizes, seed):
    """Episode metrics the plain way: step each batch, note each copy's first done state."""
    out: dict[str, list] = {}
    for b, n in enumerate(sizes):
        rng = rng_for(seed, "rollout", str(b))
        s = sim.reset(n, rng)
        ended = np.zeros(n, dtype=bool)
        got: dict[str, np.ndarray] = {}
        for _ in range(sim.horizon):
            s = sim.step(s, policy.act(sim.observe(s), rng))
            now = sim.done(s) & ~ended
            for k, v in sim.episode_metrics(s).items():
                got.setdefault(k, np.full(n, np.nan))[now] = v[now]
            ended |= now
            if ended.all():
                break
        for k, v in sim.episode_metrics(s).items():
            got[k][~ended] = v[~ended]
        for k, v in got.items():
            out.setdefault(k, []).append(v)
    return {k: np.concatenate(v) for k, v in out.items()}


@pytest.mark.slow  # worker processes or training: minutes, not seconds
def test_episode_metrics_per_trajectory_in_order(tmp_path):
    cfg = _cfg(UAV, tmp_path, 2)
    out = rollout(system(cfg.env, cfg.policy), 44, 5, 9, 3, workers=2)
    sim = make_sim(cfg.env)
    want = _reference_metrics(sim, make_policy(cfg.policy, sim), batch_sizes(44, 9), 5)
    assert set(out.episode_metrics) == {
        "reached_any",
        "reached_both",
        "crashed",
        "final_distance_to_next",
    }
    for k, v in want.items():
        got = out.episode_metrics[k]
        assert got.shape == (out.trajs.n_traj,) and got.dtype == np.float64
        np.testing.assert_array_equal(got, v, err_msg=k)
    # a crash ends an episode early; the others ran the whole horizon (14 recorded rows)
    crashed = out.episode_metrics["crashed"] == 1.0
    assert crashed.any() and (~crashed).any()
    assert np.all(out.trajs.lengths[~crashed] == 14)
    # the in-process rollout collects the same
    inproc = rollout(system(cfg.env, cfg.policy), 44, 5, 9, 3, workers=1)
    for k in want:
        np.testing.assert_array_equal(inproc.episode_metrics[k], out.episode_metrics[k])


def test_a_sim_without_metrics_is_asked_once_a_batch(monkeypatch):
    sim = BilliardSim()
    calls = []
    real = sim.episode_metrics
    monkeypatch.setattr(sim, "episode_metrics", lambda s: calls.append(1) or real(s))
    out = simulate_rollout(
        sim, GaussianPolicy(sim, std=2.0), 30, np.random.default_rng(0), batch=10
    )
    assert out.episode_metrics == {}
    assert len(calls) == 3  # 3 batches: an empty answer is not asked for again
    assert out.trajs.n_traj == 30 and np.all(out.trajs.lengths == sim.horizon)
    # and simulate() skips them altogether
    simulate(sim, GaussianPolicy(sim, std=2.0), 30, np.random.default_rng(0), batch=10)
    assert len(calls) == 3


@pytest.mark.slow  # worker processes or training: minutes, not seconds
def test_a_worker_error_reaches_the_caller(tmp_path):
    cfg = _cfg(["env=billiard", "data.n_traj=20", "data.rollout_batch=10"], tmp_path, 2)
    env = {
        **plain(cfg.env),
        "sim": {**plain(cfg.env.sim), "_target_": "symsweep.envs.billiard.NoSuchSim"},
    }
    with pytest.raises(Exception, match="NoSuchSim"):
        rollout(system(env, cfg.policy), 20, 0, 10, workers=2, sim=BilliardSim())


def _billiard_rollout(workers):
    env = {
        "name": "billiard",
        "sim": {"_target_": "symsweep.envs.billiard.BilliardSim", "horizon": 16},
    }
    policy = {
        "name": "random",
        "agent": {"_target_": "symsweep.policies.random.GaussianPolicy", "std": 2.0},
    }
    out = rollout(system(env, policy), 30, 3, batch=10, workers=workers)
    return out.trajs, out.batch_pids, os.getpid()


@pytest.mark.slow  # worker processes or training: minutes, not seconds
def test_a_pool_inside_a_joblib_worker():
    """Hydra's joblib launcher runs jobs in loky workers, whose own start method ('loky') a
    spawned child cannot set up; the pool must start its workers all the same."""
    from joblib import Parallel, delayed

    (trajs, pids, job_pid), _ = Parallel(n_jobs=2, backend="loky")(
        delayed(_billiard_rollout)(w) for w in (2, 1)
    )
    assert job_pid != os.getpid() and job_pid not in pids
    _same(trajs, _billiard_rollout(1)[0])


def test_the_cache_key_follows_the_content():
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        base = compose("config", overrides=["env=uav_wind", "policy=random_uav"])
        workers = compose(
            "config", overrides=["env=uav_wind", "policy=random_uav", "data.rollout_workers=7"]
        )
        batch = compose(
            "config", overrides=["env=uav_wind", "policy=random_uav", "data.rollout_batch=1000"]
        )
    assert rollout_key(base) == rollout_key(workers)  # where the batches ran changes nothing
    assert rollout_key(base) != rollout_key(batch)  # the batches (one stream each) change the data


def test_held_random_actions_last_hold_steps_and_restart_with_each_batch():
    """GaussianPolicy(hold=k) repeats each draw k steps; every batch starts with a fresh draw,
    so batch b's actions do not depend on where batch b-1 stopped (workers stay interchangeable)."""
    sim = BilliardSim()
    trajs = simulate(sim, GaussianPolicy(sim, std=2.0, hold=3), 12, lambda b: np.random.default_rng(b), batch=6)
    act = trajs.columns["fx0"].reshape(12, -1)  # trajectory-major, equal lengths
    steps = np.arange(act.shape[1])
    np.testing.assert_array_equal(act, act[:, 3 * (steps // 3)])  # each draw lasts 3 steps
    assert np.all(act[:, 3::3] != act[:, 2:-1:3][:, : act[:, 3::3].shape[1]])  # then a new one
    # Batch 1 alone, from its own stream, gives the same actions: nothing carried over.
    alone = simulate(sim, GaussianPolicy(sim, std=2.0, hold=3), 6, lambda b: np.random.default_rng(1), batch=6)
    np.testing.assert_array_equal(alone.columns["fx0"].reshape(6, -1), act[6:])
    with pytest.raises(ValueError, match="at least 1"):
        GaussianPolicy(sim, hold=0)
