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
   proposed alone, rounded the same way.
5. **Named first**: where a named transform lies within one grid step of what the fit proposes
   (the lattice through a named line, or a named point beside a lone minimum), it is proposed
   *instead*, unless the objective's own test rejects it (:func:`prefer_named`). The minima
   scatter by a few tenths of a degree on a few thousand trajectories, less than the certificate
   can resolve; proposing the fitted element beside the named one made the certificate accept
   both, and two mirror lines half a degree apart generate D360 (the pusher's seeds 4 and 5,
   docs/search.md#the-pusher). One element per minimum keeps the certified set a group the
   data can tell.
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
    tested: dict[str, bool] = {}

    def accepts(spec: str) -> bool:
        if spec not in tested:
            tested[spec] = p_value(spec) >= alpha
        return tested[spec]

    result.lattice, result.proposals = read_lattice(family, [m.deg for m in result.kept], resolution, grid_step,
                                                    accepts)
    return result


def prefer_named(family: Family, fitted: list[float], tolerance: float,
                 accepts: Callable[[str], bool]) -> list[float] | None:
    """``fitted`` shifted, all by one amount, the least that lands one of its points on a named
    point, where that is at most ``tolerance`` and the objective ``accepts`` every shifted
    point; else None.

    Why: the minimiser's estimate scatters by a few tenths of a degree, about what the
    certificate can resolve, so the search's data cannot prefer a line half a degree off a named
    one to the named one; the simpler hypothesis is proposed. Where the objective's own test
    rejects the named point (the search can tell it apart), the fitted one stands. A lattice
    moves as a whole (every line by the one shift), so that it stays a lattice."""
    best = None
    for d in family.named:
        for f in fitted:
            shift = ((d - f + family.period / 2) % family.period) - family.period / 2
            if abs(shift) <= tolerance and (best is None or abs(shift) < abs(best)):
                best = shift
    if best is None:
        return None
    moved = [round((f + best) % family.period, 6) % family.period for f in fitted]
    if not all(accepts(family.spec(d)) for d in moved):
        return None
    return moved


def snap(deg: float, resolution: float) -> float:
    return round(deg / resolution) * resolution


def read_lattice(family: Family, found: list[float], resolution: float, tolerance: float,
                 accepts: Callable[[str], bool]) -> tuple[str, list[str]]:
    """The pattern a finite group would put the ``found`` minima in, and the specs to certify.

    Mirror lines of D_N lie at ``o + k * 180/N``; rotations of C_N at ``k * 360/N`` (the
    identity, at 0, is always among them and is the control, so it is not proposed). The
    pattern is accepted if every found point lies within ``tolerance`` of it and every point
    of it was found. A named point within ``tolerance`` is proposed in place of a fitted one
    where the objective ``accepts`` it (:func:`prefer_named`)."""
    period = family.period
    found = sorted(d % period for d in found)
    if family.name == "rot":
        found = [d for d in found if family.distance(d, 0.0) > tolerance]
        n = len(found) + 1
        lattice = [k * period / n for k in range(1, n)]
        if found and all(family.distance(a, b) <= tolerance for a, b in zip(found, lattice, strict=True)):
            return (f"C{n}: rotations by k*{period / n:g}", [family.spec(d) for d in lattice])
        return ("no lattice" if found else "", alone(family, found, resolution, tolerance, accepts))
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
        named = prefer_named(family, lattice, tolerance, accepts)
        if named is not None:
            o = min(named) % step
            fitted = o + ((offset - o + step / 2) % step) - step / 2  # the fit's offset, beside o
            return (f"{lines(n)} at {o:g} + k*{step:g} (named; fitted {fitted:.2f})",
                    [family.spec(d) for d in sorted(named)])
        offset = snap(offset, resolution) % step
        return (f"{lines(n)} at {offset:g} + k*{step:g}", [family.spec((offset + k * step) % period) for k in range(n)])
    return "no lattice", alone(family, found, resolution, tolerance, accepts)


def lines(n: int) -> str:
    return "1 line" if n == 1 else f"{n} lines"


def alone(family: Family, found: list[float], resolution: float, tolerance: float,
          accepts: Callable[[str], bool]) -> list[str]:
    """Each minimum that fits no lattice, proposed by itself: the named point within
    ``tolerance`` where the objective accepts it, else the minimum rounded to ``resolution``."""
    out = []
    for d in found:
        named = prefer_named(family, [d], tolerance, accepts)
        spec = family.spec(named[0] if named is not None else snap(d, resolution))
        if spec not in out:
            out.append(spec)
    return out
