"""Training in a canonical frame (train.canonical) and acting through it (SB3Policy): the UAV
recipe uav_rl_canonical, at a tiny budget."""

from __future__ import annotations

import json

import numpy as np
import pytest

from symsweep.util.errors import ConfigError, SchemaError
from tests.helpers.config import compose_config

TINY = ["train.total_timesteps=512", "train.n_envs=4", "train.hyperparams.n_steps=64",
        "train.hyperparams.batch_size=64", "train.hyperparams.n_epochs=1"]


def test_the_canonical_uav_policy_is_equivariant_and_the_plain_one_is_not(tmp_path):
    from symsweep.canonical.groupfile import load
    from symsweep.policies.sb3 import SB3Policy
    from symsweep.sweep.systems import make_sim
    from symsweep.train import train_from_config

    out = train_from_config(compose_config("+train=uav_rl_canonical", f"paths.data={tmp_path}", *TINY))
    plain = train_from_config(compose_config("+train=uav_rl", f"paths.data={tmp_path}", *TINY))
    record = json.loads(out.with_suffix(".json").read_text())
    assert record["stopped_by"] == "total_timesteps" and record["num_threads"] == 1 and record["torch"]
    assert record["canonical"]["group"].endswith("conf/groups/uav_o2.yaml")
    assert load(tmp_path / "policies/uav_rl_canonical.canonical.yaml").name == "O(2)"
    assert not (tmp_path / "policies/uav_rl.canonical.yaml").exists()

    cfg = compose_config("env=uav_wind", "policy=rl_uav_canonical", f"paths.data={tmp_path}")
    sim = make_sim(cfg.env)
    policy, baseline = SB3Policy(sim, str(out), deterministic=True), SB3Policy(sim, str(plain), deterministic=True)
    assert policy.canon is not None and baseline.canon is None
    rng = np.random.default_rng(0)
    obs = sim.observe(sim.reset(64, rng)).copy()
    canon = policy.canon
    worst, plain_worst = 0.0, 0.0
    for g in canon.sample(6, rng):
        G = np.broadcast_to(g, (64, 3, 3))
        for p, name in ((policy, "canonical"), (baseline, "plain")):
            moved = p.act(canon.act(G, obs), rng)
            err = np.abs(moved - canon.act(G, p.act(obs, rng), "action")).max()
            if name == "canonical":
                worst = max(worst, err)
            else:
                plain_worst = max(plain_worst, err)
    assert worst < 1e-4 < 0.01 < plain_worst  # float32 inside the policy; the plain one is not equivariant


def test_the_wall_time_cap_is_reported_when_it_fires(tmp_path, caplog):
    from symsweep.train import train_from_config

    caplog.set_level("WARNING")
    out = train_from_config(compose_config("+train=uav_rl", f"paths.data={tmp_path}", *TINY[1:],
                                           "train.total_timesteps=100000", "train.max_minutes=0.00001"))
    record = json.loads(out.with_suffix(".json").read_text())
    assert record["stopped_by"] == "max_minutes" and record["timesteps"] < record["total_timesteps"] == 100000
    assert "the wall-time cap (max_minutes=1e-05) stopped training" in caplog.text


def test_a_bad_canonical_recipe_fails_before_training(tmp_path):
    from symsweep.train import resolve_training

    with pytest.raises(ConfigError, match="nope.yaml: no such group file"):
        resolve_training(compose_config("+train=uav_rl_canonical", f"train.canonical={tmp_path}/nope.yaml"))
    with pytest.raises(SchemaError, match="train.canonical with train.pretrain"):
        resolve_training(compose_config("+train=pusher_rl1", "+train.canonical=uav_o2"))
