"""``python -m symsweep.data.record_minari``: record a gymnasium env's random-policy episodes as a Minari dataset.

This is how the Minari worked example and the test suite get datasets whose answer is known:
the random policy of ``conf/policy/random.yaml`` (isotropic Gaussian actions of scale
``--std``, clipped to the action bounds, as :class:`~symsweep.policies.random.GaussianPolicy`
draws them), so that an interventional test with ``policy=random`` closes the loop with the
same policy that made the data. ``--parquet`` also writes the same episodes as a Parquet file
in ``env=parquet``'s layout (``traj_id``, ``obs_<i>``, ``action_<j>``, T rows per episode), for
comparing the two readers. ``--dict position=0 velocity=1`` records through
:class:`~symsweep.envs.dict_obs.DictObservation`, for a dataset of Dict observations.

The dataset is written with ``minari.create_dataset_from_buffers``, which, unlike Minari's
``DataCollector``, does not need jax.
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from symsweep.data.minari_store import check_id, minari_module
from symsweep.envs.dict_obs import DictObservation
from symsweep.envs.spaces import layout
from symsweep.util.errors import ConfigError


def _episode(env: gym.Env, seed: int, std: float, rng: np.random.Generator) -> tuple[list, np.ndarray, dict]:
    obs, _ = env.reset(seed=seed)
    box = env.action_space
    observations, actions, rewards, terminations, truncations = [obs], [], [], [], []
    while True:
        a = np.clip(rng.standard_normal(box.shape) * std, box.low, box.high).astype(box.dtype)
        obs, reward, terminated, truncated, _ = env.step(a)
        observations.append(obs)
        actions.append(a)
        rewards.append(float(reward))
        terminations.append(bool(terminated))
        truncations.append(bool(truncated))
        if terminated or truncated:
            break
    return observations, np.stack(actions), {"rewards": rewards, "terminations": terminations,
                                             "truncations": truncations}


def _stack(observations: list) -> Any:
    if isinstance(observations[0], dict):
        return {k: np.stack([o[k] for o in observations]) for k in observations[0]}
    return np.stack(observations)


def record(dataset_id: str, env_id: str, episodes: int, max_steps: int, seed: int = 0, std: float = 2.0,
           dict_keys: dict[str, list[int]] | None = None, parquet: Path | None = None) -> Any:
    """Record ``episodes`` random-policy episodes of ``env_id`` (at most ``max_steps`` steps each)."""
    minari = minari_module()
    check_id(dataset_id)
    from minari.data_collector import (
        EpisodeBuffer,  # local: an optional dependency, checked just above
    )

    env = gym.make(env_id, max_episode_steps=max_steps)
    if dict_keys:
        env = DictObservation(env, keys=dict_keys)
    if not isinstance(env.action_space, gym.spaces.Box):
        raise ConfigError(f"record: env {env_id!r} has {env.action_space} actions; it records Gaussian Box actions")
    rng = np.random.default_rng(seed)
    seeds = rng.integers(0, 2**31 - 1, size=episodes)
    buffers, flat = [], []
    obs_layout = layout(env.observation_space, f"env {env_id!r}")
    for i, s in enumerate(seeds):
        observations, actions, rest = _episode(env, int(s), std, rng)
        buffers.append(EpisodeBuffer(id=i, observations=_stack(observations), actions=actions, **rest))
        if parquet is not None:
            flat.append((obs_layout.flatten(_stack(observations), len(observations))[:-1], actions.reshape(len(actions), -1)))
    with warnings.catch_warnings():  # the author / permalink / description reminders
        warnings.simplefilter("ignore", UserWarning)
        dataset = minari.create_dataset_from_buffers(dataset_id, buffers, env=env, algorithm_name=f"gaussian(std={std})")
    env.close()
    if parquet is not None:
        _write_parquet(parquet, flat)
    return dataset


def _write_parquet(path: Path, episodes: list[tuple[np.ndarray, np.ndarray]]) -> None:
    """The episodes as ``env=parquet`` reads them: T rows each, final observation dropped."""
    lengths = [len(o) for o, _ in episodes]
    obs = np.concatenate([o for o, _ in episodes])
    act = np.concatenate([a for _, a in episodes])
    table = {"traj_id": np.repeat(np.arange(len(episodes)), lengths)}
    table |= {f"obs_{i}": obs[:, i] for i in range(obs.shape[1])}
    table |= {f"action_{j}": act[:, j] for j in range(act.shape[1])}
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.table(table), path)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m symsweep.data.record_minari", description=__doc__.splitlines()[0])
    ap.add_argument("--env", required=True, help="a gymnasium ID with Box actions, e.g. MountainCarContinuous-v0")
    ap.add_argument("--id", required=True, help="the Minari dataset ID to write, e.g. symsweep/mountain-car-random-v0")
    ap.add_argument("--episodes", type=int, default=4000)
    ap.add_argument("--max-steps", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--std", type=float, default=2.0, help="the Gaussian actions' scale (conf/policy/random.yaml: 2.0)")
    ap.add_argument("--dict", nargs="+", metavar="KEY=I[,J...]", help="observe through a Dict of these index groups")
    ap.add_argument("--parquet", type=Path, help="also write the episodes here, in env=parquet's layout")
    args = ap.parse_args(argv)
    keys = None
    if args.dict:
        keys = {}
        for item in args.dict:
            key, sep, idx = item.partition("=")
            if not sep or not idx:
                raise ConfigError(f"--dict {item!r}: write KEY=I[,J...], e.g. position=0")
            keys[key] = [int(i) for i in idx.split(",")]
    dataset = record(args.id, args.env, args.episodes, args.max_steps, args.seed, args.std, keys, args.parquet)
    print(f"{args.id}: {dataset.total_episodes} episodes, {dataset.total_steps} steps")
    return 0


if __name__ == "__main__":
    import sys

    from symsweep.util.cli import run

    run(main, sys.argv[1:])
