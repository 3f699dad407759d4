"""A scripted pushing controller for the pusher: the demonstrator the RL policies start from.

Pushing a ball with a torque-driven arm is hard to discover by trial and error: from scratch,
PPO and SAC learnt to reach the ball but not to push it anywhere in particular (20-minute runs
on an earlier, livelier ball ended no closer than random; 5-minute probes on this one fared no
better). So training starts from demonstrations: this
controller's actions are cloned into the SB3 policy (``pretrain`` in ``stages/train_policy``)
and PPO then fine-tunes that policy on the task's reward, the usual "RL from demonstrations".

The controller works in the plane, in the frame of the push:

1. ``u``, the unit vector from the ball to the target, defines "behind the ball" (``-u``).
2. Away from behind, the fingertip circles the ball at a safe radius, a bounded step of angle
   at a time, towards the pre-push point ``ball - u (r + link_radius + margin)``; close to
   that side it goes to the pre-push point itself.
3. Behind the ball it pushes: its goal is a point ``push`` beyond the ball's centre along ``u``.
4. Within ``stop`` of the target it backs off, so a ball that rolls to a stop is not pushed on.

Goals become joint targets by two-link inverse kinematics. Far from the ball the elbow takes
whichever of its two solutions keeps the elbow further from the ball (so the forearm does not
sweep through it); near the ball it stays on its current side, so it never flips mid-push. A
joint PD law, clipped to the torque limit, tracks the targets.

Symmetry. Every decision is made from distances, angles between vectors and the sign of the
elbow angle, so the controller is equivariant under every rotation about the base and every
reflection: it never prefers a direction of its own, and a policy that does has learnt it.
"""

from __future__ import annotations

import numpy as np

from symsweep.envs.pusher import PusherSim
from symsweep.policies.base import Policy
from symsweep.schema.fields import wrap_angle


class PushExpert(Policy):
    def __init__(
        self,
        sim: PusherSim,
        kp: float = 0.7,
        kd: float = 0.15,
        margin: float = 0.015,
        orbit: float = 0.02,
        orbit_step: float = 0.8,
        cone: float = 0.6,
        push: float = 0.03,
        stop: float = 0.025,
        elbow_free: float = 0.1,
    ) -> None:
        """Gains are in N m per rad and N m s per rad; lengths in m; angles in rad."""
        if not isinstance(sim, PusherSim):
            raise TypeError(f"PushExpert drives the pusher (PusherSim), not {type(sim).__name__}")
        super().__init__(sim)
        self.kp, self.kd = float(kp), float(kd)
        self.margin, self.orbit, self.orbit_step, self.cone = float(margin), float(orbit), float(orbit_step), float(cone)
        self.push, self.stop, self.elbow_free = float(push), float(stop), float(elbow_free)

    def act(self, obs: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
        """Torques (n, 2) for pusher states (n, 13); deterministic, so ``rng`` is unused."""
        q1, q2, dq = obs[:, 0], obs[:, 1], obs[:, 2:4]
        tip, ball, radius, target = obs[:, 4:6], obs[:, 6:8], obs[:, 10:11], obs[:, 11:13]
        to_target = target - ball
        dist = np.linalg.norm(to_target, axis=1, keepdims=True)
        u = to_target / np.maximum(dist, 1e-9)
        perp = np.concatenate([-u[:, 1:], u[:, :1]], axis=1)
        contact = radius + self.sim.link_radius  # tip-to-centre distance when touching
        rel = tip - ball
        # Angle of the tip around the ball, measured from u: 0 in front, pi directly behind.
        around = np.arctan2(np.sum(rel * perp, axis=1, keepdims=True), np.sum(rel * u, axis=1, keepdims=True))
        off_behind = np.abs(wrap_angle(around - np.pi))
        near = np.linalg.norm(rel, axis=1, keepdims=True)
        ring = contact + self.margin + self.orbit
        pushing = (off_behind < 0.35) & (near < ring + self.margin)
        step = np.clip(wrap_angle(np.pi - around), -self.orbit_step, self.orbit_step)
        circling = ball + ring * (np.cos(around + step) * u + np.sin(around + step) * perp)
        pre_push = ball - u * (contact + self.margin)
        goal = np.where(off_behind < self.cone, pre_push, circling)
        goal = np.where(pushing, ball + u * np.minimum(self.push, dist), goal)
        goal = np.where(dist < self.stop, tip - u * 0.01, goal)
        q1_goal, q2_goal = self._inverse_kinematics(goal, q2, ball, free=near[:, 0] > self.elbow_free)
        err = np.stack([wrap_angle(q1_goal - q1), wrap_angle(q2_goal - q2)], axis=1)
        return np.clip(self.kp * err - self.kd * dq, self.sim.action_low, self.sim.action_high)

    def _inverse_kinematics(
        self, goal: np.ndarray, q2_now: np.ndarray, ball: np.ndarray, free: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles that put the tip at ``goal`` (clamped into the arm's reach).

        Where ``free``, the elbow solution further from the ball; elsewhere the current side.
        """
        l1, l2 = self.sim.link_lengths
        norm = np.linalg.norm(goal, axis=1)
        reach = np.clip(norm, 1e-4, l1 + l2 - 1e-3)
        g = goal * (reach / np.maximum(norm, 1e-9))[:, None]
        cos_elbow = np.clip((reach**2 - l1**2 - l2**2) / (2.0 * l1 * l2), -1.0, 1.0)
        heading = np.arctan2(g[:, 1], g[:, 0])
        sols = []
        for side in (1.0, -1.0):
            q2 = side * np.arccos(cos_elbow)
            q1 = heading - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
            elbow = l1 * np.stack([np.cos(q1), np.sin(q1)], axis=1)
            sols.append((q1, q2, np.linalg.norm(elbow - ball, axis=1)))
        (q1a, q2a, da), (q1b, q2b, db) = sols
        first = np.where(free, da >= db, q2_now >= 0)
        return np.where(first, q1a, q1b), np.where(first, q2a, q2b)
