"""Billiard: point masses in a square box with elastic walls, the exact-symmetry oracle.

Description: ``BilliardSim``, a batch of independent point masses in the box [-L, L]^2 with
    elastic walls, pushed by the action forces, with optional gravity along -y.
Action space: a force (fx, fy) per ball, clipped to ``+-max_force``.
Observation space: position and velocity per ball (x, y, vx, vy).
Rewards: none (the default zero); billiard is a symmetry oracle, not a task.
Starting state: positions uniform in a disc of radius ``init_radius``, isotropic Gaussian
    velocities.
Episode end: after ``horizon`` steps.

``frame_deg`` records everything in a camera frame turned by that angle from the box's
(counter-clockwise): observations are turned into it, and the actions a policy gives in it are
turned back before they act. The physics is the same; only the frame the data are written in
moves, so the mirror lines of the box lie at ``frame_deg + k * 45`` degrees in the data
(docs/search.md: the search has to find them without being told).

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
        frame_deg: float = 0.0,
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
        c, s = np.cos(np.deg2rad(frame_deg)), np.sin(np.deg2rad(frame_deg))
        #: box frame -> recorded frame (v_rec = v_box @ turn.T); the identity when frame_deg = 0
        self.turn = np.array([[c, -s], [s, c]])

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
        # Recorded frame -> box frame: v_box = v_rec @ turn.
        pos, vel = reflect_into_box(obs[..., :2] @ self.turn, obs[..., 2:] @ self.turn, self.L)
        return BilliardState(pos=pos, vel=vel)

    def step(self, state: BilliardState, action: np.ndarray) -> BilliardState:
        # The action is a force in the recorded frame: turned into the box's before it is clipped.
        force = np.asarray(action, dtype=float).reshape(-1, self.n_balls, 2) @ self.turn
        force = np.clip(force, -self.action_high[:2], self.action_high[:2])
        acc = force / self.mass
        if self.gravity:
            acc = acc + np.array([0.0, -self.gravity])
        vel = state.vel + acc * self.dt
        pos = state.pos + vel * self.dt
        pos, vel = reflect_into_box(pos, vel, self.L)
        return BilliardState(pos=pos, vel=vel)

    def observe(self, state: BilliardState) -> np.ndarray:
        pos, vel = state.pos @ self.turn.T, state.vel @ self.turn.T
        return np.concatenate([pos, vel], axis=-1).reshape(state.pos.shape[0], -1)


def reflect_into_box(pos: np.ndarray, vel: np.ndarray, L: float) -> tuple[np.ndarray, np.ndarray]:
    """Fold positions back into [-L, L] with elastic bounces, however far they overshot."""
    pos, vel = pos.copy(), vel.copy()
    while True:
        hi, lo = pos > L, pos < -L
        if not (hi.any() or lo.any()):
            return pos, vel
        pos = np.where(hi, 2 * L - pos, np.where(lo, -2 * L - pos, pos))
        vel = np.where(hi | lo, -vel, vel)
