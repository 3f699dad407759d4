"""``group.yaml``: a detected group, in a form that an RL user plugs in.

The file names the group by its **generators**, as the transform specs a sweep ran
(``c4``, ``reflect_x``, ``rotate_z``, ``mirror45_z``...), together with the **schema** (frame
and fields) they act on, so that it says everything needed to act on an observation without
the sweep that found it::

    symsweep_group: 1
    group: {name: D4, order: 8, escnn: flipRot2dOnR2(N=4)}   # optional; checked if given
    generators: [c4, reflect_x]
    reference: [pos, vel]                                      # optional (docs/canonical.md)
    schema: {frame: {...}, fields: {...}}
    source: {experiment: quick, env: billiard, policy: random, mode: observational}  # optional
    evidence: {symmetric: [...], broken: [...]}                # optional, not read

The group is always what the generators generate (:func:`symsweep.groups.algebra.generate`); the
``group`` entry is a statement a reader can check, and a hand-written file whose statement
disagrees with its generators is refused, naming the file and key. Only elements about the
frame's rotation axis (rotations and mirrors, fixed or all of them) can be generators:
translations and out-of-plane elements are not part of the group symsweep builds on.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from symsweep.data.store import atomic_path
from symsweep.groups.algebra import (
    ALL_MIRRORS,
    ALL_ROTATIONS,
    INF,
    MIRROR,
    ROTATION,
    Group,
    element,
    generate,
)
from symsweep.groups.gspaces import escnn_gspace
from symsweep.schema.fields import Schema
from symsweep.schema.parse import parse_schema
from symsweep.transforms import parse_transform
from symsweep.util.containers import plain
from symsweep.util.errors import ConfigError, TransformError

VERSION = 1
PLACEABLE = (ROTATION, MIRROR, ALL_ROTATIONS, ALL_MIRRORS)
KEYS = ("symsweep_group", "group", "generators", "reference", "schema", "source", "evidence")


@dataclass(frozen=True)
class GroupFile:
    """A group.yaml, parsed and checked: the group its generators generate, on its schema."""

    generators: tuple[str, ...]
    schema: Schema
    group: Group
    reference: tuple[str, ...] = ()
    source: dict[str, Any] = field(default_factory=dict)
    evidence: dict[str, Any] = field(default_factory=dict)
    schema_spec: dict[str, Any] = field(default_factory=dict)  # the schema as written, for round trips
    where: str = "group file"  # what errors about it name (its path)

    @property
    def name(self) -> str:
        return self.group.name

    def to_dict(self) -> dict[str, Any]:
        order = "inf" if self.group.order == INF else int(self.group.order)
        out: dict[str, Any] = {
            "symsweep_group": VERSION,
            "group": {"name": self.group.name, "order": order,
                      "escnn": escnn_gspace(self.group, self.schema.frame)},
            "generators": list(self.generators),
        }
        if self.reference:
            out["reference"] = list(self.reference)
        out["schema"] = self.schema_spec or self.schema.to_dict()
        if self.source:
            out["source"] = dict(self.source)
        if self.evidence:
            out["evidence"] = dict(self.evidence)
        return out


def build(generators: list[str], schema_spec: Mapping[str, Any], reference: list[str] | None = None,
          where: str = "group", source: dict | None = None, evidence: dict | None = None) -> GroupFile:
    """A :class:`GroupFile` from its parts, every part checked; ``where`` prefixes the errors."""
    schema = parse_schema(schema_spec, where=f"{where}: schema")
    if isinstance(generators, str) or not isinstance(generators, list | tuple):
        raise ConfigError(f"{where}: generators must be a list of transform specs, e.g. [c4, reflect_x]; "
                          f"got {generators!r}")
    placed = []
    for i, spec in enumerate(generators):
        loc = f"{where}: generators[{i}] ({spec!r})"
        try:
            parse_transform(str(spec), schema)
        except TransformError as e:
            raise ConfigError(f"{loc}: {e}") from None
        e = element(str(spec), schema.frame)
        if e.kind not in PLACEABLE:
            raise ConfigError(f"{loc} is a {e.kind} element; a group here holds only rotations and mirrors about "
                              f"the frame's rotation axis ({schema.frame.rotation_axis})")
        placed.append(e)
    ref = [] if reference is None else reference
    if isinstance(ref, str) or not isinstance(ref, list | tuple) or not all(isinstance(r, str) for r in ref):
        raise ConfigError(f"{where}: reference must be a list of field names (or 'a-b' differences of point "
                          f"fields), got {reference!r}")
    return GroupFile(tuple(str(g) for g in generators), schema, generate(placed), tuple(ref), dict(source or {}),
                     dict(evidence or {}), dict(plain(schema_spec)), where)


def parse(raw: Any, where: str) -> GroupFile:
    """Check a group file's contents (already read as YAML); errors name ``where`` and the key."""
    if not isinstance(raw, Mapping):
        raise ConfigError(f"{where}: a group file is a mapping with generators and schema, got {type(raw).__name__}")
    unknown = [k for k in raw if k not in KEYS]
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; a group file has {', '.join(KEYS)}")
    version = raw.get("symsweep_group", VERSION)
    if version != VERSION:
        raise ConfigError(f"{where}: symsweep_group is {version!r}; this symsweep reads version {VERSION}")
    for key in ("generators", "schema"):
        if key not in raw:
            raise ConfigError(f"{where}: missing key {key!r}")
    for key in ("source", "evidence"):
        if not isinstance(raw.get(key) or {}, Mapping):
            raise ConfigError(f"{where}: {key} must be a mapping")
    gf = build(raw["generators"], raw["schema"], raw.get("reference"), where, raw.get("source"), raw.get("evidence"))
    stated = raw.get("group")
    if stated is not None:
        if not isinstance(stated, Mapping):
            raise ConfigError(f"{where}: group must be a mapping such as {{name: D4, order: 8}}")
        _check_statement(stated, gf, where)
    return gf


def _check_statement(stated: Mapping[str, Any], gf: GroupFile, where: str) -> None:
    """The ``group`` entry must say what the generators generate: a typo'd name is a wrong group."""
    have = gf.to_dict()["group"]
    for key in ("name", "order"):
        if key in stated and str(stated[key]) != str(have[key]):
            raise ConfigError(f"{where}: group.{key} is {stated[key]!r}, but generators {list(gf.generators)} "
                              f"generate {have['name']} (order {have['order']}); fix group.{key} or the generators")
    unknown = [k for k in stated if k not in ("name", "order", "escnn")]
    if unknown:
        raise ConfigError(f"{where}: unknown key group.{unknown[0]}; group has name, order and escnn")


def load(path: str | Path) -> GroupFile:
    """Read and check ``path``; every error names the file and the key."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such group file (write one with python -m symsweep.export, or by hand: "
                          "docs/canonical.md)")
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise ConfigError(f"{path}: not valid YAML ({e})") from None
    return parse(raw, str(path))


def dump(gf: GroupFile, path: str | Path, header: str = "") -> Path:
    """Write ``gf`` to ``path`` atomically (a reader never sees half a file)."""
    path = Path(path)
    text = "".join(f"# {line}\n" for line in header.splitlines()) + yaml.safe_dump(gf.to_dict(), sort_keys=False, default_flow_style=None, width=110)
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return path
