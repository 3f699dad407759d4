"""Field schemas: which columns are geometric objects, and how a group element acts on each.

A schema is the one place where symsweep learns what a column *means*. Every system, the
built-in simulators, any gymnasium environment and any external Parquet file, is described by
the same two things:

* a :class:`Frame`: ``2d`` or ``3d``, with named axes and optional domain bounds (the bounds
  are what translations wrap into);
* a mapping of :class:`Field` objects: a kind (``point``, ``vector``, ...) and its columns.

A group element of the frame is an orthogonal matrix ``R`` and an offset ``b`` per trajectory
(``x -> R x + b``). Each kind says how it transforms under that element, so a transform never
needs to know which system it is acting on. Columns that no field lists are carried through
the rollout file but never reach the discriminator.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from symsweep.util.errors import SchemaError

KINDS = ("point", "vector", "axial", "angle", "relative_angle", "angular_rate", "scalar", "discrete")

#: Kinds whose value is an angle (wrapped, optionally stored as a (cos, sin) pair).
ANGLE_KINDS = ("angle", "relative_angle")

#: For each axis of a 3d frame, the in-plane basis (e1, e2) with (e1, e2, axis) right-handed:
#: angles about the axis are measured counter-clockwise in it, and rotations about it turn it.
PLANE_AXES = {0: (1, 2), 1: (2, 0), 2: (0, 1)}


def wrap_angle(theta: np.ndarray) -> np.ndarray:
    """Wrap angles into [-pi, pi), so equal headings always compare equal."""
    out = (np.asarray(theta) + np.pi) % (2.0 * np.pi) - np.pi
    # Just below an odd multiple of pi, the mod rounds up to 2*pi and lands on +pi.
    return np.where(out >= np.pi, out - 2.0 * np.pi, out)


@dataclass(frozen=True)
class Frame:
    """The coordinate frame that transforms act in.

    ``origin`` is where rotations and reflections are centred (default 0): a system whose
    mirror plane is not at 0, such as a valley at x = -pi/6, moves it there. ``normal`` names the implicit out-of-plane axis of a 2d frame (so ``rotate_z`` reads
    naturally); ``rotation_axis`` is the axis that a bare ``c4`` or ``rotate`` turns about in
    a 3d frame.
    """

    dim: int
    axes: tuple[str, ...]
    bounds: dict[str, tuple[float, float]] = field(default_factory=dict)
    anchor: str | None = None
    normal: str = "z"
    rotation_axis: str = "z"
    origin: tuple[float, ...] = ()

    @property
    def origin_vector(self) -> np.ndarray:
        """The point that rotations turn about and reflections mirror through."""
        return np.asarray(self.origin or (0.0,) * self.dim, dtype=np.float64)

    def axis_index(self, name: str) -> int:
        try:
            return self.axes.index(name)
        except ValueError:
            raise SchemaError(
                f"axis {name!r} is not in the frame's axes {list(self.axes)}"
            ) from None


@dataclass(frozen=True)
class Field:
    """One geometric quantity spread over one or more columns.

    ``about`` is the rotation axis an angle is measured about (3d frames only; 2d angles are
    always in the plane). ``encoding`` is ``scalar`` for a raw angle in radians or ``cossin``
    for a (cos, sin) pair. ``feed`` says whether the discriminator sees the field: action
    fields are often transformed (for equivariance tests) but not fed.
    """

    name: str
    kind: str
    columns: tuple[str, ...]
    about: str | None = None
    encoding: str = "scalar"
    feed: bool = True
    #: discrete fields only: transform token (``reflect_x``, ``c2``) -> permutation of the values
    permutations: dict[str, tuple[int, ...]] = field(default_factory=dict)


@dataclass(frozen=True)
class Schema:
    frame: Frame
    fields: tuple[Field, ...]

    @property
    def columns(self) -> list[str]:
        """Every column any field names, in schema order."""
        return [c for f in self.fields for c in f.columns]

    @property
    def fed_fields(self) -> tuple[Field, ...]:
        return tuple(f for f in self.fields if f.feed)

    @property
    def acted_fields(self) -> tuple[Field, ...]:
        """The fields a labelled dataset transforms: the fed ones, plus the translation anchor."""
        return tuple(f for f in self.fields if f.feed or f.name == self.frame.anchor)

    @property
    def anchor_columns(self) -> list[str]:
        """The columns of the translation anchor (whose start wrapped translations keep in
        bounds), or none when the frame has no anchor."""
        return list(self.field(self.frame.anchor).columns) if self.frame.anchor else []

    @property
    def fed_columns(self) -> list[str]:
        return [c for f in self.fed_fields for c in f.columns]

    def field(self, name: str) -> Field:
        for f in self.fields:
            if f.name == name:
                return f
        raise SchemaError(f"schema has no field {name!r}; fields are {[f.name for f in self.fields]}")

    def to_dict(self) -> dict[str, Any]:
        """The plain form stored in Parquet metadata, so a file describes itself."""
        frame = {
            "dim": self.frame.dim,
            "axes": list(self.frame.axes),
            "bounds": {k: list(v) for k, v in self.frame.bounds.items()},
            "anchor": self.frame.anchor,
            "normal": self.frame.normal,
            "rotation_axis": self.frame.rotation_axis,
            "origin": dict(zip(self.frame.axes, self.frame.origin_vector.tolist(), strict=True)),
        }
        fields = {}
        for f in self.fields:
            d: dict[str, Any] = {"kind": f.kind, "columns": list(f.columns)}
            if f.about is not None:
                d["about"] = f.about
            if f.encoding != "scalar":
                d["encoding"] = f.encoding
            if not f.feed:
                d["feed"] = False
            if f.permutations:
                d["permutations"] = {k: list(v) for k, v in f.permutations.items()}
            fields[f.name] = d
        return {"frame": frame, "fields": fields}

    # ------------------------------------------------------------------ group action

    def apply(
        self,
        columns: Mapping[str, np.ndarray],
        R: np.ndarray,
        b: np.ndarray,
        row_traj: np.ndarray,
        fields: tuple[Field, ...] | None = None,
        dtype: type = np.float32,
    ) -> dict[str, np.ndarray]:
        """Act with per-trajectory elements ``(R[n], b[n])`` on flat per-row columns.

        ``row_traj`` maps each row to its trajectory, so one vectorised pass transforms every
        row with its own trajectory's element. Columns outside the schema (or outside
        ``fields``, when given) pass through. Results are float32, the trajectory files'
        precision, unless ``dtype`` asks for more (the canonical forms compare to 1e-9).
        """
        out = dict(columns)
        Rr = R[row_traj]  # (rows, d, d)
        br = b[row_traj]
        det = np.linalg.det(R)[row_traj]
        for f in self.fields if fields is None else fields:
            out.update(self._apply_field(f, columns, Rr, br, det, dtype))
        return out

    def _apply_field(self, f: Field, cols: Mapping[str, np.ndarray], Rr, br, det, dtype: type = np.float32) -> dict:
        def stack(names):
            return np.stack([np.asarray(cols[c], dtype=np.float64) for c in names], axis=-1)

        def unstack(arr):
            return {c: arr[..., i].astype(dtype) for i, c in enumerate(f.columns)}

        if f.kind in ("scalar", "discrete"):
            return {}  # discrete values are permuted per token, by Transform.apply
        if f.kind in ("point", "vector", "axial"):
            if f.kind == "point":
                o = self.frame.origin_vector
                v = np.einsum("rij,rj->ri", Rr, stack(f.columns) - o) + o + br
            else:
                v = np.einsum("rij,rj->ri", Rr, stack(f.columns))
                if f.kind == "axial":
                    v = v * det[:, None]
            return unstack(v)
        if f.kind == "angle":
            e1, e2 = self._plane(f)
            c, s = self._cos_sin(f, cols)
            # u = c e1 + s e2; u' = R u; read u' back in the same plane basis.
            c2 = Rr[:, e1, e1] * c + Rr[:, e1, e2] * s
            s2 = Rr[:, e2, e1] * c + Rr[:, e2, e2] * s
            return self._store_angle(f, c2, s2, dtype)
        # relative_angle, angular_rate: only the orientation of the plane matters.
        sign = self._plane_orientation(f, Rr, det)
        if f.kind == "angular_rate":
            return {f.columns[0]: (sign * np.asarray(cols[f.columns[0]], np.float64)).astype(dtype)}
        c, s = self._cos_sin(f, cols)
        return self._store_angle(f, c, sign * s, dtype)

    def _plane(self, f: Field) -> tuple[int, int]:
        if self.frame.dim == 2:
            return 0, 1
        return PLANE_AXES[self.frame.axis_index(f.about or self.frame.rotation_axis)]

    def _normal_index(self, f: Field) -> int | None:
        if self.frame.dim == 2:
            return None
        return self.frame.axis_index(f.about or self.frame.rotation_axis)

    def _plane_orientation(self, f: Field, Rr: np.ndarray, det: np.ndarray) -> np.ndarray:
        """+1 where the element keeps the sense of rotation in the field's plane, -1 where it flips it."""
        k = self._normal_index(f)
        if k is None:
            return np.sign(det)
        return np.sign(det) * np.sign(Rr[:, k, k])

    @staticmethod
    def _cos_sin(f: Field, cols) -> tuple[np.ndarray, np.ndarray]:
        if f.encoding == "cossin":
            return (np.asarray(cols[f.columns[0]], np.float64), np.asarray(cols[f.columns[1]], np.float64))
        theta = np.asarray(cols[f.columns[0]], np.float64)
        return np.cos(theta), np.sin(theta)

    @staticmethod
    def _store_angle(f: Field, c: np.ndarray, s: np.ndarray, dtype: type = np.float32) -> dict[str, np.ndarray]:
        if f.encoding == "cossin":
            return {f.columns[0]: c.astype(dtype), f.columns[1]: s.astype(dtype)}
        return {f.columns[0]: wrap_angle(np.arctan2(s, c)).astype(dtype)}

    def check_values(self, columns: Mapping[str, np.ndarray], where: str, atol: float = 1e-3) -> None:
        """Data checks a schema implies: a (cos, sin) pair must lie on the unit circle."""
        for f in self.fields:
            if f.kind in ANGLE_KINDS and f.encoding == "cossin":
                c, s = (np.asarray(columns[col], np.float64) for col in f.columns)
                off = np.abs(np.hypot(c, s) - 1.0)
                if off.size and off.max() > atol:
                    i = int(np.argmax(off))
                    raise SchemaError(
                        f"{where}: field {f.name!r} is a (cos, sin) pair, but {f.columns[0]}^2 + {f.columns[1]}^2 is "
                        f"{np.hypot(c[i], s[i]) ** 2:.4g} at row {i}, not 1; is it really an angle pair?"
                    )

    def fits(self, R: np.ndarray, atol: float = 1e-9) -> str | None:
        """Why elements ``R`` cannot act on this schema, or None if they can.

        An angle measured about an axis is only meaningful if the element maps that axis to
        itself (up to sign); turning a yaw about z by a rotation about x has no answer. Only
        the fields a dataset is transformed on count: an unfed command field does not block a
        transform of the fed ones.
        """
        for f in self.acted_fields:
            if f.kind not in ("angle", "relative_angle", "angular_rate"):
                continue
            k = self._normal_index(f)
            if k is None:
                continue
            col = np.abs(R[:, :, k])
            off = np.delete(col, k, axis=1)
            if np.any(off > atol):
                axis = self.frame.axes[k]
                return (
                    f"field {f.name!r} is an {f.kind} about {axis}, and the transform moves the {axis} axis "
                    f"out of itself, so the {f.kind} has no transformed value"
                )
        return None

