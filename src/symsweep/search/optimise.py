"""Minimise the objective over each family from several starts, and read off what it proposes.

For each family (a circle of transforms, :mod:`symsweep.search.families`):

1. **Profile**: the objective on a grid over the whole circle. It is what the plot shows, and
   it makes the first phase of every start free.
2. **Starts**: the named transforms' points (``reflect_y``, ``mirror45``, ... ``c4``, ``c2``),
   ``random_starts`` uniform points, and the profile's own local minima (so that no basin the
   grid resolves is missed), its lowest ``profile_starts`` of them: a discriminator's profile
   (``search.objective=trees``) is rough where it is high, and its noise there has minima that
   no symmetry explains, each a refinement's cost. The default, 12, is more minima than the
   circle has under any group of the candidate lists (C8: 7 turns besides the identity).
   Each start descends on the profile to a grid minimum; distinct grid minima are then refined
   by a bounded Brent search on the objective itself, keeping the grid point where Brent's
   bracket holds nothing lower. A grid minimum whose profile value lies above ``refine_within``
   acceptance lines is not refined (it is listed as ``unrefined``): a refinement moves at most
   one grid step, and on every search measured (docs/search.md#refinement) the grid minima a
   symmetry makes read at most 0.64 lines and the profile's noise at least 19. The default, 10,
   assumes the default grids (1 and 2 degrees): mirror2 on the pusher reads 12.8 lines, so a
   coarser grid under the trees needs a larger bound, and ``inf`` refines every minimum.
3. **Acceptance**: a refined minimum is kept if the objective's own permutation test does not
   reject it at ``alpha`` (its value is what two samples of one distribution read). This is a
   loose filter: proposing a non-symmetry costs one cell that the certificate rejects; missing
   a symmetry is not recoverable.
4. **Sets**: if the profile lies below the null's quantile on (nearly) the whole circle, the
   family is reported as one set, the whole circle, and proposed as its random element
   (``rotate``, or all mirrors). Otherwise the kept minima are fitted by the lattice a finite
   group puts on the circle (N mirror lines 180/N apart; rotations by multiples of 360/N, the
   identity among them). Where they fit, the lattice is proposed, its offset rounded to
   ``resolution`` degrees (the group algebra's grid, :data:`symsweep.groups.algebra.MAX_ORDER`),
   so that the certified elements can close into a group; where they do not, each minimum is
   proposed alone, rounded the same way. A named transform within one grid step of a kept
   minimum is proposed beside it (:func:`named_neighbours`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize_scalar

from symsweep.search.families import Family

Objective = Callable[[str], float]


@dataclass(frozen=True)
class Minimum:
    """A refined local minimum: where (degrees), its value, its permutation p, and which
    starts reached it (``named``, ``random``, ``profile``)."""

    deg: float
    value: float
    p_value: float
    starts: tuple[str, ...]


@dataclass
class FamilyResult:
    """What the search found on one family."""

    family: Family
    grid: np.ndarray  # degrees
    values: np.ndarray  # the objective on the grid
    threshold: float  # the null's quantile: below it, the objective reads as a symmetry
    minima: list[Minimum]  # every distinct refined minimum, kept or not
    alpha: float
    whole: bool = False  # the minima form the whole circle
    lattice: str = ""  # the finite pattern the kept minima fit, e.g. "4 lines at 30 + k*45"
    proposals: list[str] = field(default_factory=list)  # transform specs to certify
    unrefined: list[float] = field(default_factory=list)  # grid minima (degrees) read too high to refine

    @property
    def kept(self) -> list[Minimum]:
        return [m for m in self.minima if m.p_value >= self.alpha]

    def to_dict(self) -> dict:
        """As JSON (the search's cache): the family by name, everything else as found."""
        return {"family": self.family.name, "grid": self.grid.tolist(), "values": self.values.tolist(),
                "threshold": self.threshold, "alpha": self.alpha, "whole": self.whole, "lattice": self.lattice,
                "proposals": list(self.proposals), "unrefined": list(self.unrefined),
                "minima": [[m.deg, m.value, m.p_value, list(m.starts)] for m in self.minima]}

    @classmethod
    def from_dict(cls, d: dict, family: Family) -> FamilyResult:
        if d["family"] != family.name:
            raise ValueError(f"cached family {d['family']!r} is not {family.name!r}")
        return cls(family, np.asarray(d["grid"], dtype=float), np.asarray(d["values"], dtype=float),
                   float(d["threshold"]), [Minimum(float(a), float(b), float(c), tuple(e)) for a, b, c, e in d["minima"]],
                   float(d["alpha"]), bool(d["whole"]), str(d["lattice"]), [str(p) for p in d["proposals"]],
                   [float(u) for u in d.get("unrefined", [])])


def descend(values: np.ndarray, start: int) -> int:
    """Steepest descent on a circular grid: the index of the grid minimum ``start`` flows to."""
    n, i = len(values), start
    while True:
        j = min((i - 1) % n, i, (i + 1) % n, key=lambda k: values[k])
        if j == i:
            return i
        i = j


def profile_minima(values: np.ndarray) -> list[int]:
    """The profile's strict local minima (circularly)."""
    n = len(values)
    return [i for i in range(n) if values[i] <= values[(i - 1) % n] and values[i] < values[(i + 1) % n]]


def search_family(objective: Objective, p_value: Callable[[str], float], family: Family, grid_step: float,
                  random_starts: int, rng: np.random.Generator, threshold: float, alpha: float,
                  resolution: float, whole_fraction: float = 0.9,
                  on_eval: Callable[[], None] | None = None, profile_starts: int = 12,
                  refine_within: float = 10.0) -> FamilyResult:
    """Profile, multi-start minimisation, acceptance and the set read-off for one family."""
    def f(deg: float) -> float:
        value = objective(family.spec(deg))
        if on_eval is not None:
            on_eval()
        return value

    grid = np.arange(0.0, family.period, grid_step)
    values = np.array([f(d) for d in grid])
    if np.mean(values <= threshold) >= whole_fraction:
        # One set, the whole circle: its minima are the null's noise, and refining them would
        # only rank that noise.
        return FamilyResult(family, grid, values, threshold, [], alpha, whole=True)
    starts: dict[int, list[str]] = {}
    points = [(d, "named") for d in family.named] + [(d, "random") for d in rng.uniform(0, family.period, random_starts)]
    lowest = sorted(profile_minima(values), key=lambda i: values[i])[:profile_starts]
    points += [(grid[i], "profile") for i in sorted(lowest)]
    for deg, origin in points:
        end = descend(values, int(round(deg / grid_step)) % len(grid))
        starts.setdefault(end, [])
        if origin not in starts[end]:
            starts[end].append(origin)
    minima, unrefined = [], []
    for i, origins in sorted(starts.items()):
        if values[i] > refine_within * threshold:
            unrefined.append(float(grid[i]))
            continue
        res = minimize_scalar(f, bounds=(grid[i] - grid_step, grid[i] + grid_step), method="bounded",
                              options={"xatol": 0.05})
        # Brent never evaluates the grid point it brackets; where the surface is a knife edge
        # (a discriminator on walls that a 0.3 degree turn already moves), that point is the best.
        deg, value = (float(res.x), float(res.fun)) if res.fun <= values[i] else (float(grid[i]), float(values[i]))
        deg %= family.period
        minima.append(Minimum(deg, value, p_value(family.spec(deg)), tuple(origins)))
    result = FamilyResult(family, grid, values, threshold, minima, alpha, unrefined=unrefined)
    result.lattice, result.proposals = read_lattice(family, [m.deg for m in result.kept], resolution, grid_step)
    result.proposals += [s for s in named_neighbours(family, [m.deg for m in result.kept], grid_step)
                         if s not in result.proposals]
    return result


def named_neighbours(family: Family, found: list[float], tolerance: float) -> list[str]:
    """The named transforms (the starts' points) within ``tolerance`` of a kept minimum.

    The minimiser's estimate scatters by a few tenths of a degree, and the certificate can be
    sharper than that (the gravity billiard's mirror89.5 reads asymmetric, trees 65%, where its
    minimum lay at 89.7: docs/search.md). Where a named element is as consistent with the
    search as the estimate is, it is proposed too, the simpler hypothesis beside the fitted one,
    and the certificate decides between them."""
    return [family.spec(d) for d in family.named if any(family.distance(d, m) <= tolerance for m in found)]


def snap(deg: float, resolution: float) -> float:
    return round(deg / resolution) * resolution


def read_lattice(family: Family, found: list[float], resolution: float, tolerance: float) -> tuple[str, list[str]]:
    """The pattern a finite group would put the ``found`` minima in, and the specs to certify.

    Mirror lines of D_N lie at ``o + k * 180/N``; rotations of C_N at ``k * 360/N`` (the
    identity, at 0, is always among them and is the control, so it is not proposed). The
    pattern is accepted if every found point lies within ``tolerance`` of it and every point
    of it was found."""
    period = family.period
    found = sorted(d % period for d in found)
    if family.name == "rot":
        found = [d for d in found if family.distance(d, 0.0) > tolerance]
        n = len(found) + 1
        lattice = [k * period / n for k in range(1, n)]
        if found and all(family.distance(a, b) <= tolerance for a, b in zip(found, lattice, strict=True)):
            return (f"C{n}: rotations by k*{period / n:g}", [family.spec(d) for d in lattice])
        return ("no lattice" if found else "", [family.spec(snap(d, resolution)) for d in found])
    if not found:
        return "", []
    n = len(found)
    step = period / n
    # The offset: the circular mean of each point's position modulo the lattice step.
    phases = np.array(found) % step * (2 * np.pi / step)
    offset = float(np.angle(np.mean(np.exp(1j * phases))) % (2 * np.pi) * step / (2 * np.pi))
    lattice = sorted((offset + k * step) % period for k in range(n))
    near = [min(family.distance(a, b) for b in lattice) for a in found]
    covered = [min(family.distance(a, b) for a in found) for b in lattice]
    if max(near + covered) <= tolerance:
        offset = snap(offset, resolution) % step
        return (f"{n} lines at {offset:g} + k*{step:g}", [family.spec((offset + k * step) % period) for k in range(n)])
    return "no lattice", [family.spec(snap(d, resolution)) for d in found]
