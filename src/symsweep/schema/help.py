"""``python -m symsweep.schema <env-id>`` (or ``--minari <dataset-id>``): the spaces and a schema to fill in.

Writing a schema starts with knowing what each observation and action index is. This prints
both spaces, index by index with their bounds (and, for a Dict observation, the key and entry
each flat index comes from: ``obs_2: velocity[0]``), and a YAML skeleton in which every index is
a ``scalar`` (so it is fed, untransformed) for the user to regroup into points, vectors and
angles. A Minari dataset is described from its own stored spaces, through Minari's API, so the
indices are exactly the columns ``env=minari`` reads.
"""

from __future__ import annotations

import argparse

import gymnasium as gym

from symsweep.envs.gymnasium_sim import make_env
from symsweep.envs.spaces import Layout, layout


def describe(space: gym.Space, prefix: str, where: str = "space") -> list[str]:
    flat = layout(space, where)
    named = isinstance(space, gym.spaces.Dict)
    return [f"  {prefix}_{i}: {bounds}" + (f"  ({label})" if named else "")
            for i, (bounds, label) in enumerate(zip(flat.bounds(), flat.labels(), strict=True))]


def skeleton(name: str, obs: Layout, act: Layout) -> str:
    lines = [
        f"# Schema for {name}: regroup indices into point / vector / angle / ... fields.",
        "# Kinds: point, vector, axial, angle, relative_angle, angular_rate, scalar.",
        "schema:",
        "  frame: {dim: 2d, axes: [x, y]}   # 1d, 2d or 3d; add bounds and anchor for translations",
        "  fields:",
    ]
    named = isinstance(obs.space, gym.spaces.Dict)
    lines += [f"    obs_{i}: {{kind: scalar, obs: [{i}]}}" + (f"   # {label}" if named else "")
              for i, label in enumerate(obs.labels())]
    if isinstance(act.space, gym.spaces.Box):
        lines += [f"    action_{j}: {{kind: scalar, action: [{j}], feed: false}}" for j in range(act.size)]
    return "\n".join(lines) + "\n"


def _print(name: str, header: list[str], obs: gym.Space, act: gym.Space) -> None:
    print("\n".join(f"# {line}" for line in [name, *header]))
    print(f"# observation space: {obs}")
    print("\n".join("#" + line for line in describe(obs, "obs", name)))
    print(f"# action space: {act}")
    print("\n".join("#" + line for line in describe(act, "action", name)))
    print(skeleton(name, layout(obs, name), layout(act, name)), end="")


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m symsweep.schema", description=__doc__.splitlines()[0])
    ap.add_argument("env_id", nargs="?", help="a registered gymnasium ID, e.g. MountainCarContinuous-v0")
    ap.add_argument("--import", dest="imports", action="append", default=[], help="package that registers the env")
    ap.add_argument("--minari", metavar="DATASET_ID", help="a local Minari dataset instead, e.g. D4RL/door/human-v2")
    args = ap.parse_args(argv)
    if (args.env_id is None) == (args.minari is None):
        ap.error("give a gymnasium env ID or --minari <dataset-id>, one of the two")
    if args.minari:
        # local: Minari is an optional extra; the gymnasium path must work without it
        from symsweep.data.minari_store import env_spec_id, open_dataset

        dataset = open_dataset(args.minari)
        env = env_spec_id(dataset)
        header = [f"Minari dataset: {dataset.total_episodes} episodes, {dataset.total_steps} steps, "
                  f"written by Minari {dataset.minari_version}",
                  f"recorded from {env} (test=interventional|replay can recover it)" if env else
                  "no environment spec: only test=observational"]
        _print(f"Minari dataset {args.minari!r}", header, dataset.observation_space, dataset.action_space)
        return 0
    env = make_env(args.env_id, imports=tuple(args.imports))
    _print(args.env_id, [], env.observation_space, env.action_space)
    env.close()
    return 0
