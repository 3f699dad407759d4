"""``python -m symsweep.schema <env-id>``: an environment's spaces and a schema to fill in.

Writing a schema starts with knowing what each observation and action index is. This prints
both spaces, index by index with their bounds, and a YAML skeleton in which every index is a
``scalar`` (so it is fed, untransformed) for the user to regroup into points, vectors and
angles.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

from symsweep.envs.gymnasium_sim import flat_size, make_env


def describe(space: gym.Space, prefix: str) -> list[str]:
    if isinstance(space, gym.spaces.Discrete):
        return [f"  {prefix}_0: Discrete({space.n})"]
    low, high = np.ravel(space.low), np.ravel(space.high)
    return [f"  {prefix}_{i}: [{low[i]:.4g}, {high[i]:.4g}]" for i in range(flat_size(space))]


def skeleton(env_id: str, obs: gym.Space, act: gym.Space) -> str:
    lines = [
        f"# Schema for {env_id}: regroup indices into point / vector / angle / ... fields.",
        "# Kinds: point, vector, axial, angle, relative_angle, angular_rate, scalar.",
        "schema:",
        "  frame: {dim: 2d, axes: [x, y]}   # 1d, 2d or 3d; add bounds and anchor for translations",
        "  fields:",
    ]
    lines += [f"    obs_{i}: {{kind: scalar, obs: [{i}]}}" for i in range(flat_size(obs))]
    if isinstance(act, gym.spaces.Box):
        lines += [f"    action_{j}: {{kind: scalar, action: [{j}], feed: false}}" for j in range(flat_size(act))]
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m symsweep.schema", description=__doc__.splitlines()[0])
    ap.add_argument("env_id", help="a registered gymnasium ID, e.g. MountainCarContinuous-v0")
    ap.add_argument("--import", dest="imports", action="append", default=[], help="package that registers the env")
    args = ap.parse_args(argv)
    env = make_env(args.env_id, imports=tuple(args.imports))
    print(f"# {args.env_id}")
    print(f"# observation space: {env.observation_space}")
    print("\n".join("#" + line for line in describe(env.observation_space, "obs")))
    print(f"# action space: {env.action_space}")
    print("\n".join("#" + line for line in describe(env.action_space, "action")))
    print(skeleton(args.env_id, env.observation_space, env.action_space), end="")
    env.close()
    return 0
