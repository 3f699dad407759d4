"""A schema from config: YAML (or an OmegaConf node, or a plain dict) into a :class:`Schema`.

Parsing is kept apart from :mod:`symsweep.schema.fields` (what the kinds mean and how a group element
acts on them) because it is where users' mistakes land: every check here names the offending
field, so a bad schema fails with a message that says what to fix before any data is touched.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from symsweep.schema.fields import ANGLE_KINDS, KINDS, Field, Frame, Schema
from symsweep.util.containers import plain
from symsweep.util.errors import SchemaError


def parse_frame(spec: Mapping[str, Any]) -> Frame:
    spec = plain(spec)
    if not isinstance(spec, Mapping):
        raise SchemaError(f"schema.frame must be a mapping, got {spec!r}")
    dim = spec.get("dim")
    if isinstance(dim, str):
        dim = {"2d": 2, "3d": 3}.get(dim.lower(), dim)
    if isinstance(dim, str):
        dim = {"1d": 1}.get(dim.lower(), dim)
    if dim not in (1, 2, 3):
        raise SchemaError(f"schema.frame.dim must be 1d, 2d or 3d, got {spec.get('dim')!r}")
    default_axes = ("x", "y", "z")[:dim]
    axes = tuple(spec.get("axes") or default_axes)
    if len(axes) != dim or len(set(axes)) != dim:
        raise SchemaError(f"schema.frame.axes must name {dim} distinct axes for a {dim}d frame, got {list(axes)}")
    bounds = {}
    for name, lohi in (spec.get("bounds") or {}).items():
        if name not in axes:
            raise SchemaError(f"schema.frame.bounds names axis {name!r}, which is not in axes {list(axes)}")
        if not (isinstance(lohi, list | tuple) and len(lohi) == 2 and float(lohi[0]) < float(lohi[1])):
            raise SchemaError(f"schema.frame.bounds.{name} must be [low, high] with low < high, got {lohi!r}")
        bounds[name] = (float(lohi[0]), float(lohi[1]))
    origin_spec = spec.get("origin") or {}
    unknown = [a for a in origin_spec if a not in axes]
    if unknown:
        raise SchemaError(f"schema.frame.origin names axis {unknown[0]!r}, which is not in axes {list(axes)}")
    origin = tuple(float(origin_spec.get(a, 0.0)) for a in axes)
    normal = spec.get("normal", "z")
    rotation_axis = spec.get("rotation_axis", axes[-1] if dim == 3 else normal)
    if dim == 3 and rotation_axis not in axes:
        raise SchemaError(f"schema.frame.rotation_axis {rotation_axis!r} is not in axes {list(axes)}")
    return Frame(
        dim=dim,
        axes=axes,
        bounds=bounds,
        anchor=spec.get("anchor"),
        normal=normal,
        rotation_axis=rotation_axis,
        origin=origin,
    )


def parse_schema(spec: Mapping[str, Any], where: str = "schema") -> Schema:
    """Build a :class:`Schema` from config, with errors that name the offending field."""
    spec = plain(spec)
    if not isinstance(spec, Mapping) or "frame" not in spec or "fields" not in spec:
        raise SchemaError(f"{where} must have 'frame' and 'fields' entries")
    frame = parse_frame(spec["frame"])
    raw_fields = spec["fields"]
    if not isinstance(raw_fields, Mapping) or not raw_fields:
        raise SchemaError(f"{where}.fields must be a non-empty mapping of field name to {{kind, columns}}")
    fields = []
    seen: dict[str, str] = {}
    for name, fs in raw_fields.items():
        loc = f"{where}.fields.{name}"
        if not isinstance(fs, Mapping):
            raise SchemaError(f"{loc} must be a mapping with 'kind' and 'columns'")
        kind = fs.get("kind")
        if kind not in KINDS:
            raise SchemaError(f"{loc}.kind is {kind!r}; known kinds are {', '.join(KINDS)}")
        cols = fs.get("columns")
        if cols is None and ("obs" in fs or "action" in fs):
            # Index form, for gymnasium envs: obs: [0, 1] means columns obs_0, obs_1.
            idx = {"obs": fs.get("obs") or [], "action": fs.get("action") or []}
            if not all(isinstance(i, int) and not isinstance(i, bool) and i >= 0 for v in idx.values() for i in v):
                raise SchemaError(f"{loc}: obs/action indices must be non-negative integers, got {idx}")
            cols = [f"obs_{i}" for i in idx["obs"]] + [f"action_{i}" for i in idx["action"]]
        if isinstance(cols, str):
            cols = [cols]
        if not cols or not all(isinstance(c, str) for c in cols):
            raise SchemaError(f"{loc}.columns must be a non-empty list of column names")
        cols = tuple(cols)
        encoding = fs.get("encoding", "cossin" if kind in ANGLE_KINDS and len(cols) == 2 else "scalar")
        _check_arity(loc, kind, cols, encoding, frame)
        about = fs.get("about")
        if about is not None:
            if frame.dim == 2:
                raise SchemaError(f"{loc}.about is only meaningful in a 3d frame; 2d angles are in the plane")
            frame.axis_index(about)
        for c in cols:
            if c in seen:
                raise SchemaError(f"{loc} uses column {c!r}, which field {seen[c]!r} already uses")
            seen[c] = name
        perms = _parse_permutations(loc, kind, fs.get("permutations"))
        fields.append(
            Field(name=name, kind=kind, columns=cols, about=about, encoding=encoding,
                  feed=bool(fs.get("feed", True)), permutations=perms)
        )
    if frame.anchor is not None:
        anchors = [f for f in fields if f.name == frame.anchor]
        if not anchors or anchors[0].kind != "point":
            raise SchemaError(f"{where}.frame.anchor {frame.anchor!r} must name a point field")
    return Schema(frame=frame, fields=tuple(fields))


def _parse_permutations(loc: str, kind: str, spec: Any) -> dict[str, tuple[int, ...]]:
    """For a discrete field, e.g. ``{reflect_x: [2, 1, 0]}``: action i becomes action perm[i]."""
    if spec is None:
        return {}
    if kind != "discrete":
        raise SchemaError(f"{loc}.permutations is only for discrete fields")
    perms, sizes = {}, set()
    for token, perm in dict(spec).items():
        perm = tuple(perm)
        if sorted(perm) != list(range(len(perm))):
            raise SchemaError(f"{loc}.permutations.{token} must be a permutation of 0..{len(perm) - 1}, got {list(perm)}")
        perms[str(token)] = perm
        sizes.add(len(perm))
    if len(sizes) > 1:
        raise SchemaError(f"{loc}.permutations must all have the same length, got lengths {sorted(sizes)}")
    return perms


def _check_arity(loc: str, kind: str, cols: tuple[str, ...], encoding: str, frame: Frame) -> None:
    n = len(cols)
    if kind in ("point", "vector"):
        if n != frame.dim:
            raise SchemaError(f"{loc} is a {kind} in a {frame.dim}d frame, so it needs {frame.dim} columns, got {n}")
    elif kind == "axial":
        if frame.dim != 3:
            raise SchemaError(f"{loc} is axial, which needs a 3d frame; in 2d use angular_rate")
        if n != 3:
            raise SchemaError(f"{loc} is axial, so it needs 3 columns, got {n}")
    elif frame.dim == 1 and kind in ("angle", "relative_angle", "angular_rate"):
        raise SchemaError(f"{loc} is an {kind}, which needs a 2d or 3d frame: a 1d frame has no rotations")
    elif kind in ANGLE_KINDS:
        if encoding not in ("scalar", "cossin"):
            raise SchemaError(f"{loc}.encoding must be scalar or cossin, got {encoding!r}")
        want = 2 if encoding == "cossin" else 1
        if n != want:
            raise SchemaError(f"{loc} is an {kind} with {encoding} encoding, so it needs {want} column(s), got {n}")
    elif kind in ("angular_rate", "discrete") and n != 1:
        raise SchemaError(f"{loc} is {kind}, so it needs 1 column, got {n}")
