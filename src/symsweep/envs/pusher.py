"""Pusher: a planar two-link arm pushes a ball of random size to a target, in PyBullet.

Description: ``PusherSim``, the paper's pusher robot with real contacts in a square pen, one
    PyBullet DIRECT client per copy of the batch, built so that it keeps D4 to rounding.
Action space: the base and elbow torques ``tau1``, ``tau2`` in N m, clipped to ``+-max_torque``.
Observation space: the 13 ``STATE_COLUMNS`` (joint angles and rates, fingertip, ball position,
    velocity and radius, target).
Rewards: ball progress to the target, fingertip progress to the ball, minus a torque cost.
Starting state: invariant under every rotation about z and every reflection.
Episode end: always at ``horizon``; success (ball near the target) is read at the end.

See docs/pusher.md for the scene, its symmetries and the sweep's findings.
"""

from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass

import numpy as np
import pybullet as p

from symsweep.envs.base import BatchedSim
from symsweep.schema.fields import wrap_angle

STATE_COLUMNS = (
    "q1", "q2", "dq1", "dq2", "tip_x", "tip_y",
    "ball_x", "ball_y", "ball_vx", "ball_vy", "ball_r", "target_x", "target_y",
)  # fmt: skip
_Q1, _Q2, _DQ1, _DQ2, _TIP, _BALL, _R, _TARGET = 0, 1, 2, 3, 4, 6, 10, 11
_JOINTS = (0, 1)
_UNREACHABLE = 1e4  # rad/s, far above any joint speed (PyBullet caps them at 100)


@dataclass
class PusherState:
    """The observation after the last reset or step, and which version of the clients it is.

    ``obs`` is read-only: it is also where the next step takes the radius and target from.
    """

    obs: np.ndarray  # (n, 13) float64, columns in STATE_COLUMNS order
    version: int
    owner: int = 0  # id() of the sim that made it


@dataclass
class _Client:
    cid: int
    arm: int
    ball: int = -1
    episodes: int = 0


