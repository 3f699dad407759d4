"""Billiard: point masses in a square box with elastic walls, the exact-symmetry oracle.

Description: ``BilliardSim``, a batch of independent point masses in the box [-L, L]^2 with
    elastic walls, pushed by the action forces, with optional gravity along -y.
Action space: a force (fx, fy) per ball, clipped to ``+-max_force``.
Observation space: position and velocity per ball (x, y, vx, vy).
Rewards: none (the default zero); billiard is a symmetry oracle, not a task.
Starting state: positions uniform in a disc of radius ``init_radius``, isotropic Gaussian
    velocities.
Episode end: after ``horizon`` steps.

See docs/billiard.md for the scene, its symmetries and the sweep's findings.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symsweep.envs.base import BatchedSim


@dataclass
class BilliardState:
    pos: np.ndarray  # (n, balls, 2)
    vel: np.ndarray  # (n, balls, 2)


class BilliardSim(BatchedSim):
    def __init__(
        self,
        n_balls: int = 1,
        half_width: float = 1.0,
        dt: float = 0.05,
        horizon: int = 64,
        init_radius: float = 0.5,
        speed_std: float = 0.7,
        gravity: float = 0.0,
        mass: float = 1.0,
        max_force: float = 5.0,
    ) -> None:
        if init_radius > half_width:
            raise ValueError("init_radius must fit inside the box")
        self.n_balls, self.L, self.dt, self.horizon = n_balls, half_width, dt, horizon
        self.init_radius, self.speed_std, self.gravity, self.mass = init_radius, speed_std, gravity, mass
        self.state_columns = tuple(
            c for i in range(n_balls) for c in (f"x{i}", f"y{i}", f"vx{i}", f"vy{i}")
        )
        self.action_columns = tuple(c for i in range(n_balls) for c in (f"fx{i}", f"fy{i}"))
        self.action_high = np.full(2 * n_balls, max_force, dtype=np.float32)
        self.action_low = -self.action_high

    def reset(self, n: int, rng: np.random.Generator) -> BilliardState:
        # Uniform in a disc (sqrt for area-uniform radius) and isotropic Gaussian velocity:
        # both distributions are invariant under every rotation and reflection.
        r = self.init_radius * np.sqrt(rng.uniform(size=(n, self.n_balls)))
        phi = rng.uniform(-np.pi, np.pi, size=(n, self.n_balls))
        pos = np.stack([r * np.cos(phi), r * np.sin(phi)], axis=-1)
        vel = rng.normal(scale=self.speed_std, size=(n, self.n_balls, 2))
        return BilliardState(pos=pos, vel=vel)

    def reset_to(self, obs: np.ndarray, rng: np.random.Generator) -> BilliardState:
        """Balls at the observed positions and velocities; there is nothing hidden.

        A position outside the box (a translated start) is folded back in by the walls' own
        rule, as a step would fold it, so the state observes differently from that row.
        """
        obs = np.asarray(obs, dtype=float).reshape(-1, self.n_balls, 4)
        pos, vel = reflect_into_box(obs[..., :2], obs[..., 2:], self.L)
        return BilliardState(pos=pos, vel=vel)

    def step(self, state: BilliardState, action: np.ndarray) -> BilliardState:
        force = np.clip(action, self.action_low, self.action_high).reshape(-1, self.n_balls, 2)
        acc = force / self.mass
        if self.gravity:
            acc = acc + np.array([0.0, -self.gravity])
        vel = state.vel + acc * self.dt
        pos = state.pos + vel * self.dt
        pos, vel = reflect_into_box(pos, vel, self.L)
        return BilliardState(pos=pos, vel=vel)

    def observe(self, state: BilliardState) -> np.ndarray:
        return np.concatenate([state.pos, state.vel], axis=-1).reshape(state.pos.shape[0], -1)


def reflect_into_box(pos: np.ndarray, vel: np.ndarray, L: float) -> tuple[np.ndarray, np.ndarray]:
    """Fold positions back into [-L, L] with elastic bounces, however far they overshot."""
    pos, vel = pos.copy(), vel.copy()
    while True:
        hi, lo = pos > L, pos < -L
        if not (hi.any() or lo.any()):
            return pos, vel
        pos = np.where(hi, 2 * L - pos, np.where(lo, -2 * L - pos, pos))
        vel = np.where(hi | lo, -vel, vel)
