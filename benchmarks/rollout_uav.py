"""UAV rollout throughput: the batched simulator against a one-env-at-a-time gymnasium loop.

All sides run the same physics (`symsweep.envs.uav_wind.UAVWindSim`). The batched sides go
through symsweep's real rollout code, with the random policy and the recording of every row:
one process (`symsweep.stages.simulate.simulate`, one batch of ``--batch``), and the rollout
stage's process pool (`symsweep.stages.rollout.rollout`, the same ``--batch`` trajectories
cut into one batch per worker; the pool is started once, before the rounds, as a rollout of
many batches pays its start once). The gymnasium side is `gymnasium.make("symsweep/UAVWind-v0")`,
one vehicle and one `step` call at a time. They are measured interleaved in one run, because
the machine is shared and absolute times drift; the ratios are what to read. The script also
projects the time of a paper-scale rollout (164k random trajectories of ~600 control steps).

    python benchmarks/rollout_uav.py [--batch 10000 --steps 100 --gym-steps 2000 --repeats 3 --workers 2]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import gymnasium as gym
import numpy as np

import symsweep.envs  # noqa: F401 - registers symsweep/UAVWind-v0
from symsweep.envs.uav_wind import UAVWindSim
from symsweep.policies.random import GaussianPolicy
from symsweep.stages.simulate import simulate
from symsweep.stages.workers import rollout, rollout_pool
from symsweep.sweep.systems import system

STD = [3.0, 3.0, 1.0, 0.5]
ALTITUDE = (400.0, 500.0)  # high enough not to land


def env_cfg(steps: int) -> dict:
    sim = {
        "_target_": "symsweep.envs.uav_wind.UAVWindSim",
        "substeps": 1,
        "horizon": steps,
        "altitude": list(ALTITUDE),
    }
    return {"name": "uav_wind", "sim": sim}


POLICY_CFG = {
    "name": "random",
    "agent": {"_target_": "symsweep.policies.random.GaussianPolicy", "std": STD},
}


def batched(batch: int, steps: int) -> float:
    sim = UAVWindSim(substeps=1, horizon=steps, altitude=ALTITUDE)
    policy = GaussianPolicy(sim, std=STD)
    t0 = time.perf_counter()
    trajs = simulate(sim, policy, batch, np.random.default_rng(0), batch=batch)
    elapsed = time.perf_counter() - t0
    return trajs.n_rows / elapsed


def pooled(pool, workers: int, batch: int, steps: int) -> float:
    t0 = time.perf_counter()
    out = rollout(
        system(env_cfg(steps), POLICY_CFG),
        batch,
        0,
        batch=-(-batch // workers),
        workers=workers,
        metrics=False,
        pool=pool,
    )
    elapsed = time.perf_counter() - t0
    assert len(set(out.batch_pids)) == workers, (
        f"batches ran in {len(set(out.batch_pids))} processes, not {workers}"
    )
    return out.trajs.n_rows / elapsed


def one_at_a_time(steps: int) -> float:
    env = gym.make("symsweep/UAVWind-v0", substeps=1, altitude=ALTITUDE)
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
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    print(
        f"{os.cpu_count()} CPU(s); load average {os.getloadavg()[0]:.2f} (other processes share these cores)"
    )
    t0 = time.perf_counter()
    pool = rollout_pool(args.workers)
    # Start every worker (each imports symsweep), and let each build its sim once.
    rollout(
        system(env_cfg(args.steps), POLICY_CFG),
        2 * args.workers,
        0,
        batch=2,
        workers=args.workers,
        pool=pool,
    )
    print(
        f"pool of {args.workers} worker processes started in {time.perf_counter() - t0:.1f} s (paid once per rollout)"
    )
    single, multi, slow = [], [], []
    try:
        for i in range(args.repeats):
            single.append(batched(args.batch, args.steps))
            multi.append(pooled(pool, args.workers, args.batch, args.steps))
            slow.append(one_at_a_time(args.gym_steps))
            print(
                f"round {i + 1}: batched {single[-1]:>11,.0f}   {args.workers} workers {multi[-1]:>11,.0f}   "
                f"gymnasium loop {slow[-1]:>7,.0f} env-steps/s"
            )
    finally:
        pool.shutdown()
    f1, f2, s = statistics.median(single), statistics.median(multi), statistics.median(slow)
    print(
        f"batched rollout, 1 process (batch {args.batch:,}):          {f1:>11,.0f} env-steps/s (median)"
    )
    print(
        f"batched rollout, {args.workers} workers ({args.workers} x {-(-args.batch // args.workers):,}):"
        f"{'':>12}{f2:>11,.0f} env-steps/s (median; target >= 2,000,000)"
    )
    print(f"one-env gymnasium loop:                            {s:>11,.0f} env-steps/s (median)")
    paper = 164_000 * 600
    print(
        f"paper-scale rollout (164k x 600 steps): {paper / f1 / 60:.1f} min in 1 process, "
        f"{paper / f2 / 60:.1f} min with {args.workers} workers"
    )
    print(
        f"ratio to the gymnasium loop: {f1 / s:.0f}x (1 process), {f2 / s:.0f}x ({args.workers} workers)"
    )


if __name__ == "__main__":
    main()
