"""UAV in wind: a batched quadrotor flying in gusty wind, in the paper's vehicle frame (NED).

Description: ``UAVWindSim``, a quadrotor with an inner-loop controller, drag relative to gusty
    wind, and air density set by temperature and altitude; gravity along +z, ground at z = 0.
Action space: a world-frame velocity setpoint and a yaw-rate setpoint (``action_columns``).
Observation space: the 27 ``STATE_COLUMNS`` (position, velocity, thrust axis, yaw, angular
    velocity, wind, temperature, payload, battery, two targets, two reached-flags).
Rewards: progress toward the next target, a bonus per target reached, a penalty for crashing.
Starting state: uniform in a disc, random altitude, wind, temperature and payload, two targets.
Episode end: the battery is empty or the vehicle reaches the ground.

See docs/uav.md for the scene, its symmetries and the sweep's findings.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from symsweep.envs.base import BatchedSim

G = 9.81
R_AIR = 287.05
RHO0 = 1.225
TWO_PI = 2.0 * np.pi


@dataclass
class UAVState:
    """One batch of vehicles. Arrays have the batch first; vectors are (n, 3).

    The simulator builds the vector fields as transposed views of (3, n) component rows, so a
    step works on contiguous x, y and z rows; any (n, 3) array is accepted as well. States are
    values: :meth:`UAVWindSim.step` returns a new one and nothing edits a state in place. A state
    made by ``reset`` or ``step`` also carries its gust phases and wind (the ``_gusts``
    attribute, not a field: ``dataclasses.replace`` drops it, and it is then recomputed).
    """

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


def _rows(a: np.ndarray) -> np.ndarray:
    """The (k, n) component rows of an (n, k) array; free for the views this module makes."""
    return np.ascontiguousarray(np.asarray(a, dtype=float).T)


def _norm(v: np.ndarray) -> np.ndarray:
    """Euclidean norm over the component rows of (k, n): sqrt(v0^2 + v1^2 + ...), in that order."""
    return np.sqrt(np.einsum("ij,ij->j", v, v))


class _Gusts(NamedTuple):
    """What a state made by ``reset`` or ``step`` carries about its gusts, so a step needs no trig.

    ``sin``/``cos`` of the phases ``2 pi f t + phi`` at the state's time; one substep ``h``
    turns them through the angle ``2 pi f h`` (``sin_h``/``cos_h``), a rotation, so rounding
    errors add up only linearly; ``wind`` is the (3, n) wind at the state's time.
    """

    sin: np.ndarray  # (K, n)
    cos: np.ndarray  # (K, n)
    h: float
    sin_h: np.ndarray  # (K, n)
    cos_h: np.ndarray  # (K, n)
    wind: np.ndarray  # (3, n)


def _wind_rows(s: UAVState, sin: np.ndarray) -> np.ndarray:
    """The (3, n) wind from the gusts' sines (K, n): mean + sum_k sin_k amp_k."""
    mean = _rows(s.wind_mean)
    if sin.shape[0] == 0:
        return mean + 0.0
    amp = np.ascontiguousarray(np.transpose(s.gust_amp, (2, 1, 0)), dtype=float)  # (3, K, n)
    gust = amp[:, 0] * sin[0]
    for j in range(1, sin.shape[0]):
        gust += amp[:, j] * sin[j]
    return mean + gust


