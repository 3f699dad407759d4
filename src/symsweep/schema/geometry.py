"""The geometry the transform grammar names: rotations about frame axes, directions on the sphere.

A direction is written ``tilt<polar>az<azimuth>`` (degrees): the frame's rotation axis tilted by
``polar`` towards the in-plane direction at ``azimuth`` from its plane's first axis. It is how
the search (:mod:`symsweep.search.sphere`) names an axis, a mirror normal or a translation line
that is no frame axis, in a name with no comma or bracket, so that it passes through Hydra
overrides and closure rounds unquoted. :mod:`symsweep.schema.transforms` parses the tokens;
this module holds the matrices and vectors they stand for.
"""

from __future__ import annotations

import re

import numpy as np

from symsweep.schema.fields import PLANE_AXES, Frame
from symsweep.util.errors import TransformError

_NUMBER = r"(-?\d+(?:\.\d+)?)"
#: A direction on the sphere: polar angle from the frame's rotation axis, azimuth in its plane.
DIRECTION = re.compile(rf"^tilt{_NUMBER}az{_NUMBER}$")


def rotation_matrices(theta: np.ndarray, dim: int, axis: int | None) -> np.ndarray:
    """Right-handed rotations by ``theta`` about ``axis`` (ignored in 2d)."""
    c, s = np.cos(theta), np.sin(theta)
    n = theta.shape[0]
    if dim == 2:
        G = np.empty((n, 2, 2))
        G[:, 0, 0], G[:, 0, 1], G[:, 1, 0], G[:, 1, 1] = c, -s, s, c
        return G
    i, j = PLANE_AXES[axis]
    G = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    G[:, i, i], G[:, i, j], G[:, j, i], G[:, j, j] = c, -s, s, c
    return G


def direction_angles(text: str) -> tuple[float, float]:
    """``tilt<polar>az<azimuth>`` as (polar, azimuth) in degrees."""
    m = DIRECTION.match(text)
    if m is None:
        raise TransformError(f"{text!r} is not a direction; write tilt<polar>az<azimuth> (degrees)")
    return float(m.group(1)), float(m.group(2))


def direction(part: str, text: str, frame: Frame) -> tuple[float, ...]:
    """The unit vector (frame coordinates) that ``tilt<polar>az<azimuth>`` names."""
    if frame.dim != 3:
        raise TransformError(f"{part!r}: a direction on the sphere needs a 3d frame; a {frame.dim}d frame names "
                             "its rotations and mirror lines by angle alone (rot<deg>, mirror<deg>)")
    return direction_vector(*direction_angles(text), frame)


def direction_vector(polar_deg: float, azimuth_deg: float, frame: Frame) -> tuple[float, ...]:
    """The unit vector at ``polar_deg`` from the frame's rotation axis, towards ``azimuth_deg``
    from the first axis of its plane."""
    polar, azimuth = np.deg2rad(polar_deg), np.deg2rad(azimuth_deg)
    k = frame.axes.index(frame.rotation_axis)
    i, j = PLANE_AXES[k]
    u = np.zeros(3)
    u[k], u[i], u[j] = np.cos(polar), np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth)
    u[np.abs(u) < 1e-12] = 0.0  # tilt90az0 is x exactly: no 6e-17 of z to wrap
    return tuple(float(c) for c in u)


def tilt_matrix(text: str, frame: Frame) -> np.ndarray:
    """The smallest rotation that takes the frame's rotation axis to the direction ``text``:
    turn the plane by the azimuth, tilt towards its first axis, turn back. At polar 0 it is
    the identity, so ``mirror30_tilt0az75`` is ``mirror30_z``."""
    polar, azimuth = np.deg2rad(direction_angles(text))
    k = frame.axes.index(frame.rotation_axis)
    j = PLANE_AXES[k][1]

    def about(axis: int, angle: float) -> np.ndarray:
        return rotation_matrices(np.array([angle]), 3, axis)[0]

    return about(k, azimuth) @ about(j, polar) @ about(k, -azimuth)


def wrapped_step(frame: Frame, u: np.ndarray, start: np.ndarray, rng: np.random.Generator,
                  offset: float | None) -> np.ndarray:
    """The step along the unit direction ``u``: ``offset`` (random in [-L, L] if None, L the
    shortest width of the box along ``u``, so that along an axis it is the axis's own [-W, W]),
    then every bounded coordinate wrapped into its bounds. Wrapping keeps starts that are uniform
    in the box uniform, as for the axis translations: the test stays one of the dynamics."""
    moving = [i for i in range(frame.dim) if abs(u[i]) > 1e-12]
    widths = [(frame.bounds[frame.axes[i]][1] - frame.bounds[frame.axes[i]][0]) / abs(u[i]) for i in moving]
    n = start.shape[0]
    length = min(widths)
    delta = rng.uniform(-length, length, size=n) if offset is None else np.full(n, offset)
    moved = start + delta[:, None] * u[None, :]
    for i in moving:
        lo, hi = frame.bounds[frame.axes[i]]
        moved[:, i] = lo + np.mod(moved[:, i] - lo, hi - lo)
    return moved - start
