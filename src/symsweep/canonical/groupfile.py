"""``group.yaml``: a detected group, in a form that an RL user plugs in.

The file names the group by its **generators**, as the transform specs a sweep ran
(``c4``, ``reflect_x``, ``rotate_z``, ``mirror45_z``...), together with the **schema** (frame
and fields) they act on, so that it says everything needed to act on an observation without
the sweep that found it::

    symsweep_group: 2
    group: {name: C4, order: 4, escnn: rot2dOnR2(N=4)}          # optional; checked if given
    generators: [c4]                                            # the exact group
    approximate:                                                # optional: a larger group, approximately
      group: {name: SO(2), order: inf, escnn: rot2dOnR2(N=-1)}
      generators: [rotate]
      within_tv: 0.2
    use: exact                                                  # or approximate; default exact
    reference: [q1]                                             # optional (docs/canonical.md)
    schema: {frame: {...}, fields: {...}}
    source: {experiment: pusher, env: pusher, policy: rl1, mode: observational}  # optional
    evidence: {symmetric: [...], broken: {c3: 54.2}, ...}      # optional; broken is checked

Each group is always what its generators generate (:func:`symsweep.groups.algebra.generate`);
a ``group`` entry is a statement a reader can check, and a file whose statement disagrees with
its generators is refused, naming the file and key. Only elements about the frame's rotation
axis (rotations and mirrors, fixed or all of them) can be generators: translations and
out-of-plane elements are not part of the group symsweep builds on.

``generators`` is the **exact** group: the one a rule builds on unless ``use: approximate``.
No element of it may be one that ``evidence.broken`` lists (a cell read it asymmetric): a
version-1 file written before the exact group existed may hold one (``[rotate]`` beside a
broken ``c3``), and is refused with what to do; any other version-1 file reads as it always did.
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
    Element,
    Group,
    element,
    generate,
)
from symsweep.groups.gspaces import escnn_gspace
from symsweep.schema.fields import Schema
from symsweep.schema.parse import parse_schema
from symsweep.schema.transforms import parse_transform
from symsweep.util.containers import plain
from symsweep.util.errors import ConfigError, TransformError

VERSION = 2
READS = (1, 2)  # version 1: no approximate group, no ``use``
PLACEABLE = (ROTATION, MIRROR, ALL_ROTATIONS, ALL_MIRRORS)
KEYS = ("symsweep_group", "group", "generators", "approximate", "use", "reference", "schema", "source", "evidence")
EXACT, APPROXIMATE = "exact", "approximate"


@dataclass(frozen=True)
class Approximate:
    """A larger group that holds only within a margin: its generators, the group, and the TV
    its elements are guaranteed to move the data by at most."""

    generators: tuple[str, ...]
    group: Group
    within_tv: float


@dataclass(frozen=True)
class GroupFile:
    """A group.yaml, parsed and checked: the exact group its generators generate (and any
    approximate one), on its schema; ``group`` is the one in use."""

    generators: tuple[str, ...]  # the exact group's
    schema: Schema
    exact: Group
    reference: tuple[str, ...] = ()
    source: dict[str, Any] = field(default_factory=dict)
    evidence: dict[str, Any] = field(default_factory=dict)
    schema_spec: dict[str, Any] = field(default_factory=dict)  # the schema as written, for round trips
    where: str = "group file"  # what errors about it name (its path)
    approximate: Approximate | None = None
    use: str = EXACT

    @property
    def group(self) -> Group:
        """The group a rule builds on: the exact one, or the approximate one with ``use: approximate``."""
        return self.approximate.group if self.use == APPROXIMATE and self.approximate else self.exact

    @property
    def name(self) -> str:
        return self.group.name

    def _statement(self, group: Group) -> dict[str, Any]:
        order = "inf" if group.order == INF else int(group.order)
        return {"name": group.name, "order": order, "escnn": escnn_gspace(group, self.schema.frame)}

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "symsweep_group": VERSION,
            "group": self._statement(self.exact),
            "generators": list(self.generators),
        }
        if self.approximate is not None:
            out["approximate"] = {"group": self._statement(self.approximate.group),
                                  "generators": list(self.approximate.generators),
                                  "within_tv": self.approximate.within_tv}
        out["use"] = self.use
        if self.reference:
            out["reference"] = list(self.reference)
        out["schema"] = self.schema_spec or self.schema.to_dict()
        if self.source:
            out["source"] = dict(self.source)
        if self.evidence:
            out["evidence"] = dict(self.evidence)
        return out


def build(generators: list[str], schema_spec: Mapping[str, Any], reference: list[str] | None = None,
          where: str = "group", source: dict | None = None, evidence: dict | None = None,
          approximate: Mapping[str, Any] | None = None, use: str = EXACT) -> GroupFile:
    """A :class:`GroupFile` from its parts, every part checked; ``where`` prefixes the errors.
    ``approximate`` is as group.yaml writes it: generators, within_tv (and an optional group)."""
    schema = parse_schema(schema_spec, where=f"{where}: schema")
    exact = _group(generators, schema, where, "generators")
    approx = None if approximate is None else _approximate(approximate, exact, schema, where)
    if use not in (EXACT, APPROXIMATE):
        raise ConfigError(f"{where}: use is {use!r}; it is 'exact' (the default) or 'approximate'")
    if use == APPROXIMATE and approx is None:
        raise ConfigError(f"{where}: use is 'approximate', but the file has no approximate group; "
                          "re-export with --approximate, or set use: exact")
    ref = [] if reference is None else reference
    if isinstance(ref, str) or not isinstance(ref, list | tuple) or not all(isinstance(r, str) for r in ref):
        raise ConfigError(f"{where}: reference must be a list of field names (or 'a-b' differences of point "
                          f"fields), got {reference!r}")
    return GroupFile(tuple(str(g) for g in generators), schema, exact, tuple(ref), dict(source or {}),
                     dict(evidence or {}), dict(plain(schema_spec)), where, approx, use)


def _group(generators: Any, schema: Schema, where: str, key: str) -> Group:
    """The group that ``generators`` (the file's ``key``) generate, each one checked."""
    if isinstance(generators, str) or not isinstance(generators, list | tuple):
        raise ConfigError(f"{where}: {key} must be a list of transform specs, e.g. [c4, reflect_x]; "
                          f"got {generators!r}")
    placed = []
    for i, spec in enumerate(generators):
        loc = f"{where}: {key}[{i}] ({spec!r})"
        try:
            parse_transform(str(spec), schema)
        except TransformError as e:
            raise ConfigError(f"{loc}: {e}") from None
        e = element(str(spec), schema.frame)
        if e.kind not in PLACEABLE:
            raise ConfigError(f"{loc} is a {e.kind} element; a group here holds only rotations and mirrors about "
                              f"the frame's rotation axis ({schema.frame.rotation_axis})")
        placed.append(e)
    return generate(placed)


def _approximate(raw: Any, exact: Group, schema: Schema, where: str) -> Approximate:
    """The ``approximate`` entry: a group holding the exact one, and the TV it holds within."""
    if not isinstance(raw, Mapping):
        raise ConfigError(f"{where}: approximate must be a mapping with generators and within_tv")
    unknown = [k for k in raw if k not in ("group", "generators", "within_tv")]
    if unknown:
        raise ConfigError(f"{where}: unknown key approximate.{unknown[0]}; approximate has group, generators "
                          "and within_tv")
    if "generators" not in raw:
        raise ConfigError(f"{where}: missing key approximate.generators")
    group = _group(raw["generators"], schema, where, "approximate.generators")
    tv = raw.get("within_tv")
    if isinstance(tv, bool) or not isinstance(tv, int | float) or not 0 <= tv <= 1:
        raise ConfigError(f"{where}: approximate.within_tv must be a number in [0, 1] (the TV distance the group "
                          f"holds within), got {tv!r}")
    if not all(group.contains(Element("", kind, "", 0.0, turn)) for kind, turn in _some_elements(exact)):
        raise ConfigError(f"{where}: approximate.generators generate {group.name}, which does not hold the exact "
                          f"group {exact.name}; an approximate group is a larger one")
    approx = Approximate(tuple(str(g) for g in raw["generators"]), group, float(tv))
    if raw.get("group") is not None:
        _check_statement(raw["group"], group, list(approx.generators), where, "approximate.group")
    return approx


def _some_elements(group: Group) -> list[tuple[str, Any]]:
    """Elements that pin a group down: all of a finite one; for SO(2), O(2), the families."""
    if group.n != INF:
        return group.elements()
    return [(ALL_ROTATIONS, None)] + ([(ALL_MIRRORS, None)] if group.mirror is not None else [])


def parse(raw: Any, where: str) -> GroupFile:
    """Check a group file's contents (already read as YAML); errors name ``where`` and the key."""
    if not isinstance(raw, Mapping):
        raise ConfigError(f"{where}: a group file is a mapping with generators and schema, got {type(raw).__name__}")
    unknown = [k for k in raw if k not in KEYS]
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; a group file has {', '.join(KEYS)}")
    version = raw.get("symsweep_group", VERSION)
    if version not in READS:
        raise ConfigError(f"{where}: symsweep_group is {version!r}; this symsweep reads versions "
                          f"{', '.join(map(str, READS))}")
    for key in ("generators", "schema"):
        if key not in raw:
            raise ConfigError(f"{where}: missing key {key!r}")
    for key in ("source", "evidence"):
        if not isinstance(raw.get(key) or {}, Mapping):
            raise ConfigError(f"{where}: {key} must be a mapping")
    gf = build(raw["generators"], raw["schema"], raw.get("reference"), where, raw.get("source"), raw.get("evidence"),
               raw.get("approximate"), raw.get("use", EXACT))
    if raw.get("group") is not None:
        _check_statement(raw["group"], gf.exact, list(gf.generators), where, "group")
    _check_evidence(gf, version, where)
    return gf


def _check_statement(stated: Any, group: Group, gens: list[str], where: str, key: str) -> None:
    """A ``group`` entry must say what its generators generate: a typo'd name is a wrong group."""
    if not isinstance(stated, Mapping):
        raise ConfigError(f"{where}: {key} must be a mapping such as {{name: D4, order: 8}}")
    have = {"name": group.name, "order": "inf" if group.order == INF else int(group.order)}
    gens_key = "generators" if key == "group" else "approximate.generators"
    for k in ("name", "order"):
        if k in stated and str(stated[k]) != str(have[k]):
            raise ConfigError(f"{where}: {key}.{k} is {stated[k]!r}, but {gens_key} {gens} generate {have['name']} "
                              f"(order {have['order']}); fix {key}.{k} or the generators")
    unknown = [k for k in stated if k not in ("name", "order", "escnn")]
    if unknown:
        raise ConfigError(f"{where}: unknown key {key}.{unknown[0]}; {key} has name, order and escnn")


def _check_evidence(gf: GroupFile, version: Any, where: str) -> None:
    """The exact group holds no element that ``evidence.broken`` lists as read asymmetric."""
    broken = gf.evidence.get("broken") or {}
    names = list(broken) if isinstance(broken, Mapping | list | tuple) else []
    held = [n for n in names if gf.exact.contains(element(str(n), gf.schema.frame))]
    if not held:
        return
    said = (f"{where}: generators {list(gf.generators)} generate {gf.exact.name}, which holds {held[0]}, read "
            "asymmetric (evidence.broken)")
    if version == 1:
        raise ConfigError(f"{said}; this version-1 file predates the exact group: re-export it with python -m "
                          "symsweep.export (the exact group, and this one as approximate)")
    raise ConfigError(f"{said}; the exact group must hold no broken element: put this group under approximate "
                      "(with use: approximate), or fix evidence.broken")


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