def _wrap(a: np.ndarray) -> np.ndarray:
    """``(a + pi) % 2 pi - pi``, with fmod: the same values, for a fraction of the cost."""
    m = np.fmod(a + np.pi, TWO_PI)
    np.add(m, TWO_PI, out=m, where=m < 0.0)
    return m - np.pi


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
        """Momentum-theory rotor power ``T^1.5 / sqrt(2 rho A) / efficiency`` (T^1.5 as T sqrt(T))."""
        x = np.maximum(thrust, 0.0)
        return x * np.sqrt(x) / np.sqrt(2.0 * rho * self.rotor_area) / self.efficiency

    @staticmethod
    def air_density(z: np.ndarray, temperature_c: np.ndarray) -> np.ndarray:
        """ISA pressure at altitude -z, with the episode's temperature."""
        return UAVWindSim._density(np.asarray(z), R_AIR * (np.asarray(temperature_c) + 273.15))

    @staticmethod
    def _density(z: np.ndarray, r_temp: np.ndarray) -> np.ndarray:
        h = np.clip(-z, 0.0, 10_000.0)
        base = 1.0 - 2.25577e-5 * h
        # base ** 5.25588, as exp(5.25588 log base): numpy vectorises exp and log, not pow.
        p = 101_325.0 * np.exp(5.25588 * np.log(base))
        return p / r_temp

    @staticmethod
    def wind(s: UAVState, t: np.ndarray) -> np.ndarray:
        """The (n, 3) wind at times ``t``: the mean plus the gusts' sinusoids."""
        phase = TWO_PI * _rows(s.gust_freq)  # (K, n)
        phase *= t
        phase += _rows(s.gust_phase)
        return _wind_rows(s, np.sin(phase)).T

    def _gusts(self, s: UAVState) -> _Gusts:
        """The gust phases of ``s`` at its time, and their turn per substep: cached, or computed."""
        h = self.dt / self.substeps
        g = getattr(s, "_gusts", None)
        if g is not None and g.h == h:
            return g
        freq = _rows(s.gust_freq)
        if g is None:
            phase = TWO_PI * freq
            phase *= s.t
            phase += _rows(s.gust_phase)
            sin = np.sin(phase)
            g = _Gusts(sin, np.cos(phase), h, sin, sin, _wind_rows(s, sin))
        turn = TWO_PI * freq
        turn *= h
        return g._replace(h=h, sin_h=np.sin(turn), cos_h=np.cos(turn))

    def _wind_now(self, s: UAVState) -> np.ndarray:
        g = getattr(s, "_gusts", None)
        return self.wind(s, s.t).T if g is None else g.wind

    # ------------------------------------------------------------------ BatchedSim

    def reset(self, n: int, rng: np.random.Generator) -> UAVState:
        def disc(radius: float) -> tuple[np.ndarray, np.ndarray]:
            r = radius * np.sqrt(rng.uniform(size=n))
            phi = rng.uniform(-np.pi, np.pi, size=n)
            return r * np.cos(phi), r * np.sin(phi)

        # The draws come in a fixed order: changing it changes every rollout.
        sx, sy = disc(self.start_radius)
        z0 = -rng.uniform(*self.altitude, size=n)
        payload = rng.uniform(*self.payload_range, size=n)
        azimuth = rng.uniform(-np.pi, np.pi, size=n)
        speed = rng.uniform(*self.wind_speed, size=n)
        k = self.gusts
        gust_scale = (0.3 + 0.2 * speed)[:, None, None]
        gust_amp = rng.normal(size=(n, k, 3)) * gust_scale * np.array([1.0, 1.0, 0.3])
        targets = []
        for _ in range(2):
            tx, ty = disc(self.target_radius)
            targets.append(np.stack([sx + tx, sy + ty, -rng.uniform(*self.altitude, size=n)]))
        yaw = rng.uniform(-np.pi, np.pi, size=n)
        gust_freq = rng.uniform(0.05, 0.5, size=(n, k))
        gust_phase = rng.uniform(-np.pi, np.pi, size=(n, k))
        temperature = rng.uniform(*self.temperature_range, size=n)
        up = np.zeros((3, n))
        up[2] = -1.0
        s = UAVState(
            pos=np.stack([sx, sy, z0]).T,
            vel=np.zeros((3, n)).T,
            thrust_dir=up.T,
            thrust=(self.mass + payload) * G,
            omega=np.zeros((3, n)).T,
            yaw=yaw,
            yaw_rate=np.zeros(n),
            wind_mean=np.stack([speed * np.cos(azimuth), speed * np.sin(azimuth), np.zeros(n)]).T,
            gust_amp=np.ascontiguousarray(gust_amp.transpose(2, 1, 0)).transpose(2, 1, 0),
            gust_freq=np.ascontiguousarray(gust_freq.T).T,
            gust_phase=np.ascontiguousarray(gust_phase.T).T,
            temperature=temperature,
            payload=payload,
            battery=np.ones(n),
            target1=targets[0].T,
            target2=targets[1].T,
            reached=np.zeros((2, n), dtype=bool).T,
            t=np.zeros(n),
        )
        s._gusts = self._gusts(s)
        return s

    #: candidates drawn per row when the hidden wind is drawn given the observed wind
    wind_candidates = 1024

    def reset_to(self, obs: np.ndarray, rng: np.random.Generator) -> UAVState:
        """Vehicles that observe as ``obs`` (n, 27) at the start of an episode (t = 0).

        Hidden from the observation are the thrust (set to hover, as every start has it), the
        yaw rate (the observed rate about z: exact while the thrust axis is vertical, as at
        every start) and the wind's make-up: its mean, and the gusts' amplitudes, frequencies
        and phases, of which only the sum at t = 0 is observed. These are drawn from their
        distribution *given* that sum (:meth:`_wind_given`), so that the wind reproduces the
        observed one exactly at the start and varies afterwards as the wind of such a start
        would. Drawing them from ``reset``'s prior instead would give the mean wind a vertical
        part that no original has, which an interventional identity cell detects.

        A start below the ground (z >= 0, a mirrored altitude) is taken as given: the episode
        ends at once, as ``done`` says.
        """
        obs = np.asarray(obs, dtype=float)
        if obs.ndim != 2 or obs.shape[1] != len(STATE_COLUMNS):
            raise ValueError(f"reset_to takes (n, {len(STATE_COLUMNS)}) observations, got shape {obs.shape}")
        n = obs.shape[0]
        d = obs[:, 6:9].copy()
        norm = np.linalg.norm(d, axis=1)
        d[norm < 1e-9] = (0.0, 0.0, -1.0)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        mean, amp, freq, phase = self._wind_given(obs[:, 13:16], rng)
        payload = obs[:, 17].copy()
        s = UAVState(
            pos=obs[:, 0:3].copy(), vel=obs[:, 3:6].copy(), thrust_dir=d, thrust=(self.mass + payload) * G,
            omega=obs[:, 10:13].copy(), yaw=_wrap(obs[:, 9]), yaw_rate=obs[:, 12].copy(), wind_mean=mean,
            gust_amp=amp, gust_freq=freq, gust_phase=phase, temperature=obs[:, 16].copy(), payload=payload,
            battery=obs[:, 18].copy(), target1=obs[:, 19:22].copy(), target2=obs[:, 22:25].copy(),
            reached=obs[:, 25:27] > 0.5, t=np.zeros(n),
        )
        s._gusts = self._gusts(s)
        return s

    def _wind_given(self, w0: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
        """Mean wind, gust amplitudes, frequencies and phases drawn given the wind ``w0`` at t = 0.

        ``reset`` draws a speed s and an azimuth (the horizontal mean m), phases phi_k, and
        amplitudes a_k = c(s) D z_k with z_k standard normal, c(s) = 0.3 + 0.2 s and
        D = diag(1, 1, 0.3); the wind at t = 0 is w0 = m + sum_k a_k sin(phi_k). Given
        (s, azimuth, phi), w0 is Gaussian, so the posterior of (s, azimuth, phi) is the prior
        weighted by that Gaussian's density at w0: one of ``wind_candidates`` prior draws is
        picked with those weights (sampling importance resampling, by the Gumbel-max trick),
        and the z_k are then drawn exactly from their Gaussian conditional on the linear
        constraint. The frequencies are independent of w0, so they come from the prior.
        """
        n, k, M = w0.shape[0], self.gusts, int(self.wind_candidates)
        freq = rng.uniform(0.05, 0.5, size=(n, k))
        if k == 0:
            return w0.copy(), np.zeros((n, 0, 3)), freq, np.zeros((n, 0))
        axes = np.array([1.0, 1.0, 0.3])
        mean, amp, phase = np.zeros((n, 3)), np.zeros((n, k, 3)), np.zeros((n, k))
        for lo in range(0, n, 128):
            w = w0[lo : lo + 128]
            m = w.shape[0]
            speed = rng.uniform(*self.wind_speed, size=(m, M))
            azimuth = rng.uniform(-np.pi, np.pi, size=(m, M))
            phi = rng.uniform(-np.pi, np.pi, size=(m, M, k))
            u = np.sin(phi)
            q = np.maximum(np.einsum("mck,mck->mc", u, u), 1e-300)
            c = 0.3 + 0.2 * speed
            r = w[:, None, :] - np.stack([speed * np.cos(azimuth), speed * np.sin(azimuth), np.zeros_like(speed)], -1)
            var = (c * c * q)[..., None] * axes**2
            logw = -0.5 * (r * r / var).sum(-1) - 0.5 * np.log(var).sum(-1)
            pick = np.argmax(logw + rng.gumbel(size=logw.shape), axis=1)
            rows = np.arange(m)
            s_, a_, u_, q_, c_, r_ = (x[rows, pick] for x in (speed, azimuth, u, q, c, r))
            z = rng.normal(size=(m, k, 3))
            target = r_ / (c_[:, None] * axes)  # what sum_k u_k z_k must equal, per component
            z += u_[:, :, None] * ((target - np.einsum("mk,mkj->mj", u_, z)) / q_[:, None])[:, None, :]
            mean[lo : lo + m] = np.stack([s_ * np.cos(a_), s_ * np.sin(a_), np.zeros(m)], -1)
            amp[lo : lo + m] = z * c_[:, None, None] * axes
            phase[lo : lo + m] = phi[rows, pick]
        return mean, amp, freq, phase

    def step(self, s: UAVState, action: np.ndarray) -> UAVState:
        # Vectors as (3, n) rows: every line below is the equation in the module docstring, one
        # component row at a time where components differ.
        lo, hi = self.action_low, self.action_high
        action = np.asarray(action, dtype=float)
        v_cmd = np.ascontiguousarray(action[:, :3].T)  # clipped row by row: np.clip on (n, 4)
        np.clip(v_cmd, lo[:3, None], hi[:3, None], out=v_cmd)  # with (4,) bounds is slow
        r_cmd = np.clip(action[:, 3], lo[3], hi[3])
        m = self.mass + s.payload
        h = self.dt / self.substeps
        pos, vel, d, omega = _rows(s.pos), _rows(s.vel), _rows(s.thrust_dir), _rows(s.omega)
        thrust, yaw, r, battery, t = s.thrust, s.yaw, s.yaw_rate, s.battery, s.t
        r_temp = R_AIR * (s.temperature + 273.15)
        g = self._gusts(s)
        sin, cos, w = g.sin, g.cos, g.wind
        for i in range(self.substeps):
            if i:
                w = _wind_rows(s, sin)
            rho = self._density(pos[2], r_temp)
            # Velocity loop -> demanded specific force, tilt-limited about the vertical.
            a_des = v_cmd - vel
            a_des *= self.k_vel
            a_des *= np.minimum(1.0, self.max_accel / np.maximum(_norm(a_des), 1e-12))
            up = np.maximum(-(a_des[2] - G), 0.1 * G)
            horiz = _norm(a_des[:2])
            scale = np.minimum(1.0, self.tan_tilt * up / np.maximum(horiz, 1e-12))
            f = np.empty_like(a_des)
            np.multiply(a_des[:2], scale, out=f[:2])
            np.negative(up, out=f[2])
            f_norm = _norm(f)
            d_des = f / f_norm
            t_max = self.t_max0 * rho / RHO0
            t_cmd = np.minimum(m * f_norm, t_max)
            # Attitude and thrust lags.
            d_dot = d_des - d
            d_dot /= self.tau_att
            d_new = d_dot * h
            d_new += d
            d_new /= _norm(d_new)
            r = r + (r_cmd - r) * (h / self.tau_yaw)
            omega = np.empty_like(d)  # d x d_dot, plus the yaw rate about z
            np.subtract(d[1] * d_dot[2], d[2] * d_dot[1], out=omega[0])
            np.subtract(d[2] * d_dot[0], d[0] * d_dot[2], out=omega[1])
            np.subtract(d[0] * d_dot[1], d[1] * d_dot[0], out=omega[2])
            omega[2] += r
            d = d_new
            thrust = thrust + (t_cmd - thrust) * (h / self.tau_thrust)
            yaw = _wrap(yaw + r * h)
            # Translation, with drag on the air-relative velocity.
            v_rel = vel - w
            drag = 0.5 * rho * self.cda * _norm(v_rel) * v_rel
            acc = thrust * d
            acc -= drag
            acc /= m
            acc[2] += G
            acc *= h
            vel = vel + acc
            pos = pos + vel * h
            battery = battery - self._power(thrust, rho) * h / self.energy
            t = t + h
            sin, cos = sin * g.cos_h + cos * g.sin_h, cos * g.cos_h - sin * g.sin_h
        hit = np.empty((2, pos.shape[1]), dtype=bool)
        np.less(_norm(pos - _rows(s.target1)), self.target_hit, out=hit[0])
        np.less(_norm(pos - _rows(s.target2)), self.target_hit, out=hit[1])
        hit |= s.reached.T
        new = replace(
            s,
            pos=pos.T,
            vel=vel.T,
            thrust_dir=d.T,
            thrust=thrust,
            omega=omega.T,
            yaw=yaw,
            yaw_rate=r,
            battery=battery,
            reached=hit.T,
            t=t,
        )
        new._gusts = g._replace(sin=sin, cos=cos, wind=_wind_rows(new, sin))
        return new

    def observe(self, s: UAVState) -> np.ndarray:
        out = np.empty((len(STATE_COLUMNS), len(s.t)))
        out[0:3] = s.pos.T
        out[3:6] = s.vel.T
        out[6:9] = s.thrust_dir.T
        out[9] = s.yaw
        out[10:13] = s.omega.T
        out[13:16] = self._wind_now(s)
        out[16] = s.temperature
        out[17] = s.payload
        out[18] = s.battery
        out[19:22] = s.target1.T
        out[22:25] = s.target2.T
        out[25:27] = s.reached.T
        return out.T  # (n, n_state), a view of the column rows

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
        progress = np.linalg.norm(prev.pos - goal, axis=1) - np.linalg.norm(
            state.pos - goal, axis=1
        )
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
