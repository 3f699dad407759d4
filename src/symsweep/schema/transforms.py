"""Candidate group elements: the paper's Table 1 plus the identity control.

A transform spec is a ``+``-joined list of tokens, applied left to right::

    identity                  the control: nothing changes
    c<n>[_<axis>]             rotation by 360/n degrees (c2, c3, c4, c6, c8, or any n)
    rotate[_<axis>]           rotation by an angle drawn uniformly for each trajectory
    reflect_<axis>            negate that coordinate (mirror across the plane axis = 0)
    translate_<axis>          shift along the axis by a random offset within the bounds

and the fixed elements a scan sweeps over (``range()`` in a Hydra sweep, conf/transform/*_by):

    rot<deg>[_<axis>]         rotation by exactly deg degrees (rot45, rot-22.5_z)
    mirror<deg>[_<axis>]      reflection across the line at deg degrees from the first axis
                              (in 3d: across the plane through the rotation axis at that angle)
    shift<offset>_<axis>      shift along the axis by exactly offset, wrapped into the bounds

In a 3d frame the axis of any of these may be a direction on the sphere, ``tilt<polar>az<azimuth>``
(degrees): the frame's rotation axis tilted by ``polar`` towards the in-plane direction at
``azimuth`` from the plane's first axis (with z the rotation axis, ``tilt90az0`` is x and
``tilt0az0`` is z). Then ``rot<deg>_<dir>``, ``c<n>_<dir>`` and ``rotate_<dir>`` turn about
that direction, ``reflect_<dir>`` mirrors across the plane whose normal it is,
``translate_<dir>`` and ``shift<offset>_<dir>`` move along it (each bounded coordinate wrapped
into its bounds), and ``mirror<deg>_<dir>`` mirrors across the plane through it at ``deg`` from
the image of the plane's first axis under the smallest rotation that takes the rotation axis to
the direction. These are what the search (:mod:`symsweep.search`) proposes when the data's axes
are not the system's: every element it can find has a name a cell can run, and a comma-free
one, so it passes through Hydra overrides and closure rounds unquoted.

so ``c4+reflect_x`` rotates by 90 degrees and then mirrors x, ``rot90`` is ``c4``, ``mirror0``
is ``reflect_y`` and ``mirror45`` swaps x and y. Rotations without an axis turn
about the frame's rotation axis (the plane itself in 2d). Everything is checked against the
schema by :func:`parse_transform` before any data is touched, so a transform that the frame
cannot have fails at once with a message that names it.

Translations wrap: the offset is drawn uniformly in [-W, W] (W the domain width, as the paper
says: "randomly add or subtract a value within domain bounds") and then adjusted so that the
anchor's *starting* position wraps back into the domain. When starts are uniform over the
domain box, translated starts are uniform too, so the initial distribution is unchanged and
the test is one of the dynamics alone.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace

import numpy as np

from symsweep.schema.fields import PLANE_AXES, Frame, Schema
from symsweep.schema.geometry import DIRECTION as _DIRECTION
from symsweep.schema.geometry import direction, rotation_matrices, tilt_matrix, wrapped_step
from symsweep.util.errors import TransformError

_AXIS = r"([\w.\-]+)"  # an axis name, or a direction tilt<polar>az<azimuth>
_TOKEN = re.compile(rf"^(?:(identity)|c(\d+)(?:_{_AXIS})?|rotate(?:_{_AXIS})?|reflect_{_AXIS}|translate_{_AXIS})$")
_NUMBER = r"(-?\d+(?:\.\d+)?)"
#: Fixed elements: rot<deg>[_axis], mirror<deg>[_axis], shift<offset>_axis.
_FIXED = re.compile(rf"^(rot|mirror){_NUMBER}(?:_{_AXIS})?$|^shift{_NUMBER}_{_AXIS}$")

#: The paper's row order; the report sorts rows by this and puts anything else after.
PAPER_ORDER = (
    "identity",
    "c2",
    "c3",
    "c4",
    "c6",
    "c8",
    "rotate",
    "rotate_x",
    "rotate_y",
    "rotate_z",
    "reflect_x",
    "reflect_y",
    "reflect_z",
    "translate_x",
    "translate_y",
    "translate_z",
)


@dataclass(frozen=True)
class Token:
    """One generator of a composed transform.

    ``op`` is identity, rotation, reflection or translation. A rotation has ``order`` n (Cn),
    or a fixed ``angle`` (radians), or neither (a uniformly random angle). A reflection
    negates ``axis``, or with an ``angle`` mirrors across the line at that angle in the plane
    about ``axis``. A translation has a fixed ``offset``, or none (a random one).

    ``direction`` (a unit vector in frame coordinates) replaces ``axis`` for a token named
    about a direction on the sphere: the axis of a rotation, the normal of a ``reflect``, the
    line of a translation; a ``mirror<deg>`` or rotation about it is the frame-axis token
    conjugated by ``tilt`` (the smallest rotation taking the rotation axis to the direction).
    """

    op: str
    axis: int | None = None
    order: int | None = None
    name: str = ""
    angle: float | None = None
    offset: float | None = None
    direction: tuple[float, ...] | None = None
    tilt: tuple[tuple[float, ...], ...] | None = None

    @property
    def axis_name(self) -> str:
        """What the token acts along, as its spec names it: ``x``, or ``tilt90az45``."""
        return self.name.rpartition("_")[2]


@dataclass(frozen=True)
class Transform:
    spec: str
    tokens: tuple[Token, ...]
    schema: Schema

    @property
    def is_identity(self) -> bool:
        """Whether every token is the identity element: ``identity``, ``c1``, ``rot0`` (or any
        whole turn) and ``shift0``. Such a cell is an identity control, as a scan's zero is."""
        return all(_is_identity(t, self.schema.frame) for t in self.tokens)

    @property
    def is_random(self) -> bool:
        """Whether each trajectory gets its own element (general rotation, translation)."""
        return any((t.op == "rotate" and t.order is None and t.angle is None)
                   or (t.op == "translate" and t.offset is None) for t in self.tokens)

    def apply(self, columns, R: np.ndarray, b: np.ndarray, row_traj: np.ndarray, fields=None) -> dict[str, np.ndarray]:
        """Act on flat per-row columns with the sampled elements, discrete fields included."""
        out = self.schema.apply(columns, R, b, row_traj, fields)
        for f in self.schema.fields if fields is None else fields:
            if f.kind != "discrete":
                continue
            col = f.columns[0]
            values = np.asarray(columns[col]).astype(np.int64)
            size = len(next(iter(f.permutations.values()))) if f.permutations else 0
            for tok in self.tokens:
                if tok.op in ("reflect", "rotate"):
                    if values.size and (values.min() < 0 or values.max() >= size):
                        raise TransformError(
                            f"field {f.name!r} has value {int(values.max())}, but its permutations cover 0..{size - 1}"
                        )
                    values = np.asarray(f.permutations[tok.name])[values]
            out[col] = values.astype(np.float32)
        return out

    def sample(self, n: int, rng: np.random.Generator, anchor0: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Draw ``n`` elements ``(R[n,d,d], b[n,d])``, one per trajectory.

        A point maps to ``R (x - o) + o + b``, with ``o`` the frame's origin.

        ``anchor0`` holds each trajectory's starting anchor position, which wrapped
        translations need; the running composition moves it as each token acts.
        """
        d = self.schema.frame.dim
        R = np.broadcast_to(np.eye(d), (n, d, d)).copy()
        b = np.zeros((n, d))
        for tok in self.tokens:
            if tok.op == "identity":
                continue
            if tok.op == "translate":
                if anchor0 is None:
                    raise TransformError(f"{self.spec}: translation needs each trajectory's starting anchor position")
                o = self.schema.frame.origin_vector
                start = np.einsum("nij,nj->ni", R, anchor0 - o) + o + b
                if tok.direction is not None:
                    b = b + wrapped_step(self.schema.frame, np.asarray(tok.direction), start, rng, tok.offset)
                    continue
                step = np.zeros((n, d))
                step[:, tok.axis] = _wrapped_offset(self.schema.frame, tok.axis, start[:, tok.axis], rng, tok.offset)
                b = b + step
                continue
            G = _linear(tok, n, d, self.schema.frame, rng)
            R = np.einsum("nij,njk->nik", G, R)
            b = np.einsum("nij,nj->ni", G, b)
        return R, b


def _is_identity(tok: Token, frame: Frame) -> bool:
    if tok.op == "identity":
        return True
    if tok.op == "rotate":
        if tok.order == 1:
            return True
        return tok.angle is not None and np.isclose(np.cos(tok.angle), 1.0, rtol=0.0, atol=1e-15)
    if tok.op == "translate" and tok.offset is not None and tok.direction is not None:
        return tok.offset == 0.0
    if tok.op == "translate" and tok.offset is not None:
        lo, hi = frame.bounds[frame.axes[tok.axis]]
        return bool(np.isclose(np.mod(tok.offset, hi - lo), 0.0, atol=1e-12))
    return False


def _wrapped_offset(frame: Frame, axis: int, start: np.ndarray, rng: np.random.Generator,
                    offset: float | None = None) -> np.ndarray:
    """The step that moves ``start`` by ``offset`` (random in [-W, W] if None), wrapped into the bounds."""
    lo, hi = frame.bounds[frame.axes[axis]]
    width = hi - lo
    delta = rng.uniform(-width, width, size=start.shape) if offset is None else np.full(start.shape, offset)
    wrapped = lo + np.mod(start + delta - lo, width)
    return wrapped - start


def _linear(tok: Token, n: int, d: int, frame: Frame, rng: np.random.Generator) -> np.ndarray:
    if tok.direction is not None and tok.op == "reflect" and tok.tilt is None:
        u = np.asarray(tok.direction)
        return np.broadcast_to(np.eye(d) - 2.0 * np.outer(u, u), (n, d, d)).copy()
    if tok.tilt is not None:
        Q = np.asarray(tok.tilt)
        G = _linear(Token(tok.op, frame.axes.index(frame.rotation_axis), tok.order, tok.name, tok.angle), n, d, frame, rng)
        return np.einsum("ij,njk,lk->nil", Q, G, Q)
    if tok.op == "reflect" and tok.angle is not None:
        # Across the line at angle phi: rotate by -phi, negate the second in-plane axis, rotate back.
        i, j = (0, 1) if d == 2 else PLANE_AXES[tok.axis]
        c, s = np.cos(2.0 * tok.angle), np.sin(2.0 * tok.angle)
        G = np.broadcast_to(np.eye(d), (n, d, d)).copy()
        G[:, i, i], G[:, i, j], G[:, j, i], G[:, j, j] = c, s, s, -c
        return G
    if tok.op == "reflect":
        G = np.broadcast_to(np.eye(d), (n, d, d)).copy()
        G[:, tok.axis, tok.axis] = -1.0
        return G
    if tok.angle is not None:
        theta = np.full(n, tok.angle)
    elif tok.order is not None:
        theta = np.full(n, 2.0 * np.pi / tok.order)
    else:
        theta = rng.uniform(-np.pi, np.pi, size=n)
    return rotation_matrices(theta, d, tok.axis)


def canonical_name(spec: str) -> str:
    return "+".join(part.strip() for part in str(spec).split("+"))


def parse_transform(spec: str, schema: Schema) -> Transform:
    """Parse and validate ``spec`` against ``schema``; raise TransformError before any work."""
    spec = canonical_name(spec)
    frame = schema.frame
    tokens = []
    for part in spec.split("+"):
        fixed = _FIXED.match(part)
        if fixed:
            tokens.append(_fixed_token(part, fixed, frame))
            continue
        m = _TOKEN.match(part)
        if not m:
            raise TransformError(
                f"unknown transform {part!r} in {spec!r}; use identity, c<n>[_axis], rotate[_axis], "
                "reflect_<axis>, translate_<axis>, rot<deg>[_axis], mirror<deg>[_axis] or shift<offset>_<axis>, "
                "joined with '+' (in 3d an axis may be a direction, tilt<polar>az<azimuth>)"
            )
        ident, order, c_axis, r_axis, refl_axis, trans_axis = m.groups()
        if ident:
            tokens.append(Token("identity", name=part))
        elif order is not None:
            n = int(order)
            if n < 1:
                raise TransformError(f"{part!r}: a Cn rotation needs n >= 1")
            tokens.append(_about(Token("rotate", None, n, name=part), c_axis, frame))
        elif part.startswith("rotate"):
            tokens.append(_about(Token("rotate", None, name=part), r_axis, frame))
        elif refl_axis is not None and _DIRECTION.match(refl_axis):
            tokens.append(Token("reflect", name=part, direction=direction(part, refl_axis, frame)))
        elif refl_axis is not None:
            tokens.append(Token("reflect", _in_frame(part, refl_axis, frame), name=part))
        elif _DIRECTION.match(trans_axis):
            tokens.append(_translation_along(part, trans_axis, frame))
        else:
            tokens.append(Token("translate", _translation_axis(part, trans_axis, frame), name=part))
    for f in schema.acted_fields:
        for tok in tokens:
            if f.kind == "discrete" and tok.op in ("reflect", "rotate") and tok.name not in f.permutations:
                raise TransformError(
                    f"transform {spec!r} does not fit the frame: discrete field {f.name!r} has no permutation for "
                    f"{tok.name!r}; add schema.fields.{f.name}.permutations.{tok.name}: [...]"
                )
    transform = Transform(spec=spec, tokens=tuple(tokens), schema=schema)
    # Probe with sampled elements: catches e.g. rotate_x acting on a yaw measured about z.
    probe_rng = np.random.default_rng(0)
    d = frame.dim
    anchor0 = np.zeros((16, d))
    R, _ = transform.sample(16, probe_rng, anchor0)
    why = schema.fits(R)
    if why:
        raise TransformError(f"transform {spec!r} does not fit the frame: {why}")
    return transform


def _fixed_token(part: str, m: re.Match, frame: Frame) -> Token:
    """A rot<deg>, mirror<deg> or shift<offset> token (already matched by ``_FIXED``)."""
    kind, degrees, axis, offset, shift_axis = m.groups()
    if offset is not None:
        if _DIRECTION.match(shift_axis):
            return _translation_along(part, shift_axis, frame, float(offset))
        return Token("translate", _translation_axis(part, shift_axis, frame), name=part, offset=float(offset))
    if frame.dim == 1:
        raise TransformError(f"{part!r}: a 1d frame (axis {frame.axes[0]}) has no rotations or mirror lines; "
                             "use reflect_ or shift<offset>_")
    angle = np.deg2rad(float(degrees))
    op = "rotate" if kind == "rot" else "reflect"
    return _about(Token(op, None, name=part, angle=float(angle)), axis, frame)


def _about(tok: Token, axis: str | None, frame: Frame) -> Token:
    """A rotation or plane mirror ``tok`` about a frame axis, or about a direction (then the
    frame-axis token conjugated by the direction's tilt)."""
    if axis is not None and _DIRECTION.match(axis):
        u = direction(tok.name, axis, frame)
        return replace(tok, direction=u, tilt=tuple(map(tuple, tilt_matrix(axis, frame))))
    return replace(tok, axis=_rotation_axis(tok.name, axis, frame))


def _translation_along(part: str, text: str, frame: Frame, offset: float | None = None) -> Token:
    u = direction(part, text, frame)
    for i, c in enumerate(u):
        name = frame.axes[i]
        if abs(c) > 1e-12 and name not in frame.bounds:
            raise TransformError(f"{part!r} moves along {name}, and needs domain bounds for it: "
                                 f"add schema.frame.bounds.{name}: [low, high]")
    if frame.anchor is None:
        raise TransformError(
            f"{part!r} needs schema.frame.anchor: the point field whose start the wrapped offset keeps in bounds"
        )
    return Token("translate", name=part, offset=offset, direction=u)


def _translation_axis(part: str, axis: str, frame: Frame) -> int:
    index = _in_frame(part, axis, frame)
    name = frame.axes[index]
    if name not in frame.bounds:
        raise TransformError(f"{part!r} needs domain bounds for axis {name!r}: add schema.frame.bounds.{name}: [low, high]")
    if frame.anchor is None:
        raise TransformError(
            f"{part!r} needs schema.frame.anchor: the point field whose start the wrapped offset keeps in bounds"
        )
    return index


def _in_frame(part: str, axis: str, frame: Frame) -> int:
    if axis not in frame.axes:
        raise TransformError(f"{part!r}: axis {axis!r} is not in this {frame.dim}d frame's axes {list(frame.axes)}")
    return frame.axes.index(axis)


def _rotation_axis(part: str, axis: str | None, frame: Frame) -> int | None:
    if frame.dim == 1:
        raise TransformError(f"{part!r}: a 1d frame (axis {frame.axes[0]}) has no rotations; use reflect_ or translate_")
    if frame.dim == 2:
        if axis is not None and axis != frame.normal:
            raise TransformError(
                f"{part!r}: a 2d frame (axes {', '.join(frame.axes)}) only rotates in its plane, about "
                f"{frame.normal}; a rotation about {axis} needs a 3d frame"
            )
        return None
    return _in_frame(part, axis or frame.rotation_axis, frame)


def sort_key(name: str) -> tuple[int, str, float, str]:
    """Paper order first, then anything else alphabetically, a scan's elements by their number
    (rot5 before rot10); matched variants follow their base."""
    base, _, suffix = name.partition("@")
    idx = PAPER_ORDER.index(base) if base in PAPER_ORDER else len(PAPER_ORDER)
    family, value = scan_point(base) or (base, 0.0)
    return (idx, family, value, base + ("~" + suffix if suffix else ""))


def scan_point(name: str) -> tuple[str, float] | None:
    """A fixed element's scan family and parameter (``rot45_z`` -> ``("rot_z", 45.0)``,
    ``shift0.5_x`` -> ``("shift_x", 0.5)``); None for any other transform name."""
    fixed = _FIXED.match(name)
    if fixed is None:
        return None
    kind, degrees, axis, offset, shift_axis = fixed.groups()
    if offset is not None:
        return f"shift_{shift_axis}", float(offset)
    return (f"{kind}_{axis}" if axis else kind), float(degrees)