class PusherSim(BatchedSim):
    """``n`` pushers, one PyBullet client each; see the module docstring for the scene.

    Lengths are in m, masses in kg, torques in N m. Friction and restitution coefficients are
    per body; Bullet multiplies the two bodies' values at a contact (the floor's friction is
    1, so ``ball_friction`` is the ball-floor coefficient).
    """

    state_columns = STATE_COLUMNS
    action_columns = ("tau1", "tau2")

    def __init__(
        self,
        dt: float = 0.05,
        substeps: int = 10,
        horizon: int = 100,
        half_width: float = 0.3,
        link_lengths: tuple[float, float] = (0.12, 0.12),
        link_radius: float = 0.015,
        link_height: float = 0.03,
        link_mass: float = 1.0,
        joint_damping: float = 0.2,
        max_torque: float = 1.0,
        elbow_range: float = 2.5,
        ball_radius: tuple[float, float] = (0.02, 0.04),
        ball_density: float = 1000.0,
        ball_friction: float = 0.5,
        ball_restitution: float = 0.8,
        ball_damping: float = 0.9,
        wall_restitution: float = 1.0,
        wall_friction: float = 0.5,
        arm_friction: float = 0.5,
        arm_restitution: float = 0.0,
        start_radius: float = 0.15,
        start_clearance: float = 0.01,
        success_distance: float = 0.05,
        reward_ball: float = 10.0,
        reward_tip: float = 1.0,
        torque_cost: float = 1e-3,
        solver_iterations: int = 50,
        contact_threshold: float = 0.0,
        actuation: str = "motor",
        max_batch: int = 64,
        rebuild_every: int = 500,
    ) -> None:
        self.dt, self.substeps, self.horizon = float(dt), int(substeps), int(horizon)
        self.half_width = float(half_width)
        self.link_lengths = tuple(float(v) for v in link_lengths)
        self.link_radius, self.link_height, self.link_mass = (
            float(link_radius),
            float(link_height),
            float(link_mass),
        )
        self.joint_damping, self.max_torque, self.elbow_range = (
            float(joint_damping),
            float(max_torque),
            float(elbow_range),
        )
        self.ball_radius = tuple(float(v) for v in ball_radius)
        self.ball_density, self.ball_friction = float(ball_density), float(ball_friction)
        self.ball_restitution, self.ball_damping = float(ball_restitution), float(ball_damping)
        self.wall_restitution, self.wall_friction = float(wall_restitution), float(wall_friction)
        self.arm_friction, self.arm_restitution = float(arm_friction), float(arm_restitution)
        self.start_radius, self.start_clearance = float(start_radius), float(start_clearance)
        self.success_distance = float(success_distance)
        self.reward_ball, self.reward_tip, self.torque_cost = (
            float(reward_ball),
            float(reward_tip),
            float(torque_cost),
        )
        self.solver_iterations, self.max_batch = int(solver_iterations), int(max_batch)
        self.rebuild_every = int(rebuild_every)
        self.contact_threshold = float(contact_threshold)
        if actuation not in ("motor", "torque"):
            raise ValueError(f"actuation must be 'motor' or 'torque', got {actuation!r}")
        self.actuation = actuation
        if self.start_radius + self.ball_radius[1] >= self.half_width:
            raise ValueError(
                "start_radius + the largest ball radius must lie inside the pen (half_width)"
            )
        if not 0.0 < self.ball_radius[0] <= self.ball_radius[1]:
            raise ValueError("ball_radius must be [low, high] with 0 < low <= high")
        if sum(self.link_lengths) + self.link_radius >= self.half_width:
            raise ValueError(
                "the arm must not reach the walls: sum(link_lengths) + link_radius < half_width"
            )
        if not 0.0 < self.link_height - self.link_radius < 2.0 * self.ball_radius[0]:
            raise ValueError(
                "the links must clear the floor and be low enough to hit the smallest ball"
            )
        self.action_high = np.full(2, self.max_torque)
        self.action_low = -self.action_high
        self._clients: list[_Client] = []
        self._pid: int | None = None
        self._version = 0

    # ------------------------------------------------------------------ pickling and clients

    def __getstate__(self) -> dict:
        d = self.__dict__.copy()
        d["_clients"], d["_pid"] = [], None  # live clients belong to this process
        return d

    def __setstate__(self, d: dict) -> None:
        self.__dict__.update(d)

    def close(self) -> None:
        """Disconnect every client this process opened."""
        if self._pid == os.getpid():
            for c in self._clients:
                with contextlib.suppress(Exception):  # already gone, or the interpreter is exiting
                    p.disconnect(physicsClientId=c.cid)
        self._clients, self._pid = [], None

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.close()

    def _ensure_clients(self, n: int) -> None:
        if n > self.max_batch:
            raise ValueError(
                f"PusherSim runs at most max_batch={self.max_batch} copies at once, asked for {n}"
            )
        if self._pid != os.getpid():  # first use, or clients inherited through fork: open our own
            self._clients, self._pid = [], os.getpid()
        while len(self._clients) < n:
            self._clients.append(self._connect())

    def _connect(self) -> _Client:
        cid = p.connect(p.DIRECT)
        # Nothing is rendered; without the built-in renderer PyBullet creates bodies ~3x faster
        # (it would tessellate every new shape, and a plane takes it 25 ms).
        renderer = p.loadPlugin("tinyRendererPlugin", physicsClientId=cid)
        if renderer >= 0:
            p.unloadPlugin(renderer, physicsClientId=cid)
        return self._build(cid)

    def _build(self, cid: int) -> _Client:
        """The static scene and the arm, once per client; the ball comes with each episode.

        Every contact the ball can make has a closed form in Bullet: sphere-plane for the floor
        and the walls, sphere-capsule for the links. Boxes would go through GJK, whose iterates
        depend on the orientation of the frame and break the symmetries by up to 1e-3.
        """
        kw = {"physicsClientId": cid}
        p.setGravity(0.0, 0.0, -9.81, **kw)
        p.setPhysicsEngineParameter(
            fixedTimeStep=self.dt / self.substeps,
            numSubSteps=0,
            numSolverIterations=self.solver_iterations,
            deterministicOverlappingPairs=1,
            solverResidualThreshold=0.0,
            **kw,
        )
        floor = p.createMultiBody(
            0.0, p.createCollisionShape(p.GEOM_PLANE, planeNormal=[0, 0, 1], **kw), **kw
        )
        p.changeDynamics(floor, -1, lateralFriction=1.0, restitution=0.0, **kw)
        statics = [floor]
        L = self.half_width
        for axis in (0, 1):
            for sign in (1.0, -1.0):
                normal, pos = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
                # A half-space whose face looks into the pen.
                normal[axis], pos[axis] = -sign, sign * L
                shape = p.createCollisionShape(p.GEOM_PLANE, planeNormal=normal, **kw)
                wall = p.createMultiBody(0.0, shape, basePosition=pos, **kw)
                p.changeDynamics(
                    wall,
                    -1,
                    restitution=self.wall_restitution,
                    lateralFriction=self.wall_friction,
                    **kw,
                )
                statics.append(wall)
        (l1, l2), rc = self.link_lengths, self.link_radius
        # Capsules lie along the link's x axis: the shape's own axis is z, turned a quarter about y.
        along_x = p.getQuaternionFromEuler([0.0, np.pi / 2, 0.0])
        shapes = [
            p.createCollisionShape(
                p.GEOM_CAPSULE,
                radius=rc,
                height=ln,
                collisionFramePosition=[ln / 2, 0, 0],
                collisionFrameOrientation=along_x,
                **kw,
            )
            for ln in (l1, l2)
        ]
        arm = p.createMultiBody(
            0.0,
            -1,
            basePosition=[0.0, 0.0, self.link_height],
            linkMasses=[self.link_mass] * 2,
            linkCollisionShapeIndices=shapes,
            linkVisualShapeIndices=[-1, -1],
            linkPositions=[[0.0, 0.0, 0.0], [l1, 0.0, 0.0]],
            linkOrientations=[[0.0, 0.0, 0.0, 1.0]] * 2,
            linkInertialFramePositions=[[l1 / 2, 0.0, 0.0], [l2 / 2, 0.0, 0.0]],
            linkInertialFrameOrientations=[[0.0, 0.0, 0.0, 1.0]] * 2,
            linkParentIndices=[0, 1],
            linkJointTypes=[p.JOINT_REVOLUTE] * 2,
            linkJointAxis=[[0.0, 0.0, 1.0]] * 2,
            **kw,
        )
        p.changeDynamics(arm, -1, linearDamping=0.0, angularDamping=0.0, **kw)
        p.changeDynamics(arm, -1, activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING, **kw)
        for j in _JOINTS:
            # One setting per call: combined with others, PyBullet silently drops jointDamping.
            p.changeDynamics(arm, j, jointDamping=self.joint_damping, **kw)
            p.changeDynamics(
                arm, j, lateralFriction=self.arm_friction, restitution=self.arm_restitution, **kw
            )
            for other in statics:  # the arm clears the floor and cannot reach the walls
                p.setCollisionFilterPair(arm, other, j, -1, 0, **kw)
        # Torque control: the velocity motors PyBullet adds by default would otherwise brake the joints.
        p.setJointMotorControlArray(arm, _JOINTS, p.VELOCITY_CONTROL, forces=[0.0, 0.0], **kw)
        return _Client(cid=cid, arm=arm)

    def _pose(self, i: int, row: np.ndarray) -> None:
        """Put client ``i`` into the state ``row`` (STATE_COLUMNS order; the tip is implied)."""
        c = self._clients[i]
        if c.episodes >= self.rebuild_every:  # bound the memory that old ball shapes hold
            p.disconnect(physicsClientId=c.cid)
            c = self._clients[i] = self._connect()
        kw = {"physicsClientId": c.cid}
        p.resetJointState(c.arm, 0, float(row[_Q1]), float(row[_DQ1]), **kw)
        p.resetJointState(c.arm, 1, float(row[_Q2]), float(row[_DQ2]), **kw)
        # No torque until the first step: the last episode's motor command would otherwise linger.
        p.setJointMotorControlArray(c.arm, _JOINTS, p.VELOCITY_CONTROL, forces=[0.0, 0.0], **kw)
        if c.ball >= 0:
            p.removeBody(c.ball, **kw)
        r = float(row[_R])
        # PyBullet cannot resize a shape, so each episode gets a new ball. It also refuses to free
        # a shape once used, so _ensure_client swaps in a fresh client every `rebuild_every` balls.
        shape = p.createCollisionShape(p.GEOM_SPHERE, radius=r, **kw)
        mass = self.ball_density * 4.0 / 3.0 * np.pi * r**3
        x, y, vx, vy = (float(v) for v in row[_BALL : _BALL + 4])
        c.ball = p.createMultiBody(
            mass, shape, basePosition=[x, y, r], useMaximalCoordinates=True, **kw
        )
        c.episodes += 1
        p.changeDynamics(
            c.ball,
            -1,
            lateralFriction=self.ball_friction,
            restitution=self.ball_restitution,
            linearDamping=self.ball_damping,
            angularDamping=self.ball_damping,
            activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING,
            **kw,
        )
        p.changeDynamics(c.ball, -1, contactProcessingThreshold=self.contact_threshold, **kw)
        # Rolling without slipping: spin = z x v / r, an axial vector, so the start stays equivariant.
        p.resetBaseVelocity(c.ball, [vx, vy, 0.0], [-vy / r, vx / r, 0.0], **kw)

    # ------------------------------------------------------------------ BatchedSim

    def tip(self, q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
        """Fingertip positions (n, 2): the far end of link 2."""
        l1, l2 = self.link_lengths
        return np.stack(
            [l1 * np.cos(q1) + l2 * np.cos(q1 + q2), l1 * np.sin(q1) + l2 * np.sin(q1 + q2)],
            axis=-1,
        )

    def _overlaps_arm(
        self, q1: np.ndarray, q2: np.ndarray, ball: np.ndarray, r: np.ndarray
    ) -> np.ndarray:
        """Whether a ball would start touching either link (distance to the link segments)."""
        l1, _ = self.link_lengths
        elbow = l1 * np.stack([np.cos(q1), np.sin(q1)], axis=-1)
        tip = self.tip(q1, q2)
        reach = r + self.link_radius + self.start_clearance
        return (_segment_distance(ball, np.zeros_like(elbow), elbow) < reach) | (
            _segment_distance(ball, elbow, tip) < reach
        )

    def sample_initial(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Initial states (n, 13) in STATE_COLUMNS order, drawn as the module docstring says."""

        def disc(k: int) -> np.ndarray:
            rad = self.start_radius * np.sqrt(rng.uniform(size=k))
            phi = rng.uniform(-np.pi, np.pi, size=k)
            return np.stack([rad * np.cos(phi), rad * np.sin(phi)], axis=-1)

        q1 = rng.uniform(-np.pi, np.pi, size=n)
        q2 = rng.uniform(-self.elbow_range, self.elbow_range, size=n)
        r = rng.uniform(*self.ball_radius, size=n)
        ball = disc(n)
        bad = self._overlaps_arm(q1, q2, ball, r)
        while bad.any():
            ball[bad] = disc(int(bad.sum()))
            bad[bad] = self._overlaps_arm(q1[bad], q2[bad], ball[bad], r[bad])
        target = disc(n)
        out = np.zeros((n, len(STATE_COLUMNS)))
        out[:, _Q1], out[:, _Q2] = q1, q2
        out[:, _BALL : _BALL + 2], out[:, _R], out[:, _TARGET : _TARGET + 2] = ball, r, target
        return out

    def reset(self, n: int, rng: np.random.Generator) -> PusherState:
        return self.reset_to(self.sample_initial(n, rng))

    def reset_to(self, init: np.ndarray, rng: np.random.Generator | None = None) -> PusherState:
        """Start copy i of the batch in the state ``init[i]`` (n, 13), STATE_COLUMNS order.

        Nothing is drawn (``rng`` is unused): the observation holds the whole state. The tip
        columns are ignored, because the fingertip follows from the joint angles q1, q2 of an
        arm whose base is fixed at the origin. A transformed start whose tip disagrees with its
        joints (any translation) is simulated from the joints, so it observes differently from
        the row: that is exactly why translations are not symmetries of a fixed-base arm. A
        ball centre outside the pen is clamped to the nearest point the ball fits (the walls
        are half-spaces, and PyBullet would otherwise eject it). The ball starts on the floor,
        rolling without slipping at its given velocity. The equivariance tests start from a
        transformed initial state this way too.
        """
        init = np.array(init, dtype=np.float64, ndmin=2)
        if init.ndim != 2 or init.shape[1] != len(STATE_COLUMNS):
            raise ValueError(
                f"reset_to takes (n, {len(STATE_COLUMNS)}) states, got shape {init.shape}"
            )
        room = (self.half_width - init[:, _R])[:, None]
        init[:, _BALL : _BALL + 2] = np.clip(init[:, _BALL : _BALL + 2], -room, room)
        self._ensure_clients(init.shape[0])
        for i, row in enumerate(init):
            self._pose(i, row)
        return self._new_state(
            self._read(range(init.shape[0]), init[:, _R], init[:, _TARGET : _TARGET + 2])
        )

    def reset_some(
        self, state: PusherState, idx: np.ndarray, rng: np.random.Generator
    ) -> PusherState:
        """Fresh episodes for the copies at ``idx`` only; the other clients are not touched."""
        self._check_live(state)
        idx = np.asarray(idx, dtype=np.int64).reshape(-1)
        if idx.size == 0:
            return state
        init = self.sample_initial(idx.size, rng)
        for i, row in zip(idx, init, strict=True):
            self._pose(int(i), row)
        obs = state.obs.copy()
        obs[idx] = self._read(idx, init[:, _R], init[:, _TARGET : _TARGET + 2])
        return self._new_state(obs)

    def step(self, state: PusherState, action: np.ndarray) -> PusherState:
        self._check_live(state)
        n = state.obs.shape[0]
        tau = np.clip(np.asarray(action, dtype=np.float64), self.action_low, self.action_high)
        set_motors, step_sim, substeps = (
            p.setJointMotorControlArray,
            p.stepSimulation,
            range(self.substeps),
        )
        if self.actuation == "torque":
            for c, t in zip(self._clients[:n], tau.tolist(), strict=True):
                cid, arm = c.cid, c.arm
                for _ in substeps:
                    # PyBullet clears applied torques after every physics step.
                    set_motors(arm, _JOINTS, p.TORQUE_CONTROL, forces=t, physicsClientId=cid)
                    step_sim(physicsClientId=cid)
        else:
            # A velocity motor aiming at an unreachable speed in the torque's direction, with
            # force limit |tau|, always saturates: it applies exactly tau, and it holds over all
            # substeps, so one PyBullet call per env step instead of one per substep.
            targets = np.copysign(_UNREACHABLE, tau).tolist()
            forces = np.abs(tau).tolist()
            for c, v, f in zip(self._clients[:n], targets, forces, strict=True):
                cid = c.cid
                set_motors(
                    c.arm,
                    _JOINTS,
                    p.VELOCITY_CONTROL,
                    targetVelocities=v,
                    forces=f,
                    physicsClientId=cid,
                )
                for _ in substeps:
                    step_sim(physicsClientId=cid)
        return self._new_state(
            self._read(range(n), state.obs[:, _R], state.obs[:, _TARGET : _TARGET + 2])
        )

    def observe(self, state: PusherState) -> np.ndarray:
        return state.obs

    # ------------------------------------------------------------------ reading the clients

    def _read(self, idx, radius: np.ndarray, target: np.ndarray) -> np.ndarray:
        get_joints, get_pose, get_vel = (
            p.getJointStates,
            p.getBasePositionAndOrientation,
            p.getBaseVelocity,
        )
        clients = self._clients
        joints, ball = [], []
        for i in idx:
            c = clients[i]
            (q1, dq1, *_), (q2, dq2, *_) = get_joints(c.arm, _JOINTS, physicsClientId=c.cid)
            (x, y, _), _ = get_pose(c.ball, physicsClientId=c.cid)
            (vx, vy, _), _ = get_vel(c.ball, physicsClientId=c.cid)
            joints.append((q1, q2, dq1, dq2))
            ball.append((x, y, vx, vy))
        j = np.array(joints, dtype=np.float64).reshape(-1, 4)
        obs = np.empty((j.shape[0], len(STATE_COLUMNS)))
        obs[:, _TIP : _TIP + 2] = self.tip(j[:, 0], j[:, 1])
        obs[:, :2] = wrap_angle(j[:, :2])
        obs[:, 2:4] = j[:, 2:]
        obs[:, _BALL : _BALL + 4] = np.array(ball, dtype=np.float64).reshape(-1, 4)
        obs[:, _R] = radius
        obs[:, _TARGET : _TARGET + 2] = target
        return obs

    def _new_state(self, obs: np.ndarray) -> PusherState:
        self._version += 1
        obs.flags.writeable = False
        return PusherState(obs=obs, version=self._version, owner=id(self))

    def _check_live(self, state: PusherState) -> None:
        if state.owner != id(self) or state.version != self._version or self._pid != os.getpid():
            raise RuntimeError(
                "this PusherState is stale: PyBullet steps in place, so only the latest state the sim returned "
                "(from reset, reset_to, reset_some or step) can be stepped"
            )

    # ------------------------------------------------------------------ the task

    def distances(self, state: PusherState) -> tuple[np.ndarray, np.ndarray]:
        """Ball-to-target distance and fingertip-to-ball-surface distance, each (n,)."""
        o = state.obs
        ball = o[:, _BALL : _BALL + 2]
        d_ball = np.linalg.norm(ball - o[:, _TARGET : _TARGET + 2], axis=1)
        d_tip = np.maximum(np.linalg.norm(o[:, _TIP : _TIP + 2] - ball, axis=1) - o[:, _R], 0.0)
        return d_ball, d_tip

    def reward(self, prev: PusherState, action: np.ndarray, state: PusherState) -> np.ndarray:
        """``reward_ball`` x (ball progress to the target) + ``reward_tip`` x (tip progress to
        the ball) - ``torque_cost`` x |a / max_torque|^2.

        Progress terms are differences of distances, so an episode's return telescopes to how
        much closer the ball ended than it started (plus the small shaping terms).
        """
        (b0, t0), (b1, t1) = self.distances(prev), self.distances(state)
        a = (
            np.clip(np.asarray(action, dtype=np.float64), self.action_low, self.action_high)
            / self.max_torque
        )
        return (
            self.reward_ball * (b0 - b1)
            + self.reward_tip * (t0 - t1)
            - self.torque_cost * np.sum(a * a, axis=1)
        )

    def episode_metrics(self, state: PusherState) -> dict[str, np.ndarray]:
        d_ball, _ = self.distances(state)
        return {"success": (d_ball < self.success_distance).astype(float), "final_distance": d_ball}


def _segment_distance(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points x to segments [a, b], all (n, 2)."""
    ab = b - a
    t = np.clip(
        np.einsum("ij,ij->i", x - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12),
        0.0,
        1.0,
    )
    return np.linalg.norm(x - (a + t[:, None] * ab), axis=1)
