"""UAV in wind: a batched quadrotor flying in gusty wind, in the paper's vehicle frame.

Frame: x north, y east, z down (NED). Gravity acts along +z and the ground is z = 0.

Vehicle. The state is position, velocity, the unit thrust axis ``d`` (pointing "up", -z, in
hover), the collective thrust ``T``, and yaw with its rate. An inner-loop controller tracks the
high-level commands: a world-frame velocity setpoint (3) and a yaw-rate setpoint (1).

* The velocity loop asks for ``a_des = K_v (v_cmd - v)``, clipped in norm. It turns that into a
  specific-force demand ``a_des - g e_z``, tilt-limited around the vertical, which gives a
  thrust axis and magnitude. Thrust is capped by air density: the rotors lose lift in thin air.
* The attitude loop turns ``d`` toward the demanded axis with time constant ``tau_att``. Thrust
  follows its demand with ``tau_thrust``.
* Translation: ``m dv/dt = T d + m g e_z - 1/2 rho CdA |v - w| (v - w)``. Drag acts on the
  velocity relative to the air, so wind pushes the vehicle and the P-controller never fully
  cancels it.

Randomised per episode, each draw independent of the axes:
* wind: azimuth uniform on the circle, magnitude uniform, plus gusts, a sum of sinusoids with
  isotropic horizontal amplitude vectors;
* temperature, which sets air density ``rho = p(h) / (R T)`` (so it changes thrust and drag);
* payload mass;
* start altitude.

Mission. Starts are uniform in a disc inside the 500 x 500 m zone. There are two targets,
uniform in a disc around the start, at random altitudes; the task is to fly through target 1
and then target 2 (within ``target_hit`` metres). The flags ``reached1``/``reached2`` are
observed, so a policy knows which target is next. The battery drains with
momentum-theory rotor power ``T^1.5 / sqrt(2 rho A)``, sized so that hover lasts about 60 s.
An episode ends when the battery is empty or the vehicle reaches the ground.

Gusts are a deterministic function of hidden state (amplitude vectors, frequencies, phases)
and time, so a step needs no random numbers. That makes exact equivariance tests possible:
transform the whole state, simulate, and compare.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from symsweep.envs.base import BatchedSim

G = 9.81
R_AIR = 287.05
RHO0 = 1.225


@dataclass
class UAVState:
    pos: np.ndarray  # (n, 3) m, NED
    vel: np.ndarray  # (n, 3) m/s
    thrust_dir: np.ndarray  # (n, 3) unit thrust axis
    thrust: np.ndarray  # (n,) N
    omega: np.ndarray  # (n, 3) rad/s, angular velocity (axial)
    yaw: np.ndarray  # (n,) rad, about z
    yaw_rate: np.ndarray  # (n,) rad/s
    wind_mean: np.ndarray  # (n, 3) m/s, horizontal
    gust_amp: np.ndarray  # (n, K, 3) m/s
    gust_freq: np.ndarray  # (n, K) Hz
    gust_phase: np.ndarray  # (n, K) rad
    temperature: np.ndarray  # (n,) deg C
    payload: np.ndarray  # (n,) kg
    battery: np.ndarray  # (n,) fraction left
    target1: np.ndarray  # (n, 3) m
    target2: np.ndarray  # (n, 3) m
    reached: np.ndarray  # (n, 2) bool
    t: np.ndarray  # (n,) s


STATE_COLUMNS = (
    "x", "y", "z", "vx", "vy", "vz",
    "dx", "dy", "dz", "yaw", "wx", "wy", "wz",
    "wind_x", "wind_y", "wind_z",
    "temperature", "payload", "battery",
    "t1_x", "t1_y", "t1_z", "t2_x", "t2_y", "t2_z",
    "reached1", "reached2",
)  # fmt: skip


class UAVWindSim(BatchedSim):
    state_columns = STATE_COLUMNS
    action_columns = ("cmd_vx", "cmd_vy", "cmd_vz", "cmd_yaw_rate")

    def __init__(
        self,
        dt: float = 0.1,
        substeps: int = 2,
        horizon: int = 800,
        zone_half_width: float = 250.0,
        start_radius: float = 250.0,
        altitude: tuple[float, float] = (20.0, 200.0),
        target_radius: float = 200.0,
        target_hit: float = 10.0,
        wind_speed: tuple[float, float] = (0.0, 10.0),
        gusts: int = 3,
        temperature: tuple[float, float] = (-10.0, 40.0),
        payload: tuple[float, float] = (0.0, 1.0),
        mass: float = 1.5,
        cda: float = 0.1,
        rotor_area: float = 0.18,
        efficiency: float = 0.7,
        endurance: float = 60.0,
        thrust_to_weight: float = 2.5,
        k_vel: float = 1.5,
        max_accel: float = 6.0,
        max_tilt_deg: float = 35.0,
        tau_att: float = 0.15,
        tau_thrust: float = 0.1,
        tau_yaw: float = 0.2,
        max_speed_cmd: float = 15.0,
        max_yaw_rate: float = 1.5,
    ) -> None:
        self.dt, self.substeps, self.horizon = float(dt), int(substeps), int(horizon)
        self.zone, self.start_radius, self.altitude = zone_half_width, start_radius, tuple(altitude)
        self.target_radius, self.target_hit = target_radius, target_hit
        self.wind_speed, self.gusts = tuple(wind_speed), int(gusts)
        self.temperature_range, self.payload_range = tuple(temperature), tuple(payload)
        self.mass, self.cda, self.rotor_area, self.efficiency = mass, cda, rotor_area, efficiency
        self.t_max0 = thrust_to_weight * mass * G
        self.k_vel, self.max_accel = k_vel, max_accel
        self.tan_tilt = np.tan(np.radians(max_tilt_deg))
        self.tau_att, self.tau_thrust, self.tau_yaw = tau_att, tau_thrust, tau_yaw
        # Battery energy: hover at the mean payload, at sea level and 15 C, lasts `endurance`.
        m_mean = mass + 0.5 * sum(self.payload_range)
        self.energy = self._power(np.array(m_mean * G), np.array(RHO0)) * endurance
        self.action_high = np.array([max_speed_cmd] * 3 + [max_yaw_rate])
        self.action_low = -self.action_high

    # ------------------------------------------------------------------ physics pieces

    def _power(self, thrust: np.ndarray, rho: np.ndarray) -> np.ndarray:
        return np.maximum(thrust, 0.0) ** 1.5 / np.sqrt(2.0 * rho * self.rotor_area) / self.efficiency

    @staticmethod
    def air_density(z: np.ndarray, temperature_c: np.ndarray) -> np.ndarray:
        """ISA pressure at altitude -z, with the episode's temperature."""
        h = np.clip(-z, 0.0, 10_000.0)
        p = 101_325.0 * (1.0 - 2.25577e-5 * h) ** 5.25588
        return p / (R_AIR * (temperature_c + 273.15))

    @staticmethod
    def wind(s: UAVState, t: np.ndarray) -> np.ndarray:
        phase = 2.0 * np.pi * s.gust_freq * t[:, None] + s.gust_phase
        return s.wind_mean + np.einsum("nk,nkj->nj", np.sin(phase), s.gust_amp)

    # ------------------------------------------------------------------ BatchedSim

    def reset(self, n: int, rng: np.random.Generator) -> UAVState:
        def disc(radius: float) -> np.ndarray:
            r = radius * np.sqrt(rng.uniform(size=n))
            phi = rng.uniform(-np.pi, np.pi, size=n)
            return np.stack([r * np.cos(phi), r * np.sin(phi)], axis=-1)

        start = disc(self.start_radius)
        z0 = -rng.uniform(*self.altitude, size=n)
        pos = np.column_stack([start, z0])
        payload = rng.uniform(*self.payload_range, size=n)
        azimuth = rng.uniform(-np.pi, np.pi, size=n)
        speed = rng.uniform(*self.wind_speed, size=n)
        wind_mean = np.column_stack([speed * np.cos(azimuth), speed * np.sin(azimuth), np.zeros(n)])
        k = self.gusts
        gust_scale = (0.3 + 0.2 * speed)[:, None, None]
        gust_amp = rng.normal(size=(n, k, 3)) * gust_scale * np.array([1.0, 1.0, 0.3])
        targets = [np.column_stack([start + disc(self.target_radius), -rng.uniform(*self.altitude, size=n)]) for _ in range(2)]
        up = np.broadcast_to(np.array([0.0, 0.0, -1.0]), (n, 3)).copy()
        return UAVState(
            pos=pos,
            vel=np.zeros((n, 3)),
            thrust_dir=up,
            thrust=(self.mass + payload) * G,
            omega=np.zeros((n, 3)),
            yaw=rng.uniform(-np.pi, np.pi, size=n),
            yaw_rate=np.zeros(n),
            wind_mean=wind_mean,
            gust_amp=gust_amp,
            gust_freq=rng.uniform(0.05, 0.5, size=(n, k)),
            gust_phase=rng.uniform(-np.pi, np.pi, size=(n, k)),
            temperature=rng.uniform(*self.temperature_range, size=n),
            payload=payload,
            battery=np.ones(n),
            target1=targets[0],
            target2=targets[1],
            reached=np.zeros((n, 2), dtype=bool),
            t=np.zeros(n),
        )

    def step(self, s: UAVState, action: np.ndarray) -> UAVState:
        action = np.clip(action, self.action_low, self.action_high)
        v_cmd, r_cmd = action[:, :3], action[:, 3]
        m = self.mass + s.payload
        h = self.dt / self.substeps
        pos, vel, d, thrust, yaw, r, battery, t = s.pos, s.vel, s.thrust_dir, s.thrust, s.yaw, s.yaw_rate, s.battery, s.t
        omega = s.omega
        for _ in range(self.substeps):
            rho = self.air_density(pos[:, 2], s.temperature)
            # Velocity loop -> demanded specific force, tilt-limited about the vertical.
            a_des = self.k_vel * (v_cmd - vel)
            norm = np.linalg.norm(a_des, axis=1, keepdims=True)
            a_des = a_des * np.minimum(1.0, self.max_accel / np.maximum(norm, 1e-12))
            f = a_des - np.array([0.0, 0.0, G])
            up = np.maximum(-f[:, 2], 0.1 * G)
            horiz = np.linalg.norm(f[:, :2], axis=1)
            scale = np.minimum(1.0, self.tan_tilt * up / np.maximum(horiz, 1e-12))
            f = np.column_stack([f[:, :2] * scale[:, None], -up])
            f_norm = np.linalg.norm(f, axis=1)
            d_des = f / f_norm[:, None]
            t_max = self.t_max0 * rho / RHO0
            t_cmd = np.minimum(m * f_norm, t_max)
            # Attitude and thrust lags.
            d_dot = (d_des - d) / self.tau_att
            d_new = d + d_dot * h
            d_new = d_new / np.linalg.norm(d_new, axis=1, keepdims=True)
            r = r + (r_cmd - r) * (h / self.tau_yaw)
            omega = np.cross(d, d_dot) + r[:, None] * np.array([0.0, 0.0, 1.0])
            d = d_new
            thrust = thrust + (t_cmd - thrust) * (h / self.tau_thrust)
            yaw = (yaw + r * h + np.pi) % (2.0 * np.pi) - np.pi
            # Translation, with drag on the air-relative velocity.
            v_rel = vel - self.wind(s, t)
            drag = 0.5 * rho[:, None] * self.cda * np.linalg.norm(v_rel, axis=1, keepdims=True) * v_rel
            acc = (thrust[:, None] * d - drag) / m[:, None] + np.array([0.0, 0.0, G])
            vel = vel + acc * h
            pos = pos + vel * h
            battery = battery - self._power(thrust, rho) * h / self.energy
            t = t + h
        reached = s.reached | np.stack(
            [np.linalg.norm(pos - s.target1, axis=1) < self.target_hit, np.linalg.norm(pos - s.target2, axis=1) < self.target_hit],
            axis=1,
        )
        return replace(s, pos=pos, vel=vel, thrust_dir=d, thrust=thrust, omega=omega, yaw=yaw, yaw_rate=r,
                       battery=battery, reached=reached, t=t)

    def observe(self, s: UAVState) -> np.ndarray:
        return np.column_stack(
            [s.pos, s.vel, s.thrust_dir, s.yaw, s.omega, self.wind(s, s.t), s.temperature, s.payload, s.battery,
             s.target1, s.target2, s.reached]
        )

    def done(self, s: UAVState) -> np.ndarray:
        return (s.battery <= 0.0) | (s.pos[:, 2] >= 0.0)

    # ------------------------------------------------------------------ the task

    def _next_target(self, s: UAVState) -> tuple[np.ndarray, np.ndarray]:
        """The target still to reach (target 1, then target 2) and whether one is left."""
        goal = np.where(s.reached[:, :1], s.target2, s.target1)
        return goal, ~s.reached.all(axis=1)

    def reward(self, prev: UAVState, action: np.ndarray, state: UAVState) -> np.ndarray:
        """Progress toward the next target, a bonus per target reached, a penalty for crashing.

        Progress is measured against the target that was next *before* the step, so reaching
        target 1 does not register as a sudden loss of distance to target 2.
        """
        goal, left = self._next_target(prev)
        progress = np.linalg.norm(prev.pos - goal, axis=1) - np.linalg.norm(state.pos - goal, axis=1)
        bonus = 10.0 * (state.reached.sum(axis=1) - prev.reached.sum(axis=1))
        crash = 10.0 * (state.pos[:, 2] >= 0.0)
        return 0.1 * progress * left + bonus - crash

    def episode_metrics(self, state: UAVState) -> dict[str, np.ndarray]:
        goal, _ = self._next_target(state)
        return {
            "reached_any": state.reached.any(axis=1).astype(float),
            "reached_both": state.reached.all(axis=1).astype(float),
            "crashed": (state.pos[:, 2] >= 0.0).astype(float),
            "final_distance_to_next": np.linalg.norm(state.pos - goal, axis=1),
        }
