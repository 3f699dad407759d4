"""UAV rollout throughput: the batched simulator against a one-env-at-a-time gymnasium loop.

Both sides run the same physics (`symsweep.envs.uav_wind.UAVWindSim`): the batched side through
symsweep's real rollout loop (`symsweep.stages.rollout.simulate`, with the random policy and
the recording of every row), the other through `gymnasium.make("symsweep/UAVWind-v0")`, one
vehicle and one `step` call at a time. They are measured interleaved in one run, because the
machine is shared and absolute times drift; the ratio is what to read. The script also
projects the time of a paper-scale rollout (164k random trajectories of ~600 control steps).

    python benchmarks/rollout_uav.py [--batch 10000 --steps 100 --gym-steps 2000 --repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np

import symsweep.envs  # noqa: F401 - registers symsweep/UAVWind-v0
from symsweep.envs.uav_wind import UAVWindSim
from symsweep.policies.random import GaussianPolicy
from symsweep.stages.rollout import simulate


def batched(batch: int, steps: int) -> float:
    sim = UAVWindSim(substeps=1, horizon=steps, altitude=(400.0, 500.0))  # high enough not to land
    policy = GaussianPolicy(sim, std=[3.0, 3.0, 1.0, 0.5])
    t0 = time.perf_counter()
    trajs = simulate(sim, policy, batch, np.random.default_rng(0), batch=batch)
    elapsed = time.perf_counter() - t0
    return trajs.n_rows / elapsed


def one_at_a_time(steps: int) -> float:
    env = gym.make("symsweep/UAVWind-v0", substeps=1, altitude=(400.0, 500.0))
    env.reset(seed=0)
    env.action_space.seed(0)
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=10_000)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--gym-steps", type=int, default=2_000)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    fast, slow = [], []
    for i in range(args.repeats):
        fast.append(batched(args.batch, args.steps))
        slow.append(one_at_a_time(args.gym_steps))
        print(f"round {i + 1}: batched {fast[-1]:>12,.0f} env-steps/s   gymnasium loop {slow[-1]:>10,.0f} env-steps/s")
    f, s = statistics.median(fast), statistics.median(slow)
    print(f"batched rollout (batch {args.batch:,}): {f:,.0f} env-steps/s (median; target >= 2,000,000)")
    print(f"one-env gymnasium loop:            {s:,.0f} env-steps/s (median)")
    paper = 164_000 * 600
    print(f"paper-scale rollout (164k x 600 steps) at this rate: {paper / f / 60:.1f} min")
    print(f"ratio: {f / s:.0f}x")


if __name__ == "__main__":
    main()
