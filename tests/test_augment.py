"""Symmetry augmentation: a real SB3 SAC and TD3 store every collected transition and its
images under the group, actions turned by the same element."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import yaml

from symsweep.canonical.augment import AugmentedReplayBuffer
from symsweep.envs.billiard import BilliardSim
from symsweep.envs.gym_wrapper import SimEnv
from symsweep.sweep.grid import config_dir


@pytest.mark.parametrize("algo", ["SAC", "TD3"])
def test_the_buffer_holds_each_transition_and_its_d4_images(algo):
    import stable_baselines3 as sb3
    from stable_baselines3.common.vec_env import DummyVecEnv

    torch.set_num_threads(1)
    sim = BilliardSim()
    schema = yaml.safe_load((config_dir() / "env" / "billiard.yaml").read_text())["schema"]
    group = {"generators": ["c4", "reflect_x"], "schema": schema}
    venv = DummyVecEnv([lambda: SimEnv(sim)])
    model = getattr(sb3, algo)("MlpPolicy", venv, learning_starts=1000, seed=0, device="cpu",
                               replay_buffer_class=AugmentedReplayBuffer,
                               replay_buffer_kwargs={"group": group, "obs_columns": list(sim.state_columns),
                                                     "action_columns": list(sim.action_columns)},
                               policy_kwargs={"net_arch": [8]})
    model.learn(total_timesteps=40)
    buf = model.replay_buffer
    elements = buf.canon.elements()
    assert len(elements) == 8 and buf.pos == 40 * 8  # each step, and its 7 images
    obs, nxt, act = (x[: buf.pos, 0].reshape(40, 8, -1) for x in (buf.observations, buf.next_observations, buf.actions))
    rew, done = buf.rewards[: buf.pos, 0].reshape(40, 8), buf.dones[: buf.pos, 0].reshape(40, 8)
    assert np.ptp(obs[:, 0, 0]) > 0 and np.ptp(act[:, 0, 0]) > 0  # real, varied transitions
    high = sim.action_high
    for j, g in enumerate(elements):
        G = np.broadcast_to(g, (40, 2, 2))
        np.testing.assert_allclose(obs[:, j], buf.canon.act(G, obs[:, 0]), atol=1e-6)
        np.testing.assert_allclose(nxt[:, j], buf.canon.act(G, nxt[:, 0]), atol=1e-6)
        # actions are stored scaled to [-1, 1]; the force turns with the state
        np.testing.assert_allclose(act[:, j] * high, buf.canon.act(G, act[:, 0] * high, "action"), atol=1e-5)
        np.testing.assert_array_equal(rew[:, j], rew[:, 0])
        np.testing.assert_array_equal(done[:, j], done[:, 0])
    assert not np.allclose(obs[:, 1], obs[:, 0])


def test_an_infinite_group_adds_drawn_copies_reproducibly():
    from gymnasium import spaces

    from symsweep.envs.uav_wind import STATE_COLUMNS, UAVWindSim

    sim = UAVWindSim()
    obs_space = spaces.Box(-np.inf, np.inf, shape=(len(STATE_COLUMNS),), dtype=np.float32)
    act_space = spaces.Box(sim.action_low.astype(np.float32), sim.action_high.astype(np.float32))
    kw = {"group": str(config_dir() / "groups" / "uav_o2.yaml"), "obs_columns": STATE_COLUMNS,
          "action_columns": UAVWindSim.action_columns, "copies": 3, "seed": 7}
    bufs = [AugmentedReplayBuffer(100, obs_space, act_space, "cpu", n_envs=2, **kw) for _ in range(2)]
    rng = np.random.default_rng(0)
    obs = sim.observe(sim.reset(2, rng)).astype(np.float32)
    a = rng.uniform(-1, 1, size=(2, 4)).astype(np.float32)
    for b in bufs:
        b.add(obs, obs, a, np.zeros(2), np.zeros(2), [{}, {}])
    assert bufs[0].pos == 4
    np.testing.assert_array_equal(bufs[0].observations[:4], bufs[1].observations[:4])
    horizontal = np.hypot(bufs[0].observations[:4, :, 0], bufs[0].observations[:4, :, 1])
    np.testing.assert_allclose(horizontal, horizontal[:1].repeat(4, 0), rtol=1e-5)  # turned about z
