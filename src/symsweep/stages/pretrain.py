"""Behaviour cloning: start an SB3 actor-critic from a demonstrator, before RL fine-tunes it.

Used by ``stages/train_policy`` when a recipe has a ``pretrain`` block. The demonstrator is any
symsweep :class:`~symsweep.policies.base.Policy` (for the pusher, the scripted
:class:`~symsweep.policies.push_expert.PushExpert`). Three things are fitted, so that PPO's first
updates refine the cloned behaviour instead of wrecking it with a random critic:

* the actor's mean action, by mean squared error on the demonstrator's actions;
* the critic, on the discounted returns of the demonstrations (on ``VecNormalize``'s reward
  scale when rewards are normalised, whose statistics start from the demonstrations too);
* the exploration noise, set to ``log_std`` (small: PPO explores around the demonstration).

The demonstrations are executed with Gaussian noise added to the demonstrator's actions
(``exec_noise``) while the clean actions are recorded, so the data covers the states a slightly
wrong policy gets into and shows how to recover from them (DART, Laskey et al. 2017); plain
cloning of noise-free runs drifts off them. All draws come from the recipe's seed.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.policies import ActorCriticPolicy

from symsweep.envs.base import BatchedSim
from symsweep.policies.base import Policy
from symsweep.stages.spec import PretrainSpec
from symsweep.util.errors import SchemaError
from symsweep.util.seeding import derive_seed

log = logging.getLogger(__name__)


def demonstrations(
    sim: BatchedSim, expert: Policy, episodes: int, exec_noise: float, gamma: float, rng: np.random.Generator,
    batch: int = 64,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, float]]:
    """(observations, clean expert actions, discounted returns-to-go, task metrics), stacked.

    Episodes run to the horizon: a simulator whose episodes can end early is refused, since
    steps after the end would be cloned as if they were part of the task.
    """
    obs_all, act_all, ret_all, metrics = [], [], [], {}
    done = 0
    while done < episodes:
        n = min(batch, episodes - done)
        state = sim.reset(n, rng)
        expert.reset(n, rng)
        obs, acts, rews = [], [], []
        for _ in range(sim.horizon):
            o = np.asarray(sim.observe(state), dtype=np.float64)
            a = expert.act(o, rng)
            noisy = np.clip(a + exec_noise * rng.standard_normal(a.shape), sim.action_low, sim.action_high)
            nxt = sim.step(state, noisy)
            obs.append(o)
            acts.append(a)
            rews.append(sim.reward(state, noisy, nxt))
            if np.any(sim.done(nxt)):
                raise SchemaError(f"train.pretrain records fixed-length episodes, but {type(sim).__name__} ended one "
                                  "early; clone from a simulator without early termination")
            state = nxt
        ret = np.zeros(n)
        returns = np.empty((len(rews), n))
        for t in range(len(rews) - 1, -1, -1):
            ret = rews[t] + gamma * ret
            returns[t] = ret
        obs_all.append(np.stack(obs, 1).reshape(-1, obs[0].shape[1]))
        act_all.append(np.stack(acts, 1).reshape(-1, acts[0].shape[1]))
        ret_all.append(returns.T.reshape(-1))
        for k, v in sim.episode_metrics(state).items():
            metrics.setdefault(k, []).append(np.asarray(v, dtype=float))
        done += n
    summary = {k: float(np.mean(np.concatenate(v))) for k, v in metrics.items()}
    return np.concatenate(obs_all), np.concatenate(act_all), np.concatenate(ret_all), summary


def pretrain(model, venv, sim: BatchedSim, pc: PretrainSpec, seed: int, gamma: float) -> dict[str, Any]:
    """Clone ``pc``'s expert into ``model.policy`` (an SB3 ActorCriticPolicy); returns a record."""
    policy = model.policy
    if not isinstance(policy, ActorCriticPolicy) or not hasattr(policy, "log_std"):
        raise SchemaError("train.pretrain clones into a Gaussian actor-critic policy (PPO or A2C with a Box action "
                          f"space); {type(model).__name__} with {type(policy).__name__} is not one")
    expert = pc.make_expert(sim)
    rng = np.random.default_rng(derive_seed(seed, "pretrain"))
    obs, acts, rets, expert_metrics = demonstrations(
        sim, expert, pc.episodes, pc.exec_noise, gamma, rng
    )
    log.info("pretrain: %d demonstration steps from %s, %s", len(obs), type(expert).__name__,
             ", ".join(f"{k} {v:.3f}" for k, v in expert_metrics.items()))
    if venv.norm_obs:  # the policy sees normalised observations: fit the statistics to the demonstrations
        venv.obs_rms.update(obs)
        obs = venv.normalize_obs(obs)
    if venv.norm_reward:  # and PPO's critic predicts returns on VecNormalize's scale: start it there
        venv.ret_rms.update(rets)
        rets = rets / np.sqrt(venv.ret_rms.var + venv.epsilon)
    x = torch.as_tensor(obs, dtype=torch.float32)
    y = torch.as_tensor(acts, dtype=torch.float32)
    v = torch.as_tensor(rets, dtype=torch.float32)
    opt = torch.optim.Adam(policy.parameters(), lr=pc.lr)
    gen = torch.Generator().manual_seed(derive_seed(seed, "pretrain", "batches") % (2**63))
    bs = pc.batch_size
    policy.train()
    tot_a = tot_v = float("nan")  # zero epochs: collect the demonstrations, fit nothing
    for epoch in range(pc.epochs):
        perm = torch.randperm(len(x), generator=gen)
        tot_a = tot_v = 0.0
        for i in range(0, len(x), bs):
            idx = perm[i : i + bs]
            features = policy.extract_features(x[idx])
            latent_pi, latent_vf = policy.mlp_extractor(features)
            mean = policy.action_net(latent_pi)
            value = policy.value_net(latent_vf).squeeze(-1)
            loss_a = torch.mean((mean - y[idx]) ** 2)
            loss_v = torch.mean((value - v[idx]) ** 2)
            opt.zero_grad()
            (loss_a + pc.value_weight * loss_v).backward()
            opt.step()
            tot_a += float(loss_a.detach()) * len(idx)
            tot_v += float(loss_v.detach()) * len(idx)
        if epoch == 0 or epoch == pc.epochs - 1:
            log.info("pretrain epoch %d: action mse %.4f, value mse %.3f", epoch, tot_a / len(x), tot_v / len(x))
    with torch.no_grad():
        policy.log_std.fill_(pc.log_std)
    return {"demonstration_steps": int(len(obs)), "expert": expert_metrics,
            "action_mse": tot_a / len(x), "value_mse": tot_v / len(x)}
