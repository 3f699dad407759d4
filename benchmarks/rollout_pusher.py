"""Pusher rollout throughput: symsweep's rollout loop against bare PyBullet stepping.

All sides step the same scenes (`symsweep.envs.pusher.PusherSim`: one PyBullet client per copy,
``substeps`` physics steps per env step) in one process, on one core. The loop side is
symsweep's real rollout (`symsweep.stages.rollout.simulate` with the random Gaussian policy:
episode resets with a new ball, torques, reading the state back, the policy, recording every
row). The bare sides call nothing but ``stepSimulation``, ``substeps`` times per env step and
client, on the clients the loop side built:

* "held": the clients as the rollout left them. With the default motor actuation the joint
  motors keep applying their last torques, so the solver has the same rows as in the rollout.
* "passive": the motors switched off first, so the arm coasts. This is the cheapest physics
  the scene has, and the stricter baseline: a velocity motor costs the solver more than a
  TORQUE_CONTROL torque, and this ratio charges that to the loop as well.

The ratio is the share of the time the physics engine gets; the rest is per-step Python
overhead. The sides are measured interleaved, because the machine is shared and absolute
rates drift; read the ratios.

    python benchmarks/rollout_pusher.py [--batch 64 --steps 100 --rounds 5 --actuation motor]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import pybullet as p

from symsweep.envs.pusher import PusherSim
from symsweep.policies.random import GaussianPolicy
from symsweep.stages.simulate import simulate


def rollout_rate(sim: PusherSim, policy: GaussianPolicy, batch: int, seed: int) -> float:
    """Env-steps per second of the real rollout loop, one batch of episodes."""
    t0 = time.perf_counter()
    trajs = simulate(sim, policy, batch, np.random.default_rng(seed), batch=batch)
    return trajs.n_rows / (time.perf_counter() - t0)


def bare_rate(sim: PusherSim, batch: int, steps: int, passive: bool) -> float:
    """Env-steps per second of bare ``stepSimulation`` calls on the same clients."""
    clients = sim._clients[:batch]
    if passive:
        for c in clients:
            p.setJointMotorControlArray(
                c.arm, (0, 1), p.VELOCITY_CONTROL, forces=[0.0, 0.0], physicsClientId=c.cid
            )
    cids = [c.cid for c in clients]
    step = p.stepSimulation
    substeps = range(sim.substeps)
    t0 = time.perf_counter()
    for _ in range(steps):
        for cid in cids:
            for _ in substeps:
                step(physicsClientId=cid)
    return batch * steps / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=64, help="copies (clients); at most max_batch")
    ap.add_argument("--steps", type=int, default=100, help="episode length (the sim's horizon)")
    ap.add_argument("--substeps", type=int, default=10)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--std", type=float, default=0.5, help="Gaussian policy scale, in N m")
    ap.add_argument(
        "--actuation",
        choices=["motor", "torque"],
        default="motor",
        help="motor: one PyBullet call per env step (default); torque: TORQUE_CONTROL per substep",
    )
    args = ap.parse_args()
    sim = PusherSim(
        horizon=args.steps,
        substeps=args.substeps,
        max_batch=max(64, args.batch),
        actuation=args.actuation,
    )
    policy = GaussianPolicy(sim, std=args.std)
    t0 = time.perf_counter()
    simulate(sim, policy, args.batch, np.random.default_rng(0), batch=args.batch)  # builds clients
    print(
        f"warm-up (connect, build {args.batch} clients, one batch): {time.perf_counter() - t0:.1f} s"
    )
    loop, held, passive = [], [], []
    for i in range(args.rounds):
        loop.append(rollout_rate(sim, policy, args.batch, seed=i + 1))
        held.append(bare_rate(sim, args.batch, args.steps, passive=False))
        passive.append(bare_rate(sim, args.batch, args.steps, passive=True))
        print(
            f"round {i + 1}: rollout loop {loop[-1]:>7,.0f}   bare held {held[-1]:>7,.0f}   "
            f"bare passive {passive[-1]:>7,.0f} env-steps/s   "
            f"ratios {loop[-1] / held[-1]:.2f} / {loop[-1] / passive[-1]:.2f}"
        )
    f, h, q = (statistics.median(x) for x in (loop, held, passive))
    print(
        f"rollout loop (simulate, batch {args.batch}, {args.substeps} substeps, "
        f"{args.actuation} actuation): {f:,.0f} env-steps/s (median)"
    )
    print(f"bare stepSimulation, motors held:  {h:,.0f} env-steps/s (median); ratio {f / h:.2f}")
    print(f"bare stepSimulation, motors off:   {q:,.0f} env-steps/s (median); ratio {f / q:.2f}")
    print("target: ratio >= 0.70")
    sim.close()


if __name__ == "__main__":
    main()
