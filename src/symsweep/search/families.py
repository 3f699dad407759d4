"""The families of isometries the search moves through, each a circle of named transforms.

A family is one parameter (an angle, in degrees) and a period, and each of its points is an
ordinary transform spec (:mod:`symsweep.schema.transforms`), so every candidate the search scores
acts on every geometric field of the schema exactly as a named cell would, and every element
it proposes can become a cell under the name it was scored by:

* ``mirror``: the circle of mirror lines of the plane (2d), or of mirror planes through the
  frame's rotation axis (3d), ``mirror<deg>``; period 180;
* ``rot``: the rotations about that axis, ``rot<deg>``; period 360. The discrete orders
  ``c2`` ... ``c8`` are its points at 360/n, and seed its starts.

The rotation by a random angle (``rotate``) is the rotation family as a whole; it is scored
as one point, and certified as one cell, so a search that finds C4 also shows SO(2) broken.

Rotation axes and mirror normals off the frame's rotation axis (the sphere of 3d axes) and
translation directions are not families here yet: the transform grammar names rotations only
about a frame axis, and a candidate the grammar cannot name could not become a cell
(docs/search.md, "not done").
"""

from __future__ import annotations

from dataclasses import dataclass

from symsweep.schema.fields import Schema
from symsweep.util.errors import ConfigError

#: The named transforms the starts are seeded from, as points of each family (degrees):
#: the mirrors reflect_y, mirror45, reflect_x, mirror135 and the rotations c8 ... c2.
NAMED_STARTS = {
    "mirror": (0.0, 45.0, 90.0, 135.0),
    "rot": (45.0, 60.0, 90.0, 120.0, 135.0, 180.0, 225.0, 240.0, 270.0, 300.0, 315.0),
}
PERIODS = {"mirror": 180.0, "rot": 360.0}


@dataclass(frozen=True)
class Family:
    """A circle of transforms: ``spec(deg)`` names the point at ``deg`` (mod ``period``)."""

    name: str  # mirror | rot
    period: float  # degrees
    suffix: str  # "" in 2d, "_<rotation axis>" in 3d
    named: tuple[float, ...]  # the starts seeded from named transforms

    def spec(self, deg: float, decimals: int = 2) -> str:
        """The transform spec of the point at ``deg``: ``mirror31.8``, ``rot90_z``. Rounded to
        ``decimals`` (the grammar's numbers are decimals), with trailing zeros dropped."""
        value = round(float(deg) % self.period, decimals) % self.period
        text = f"{value:.{decimals}f}".rstrip("0").rstrip(".")
        return f"{self.name}{text}{self.suffix}"

    def distance(self, a: float, b: float) -> float:
        """How far apart two points are on the circle (degrees)."""
        d = (a - b) % self.period
        return min(d, self.period - d)


def families(schema: Schema, names: list[str] | tuple[str, ...]) -> list[Family]:
    """The named families for this frame; a ConfigError names what the frame cannot have."""
    frame = schema.frame
    if frame.dim < 2:
        raise ConfigError(f"search: a {frame.dim}d frame has no rotations or mirror lines to search; "
                          "name its reflections as cells instead")
    suffix = "" if frame.dim == 2 else f"_{frame.rotation_axis}"
    out = []
    for name in names:
        if name not in PERIODS:
            raise ConfigError(f"search.families: unknown family {name!r}; pick from {', '.join(PERIODS)}")
        out.append(Family(name, PERIODS[name], suffix, NAMED_STARTS[name]))
    return out


def whole_spec(family: Family) -> str:
    """The random-angle cell for a family: ``rotate`` (``rotate_z`` in 3d), or all mirrors."""
    axis = family.suffix
    return f"rotate{axis}" if family.name == "rot" else f"rotate{axis}+reflect_{_first_axis(family)}"


def _first_axis(family: Family) -> str:
    return "x" if not family.suffix else {"_z": "x", "_x": "y", "_y": "z"}[family.suffix]
