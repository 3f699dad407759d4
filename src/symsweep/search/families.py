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

In 3d the circles turn about the frame's rotation axis, or about the axis the sphere search
found (``about``, a direction ``tilt<polar>az<azimuth>``: :mod:`symsweep.search.sphere`), so a
found continuous axis also gets its discrete orders and the mirror planes through it tested.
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
        text = decimal_text(value, decimals)
        return f"{self.name}{text}{self.suffix}"

    def distance(self, a: float, b: float) -> float:
        """How far apart two points are on the circle (degrees)."""
        d = (a - b) % self.period
        return min(d, self.period - d)


#: The families on the sphere (3d frames only): :mod:`symsweep.search.sphere`.
SPHERE = ("axis", "normal", "line")


def decimal_text(value: float, decimals: int) -> str:
    """A number as the grammar names it: ``decimals`` places, trailing zeros dropped (30, 30.5)."""
    return f"{value:.{decimals}f}".rstrip("0").rstrip(".")


def families(schema: Schema, names: list[str] | tuple[str, ...], about: str | None = None) -> list[Family]:
    """The named circle families for this frame, turning about ``about`` (a direction name) or
    the frame's rotation axis; a ConfigError names what the frame cannot have. Sphere family
    names are checked here and left to :func:`symsweep.search.sphere.sphere_families`."""
    frame = schema.frame
    if frame.dim < 2:
        raise ConfigError(f"search: a {frame.dim}d frame has no rotations or mirror lines to search; "
                          "name its reflections as cells instead")
    suffix = "" if frame.dim == 2 else f"_{about or frame.rotation_axis}"
    out = []
    for name in names:
        if name in SPHERE:
            if frame.dim != 3:
                raise ConfigError(f"search.families: {name!r} searches directions on the sphere, which a "
                                  f"{frame.dim}d frame does not have; use mirror and rot")
            continue
        if name not in PERIODS:
            raise ConfigError(f"search.families: unknown family {name!r}; pick from {', '.join([*PERIODS, *SPHERE])}")
        out.append(Family(name, PERIODS[name], suffix, NAMED_STARTS[name]))
    return out


def whole_spec(family: Family) -> str:
    """The random-angle cell for a family: ``rotate`` (``rotate_z`` in 3d), or all mirrors."""
    axis = family.suffix
    if family.name == "rot":
        return f"rotate{axis}"
    if turned_about(family):  # every mirror plane through a found axis
        return f"rotate{axis}+mirror0{axis}"
    return f"rotate{axis}+reflect_{_first_axis(family)}"


def _first_axis(family: Family) -> str:
    return "x" if not family.suffix else {"_z": "x", "_x": "y", "_y": "z"}[family.suffix]


def turned_about(family: Family) -> str | None:
    """The direction a 3d circle family turns about, if it is not a frame axis."""
    axis = family.suffix[1:]
    return axis if axis.startswith("tilt") else None
