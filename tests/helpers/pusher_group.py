"""The pusher's symmetry group acting on its raw state and torques, written out by hand.

An independent statement of how each state column must transform, so the equivariance tests
check the simulator (and the schema, and the scripted pusher) against the geometry itself and
not against symsweep's own transform code.
"""

from __future__ import annotations

import numpy as np

from symsweep.envs.pusher import STATE_COLUMNS

C4 = np.array([[0.0, -1.0], [1.0, 0.0]])
RX = np.diag([-1.0, 1.0])  # reflect_x: x -> -x
RY = np.diag([1.0, -1.0])
D4 = {
    "identity": np.eye(2),
    "c2": C4 @ C4,
    "c4": C4,
    "c4^3": C4 @ C4 @ C4,
    "reflect_x": RX,
    "reflect_y": RY,
    "c4+reflect_x": RX @ C4,  # the diagonal y = x
    "c4+reflect_y": RY @ C4,  # the anti-diagonal
}
COL = {c: i for i, c in enumerate(STATE_COLUMNS)}
POINTS = ("tip_x", "ball_x", "ball_vx", "target_x")  # first columns of the 2-vectors


def rot(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def g_obs(g: np.ndarray, obs: np.ndarray) -> np.ndarray:
    """g acting on observations (..., 13), in float64: how each column must transform."""
    out = np.array(obs, dtype=np.float64, copy=True)
    det = np.linalg.det(g)
    heading = np.stack([np.cos(out[..., 0]), np.sin(out[..., 0])], axis=-1) @ g.T
    out[..., COL["q1"]] = np.arctan2(heading[..., 1], heading[..., 0])
    for c in ("q2", "dq1", "dq2"):  # the sense of rotation flips under reflections
        out[..., COL[c]] *= det
    for c in POINTS:
        i = COL[c]
        out[..., i : i + 2] = out[..., i : i + 2] @ g.T
    return out


def g_act(g: np.ndarray, act: np.ndarray) -> np.ndarray:
    return np.linalg.det(g) * act
