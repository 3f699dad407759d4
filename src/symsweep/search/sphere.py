"""The search's families on the sphere (3d frames): rotation axes, mirror normals, translation lines.

A circle family (:mod:`symsweep.search.families`) turns about an axis the search is told. When
the data's axes are not the system's (a drone logged in a map frame, a camera turned on its
mount), that axis is what must be found. Each family here is a direction u on the sphere, up
to sign (u and -u name the same element), scored by one transform spec the grammar names
(``tilt<polar>az<azimuth>``, :func:`symsweep.schema.transforms.direction`):

* ``axis``: ``rotate_<u>``, the rotation by a random angle about u. It is symmetric only about
  a rotation axis of the system's continuous symmetry (gravity, for the UAV), and its
  objective rises steeply with the tilt (the UAV's: 0.001 at gravity, 0.10 at 2°, 0.63 at
  10°), so a minimiser started anywhere on the hemisphere flows to it;
* ``normal``: ``reflect_<u>``, the mirror whose normal is u. The mirrors through an axis of
  rotational symmetry have normals on the great circle perpendicular to it, a set, which is
  reported as that circle rather than as one of its points;
* ``line``: ``translate_<u>``, a random offset along u, wrapped into the frame's bounds. The
  symmetric translations are a subspace, so kept lines that span space are read as every
  translation (the family whole), proposed as that and by the frame's axes (its generators).

The search of one family:

1. **Profile** on a Fibonacci lattice of the hemisphere (``search.sphere_points`` directions):
   what the plot shows, and where the starts come from.
2. **Starts**: the frame's named axes, and the profile's lowest local minima (at most
   ``search.sphere_starts``). Each is refined by Nelder-Mead in the tangent plane at the start
   (the exponential map, so no pole of the angles is in the way): roughly, and to 0.05° where
   the rough descent ends just above the null (ROUGH_EVALS, FINE_EVALS, PROMISING).
3. **Acceptance**: as on the circles, a refined minimum is kept unless the objective's
   permutation test rejects it at ``search.alpha``.
4. **Sets**: kept minima that lie on one great circle (two already name one), spread along
   it by 45° or more, make a candidate circle. It is accepted only if the objective along the whole fitted circle (every 5°) lies
   below the null's quantile on ``search.whole_fraction`` of it; then it is reported as the
   circle (its pole, and how far each kept minimum lies off it) and proposed as the family
   whole about the pole: all the mirrors through it (``rotate_<p>+reflect_<n>``), or every
   translation in its plane (``translate_<a>+translate_<b>``). Kept minima off the circle are
   proposed one by one: a named axis within ``search.named_tolerance`` in place of the fitted
   one where the objective's own test accepts it (the simpler hypothesis, as on the circles:
   :func:`symsweep.search.optimise.prefer_named`), else the fitted one rounded to
   ``search.resolution``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize

from symsweep.schema.fields import PLANE_AXES, Frame
from symsweep.schema.geometry import direction, direction_vector
from symsweep.search.families import decimal_text

#: Each sphere family's transform, with ``{}`` for the direction's name.
TEMPLATES = {"axis": "rotate_{}", "normal": "reflect_{}", "line": "translate_{}"}
#: What a circle of each family is, in words, for the reports.
CIRCLE_WORDS = {"axis": "axes perpendicular to", "normal": "normals perpendicular to (the mirrors through)",
                "line": "lines perpendicular to (translations in the plane normal to)"}
#: The step (degrees) at which an accepted circle's objective is checked along its length.
CIRCLE_STEP = 5.0
#: Evaluations of a start's rough descent, and of the fine one that follows where the rough one
#: ended above the null's quantile but within ``PROMISING`` times it (below it the point already
#: reads as a symmetry; far above it the permutation test rejects the minimum anyway).
ROUGH_EVALS, FINE_EVALS, PROMISING = 20, 40, 4.0


@dataclass(frozen=True)
class SphereFamily:
    """A family of transforms indexed by a direction up to sign, in a 3d frame."""

    name: str  # axis | normal | line
    frame: Frame

    @property
    def _k(self) -> int:
        return self.frame.axes.index(self.frame.rotation_axis)

    def angles(self, u: np.ndarray) -> tuple[float, float]:
        """(polar, azimuth) in degrees of ±u on the upper hemisphere about the rotation axis."""
        u = np.asarray(u, dtype=float) / np.linalg.norm(u)
        k = self._k
        i, j = PLANE_AXES[k]
        if u[k] < 0:
            u = -u
        polar = float(np.degrees(np.arccos(np.clip(u[k], -1.0, 1.0))))
        azimuth = float(np.degrees(np.arctan2(u[j], u[i])) % 360.0)
        return polar, azimuth

    def direction_name(self, u: np.ndarray, decimals: int = 2) -> str:
        """The grammar's name of ±u: a frame axis where it is one (``z``, ``x``), else
        ``tilt<polar>az<azimuth>`` rounded to ``decimals``. On the equator u and -u are both
        there, so the azimuth is taken modulo 180."""
        polar, azimuth = self.angles(u)
        polar = round(polar, decimals)
        azimuth = round(azimuth, decimals) % 360.0
        if polar == 0.0:
            return self.frame.rotation_axis
        if polar == 90.0:
            azimuth %= 180.0
            i, j = PLANE_AXES[self._k]
            if azimuth in (0.0, 90.0):
                return self.frame.axes[i if azimuth == 0.0 else j]
        return f"tilt{decimal_text(polar, decimals)}az{decimal_text(azimuth, decimals)}"

    def spec(self, u: np.ndarray, decimals: int = 2) -> str:
        return TEMPLATES[self.name].format(self.direction_name(u, decimals))

    def vector(self, polar: float, azimuth: float) -> np.ndarray:
        return np.asarray(direction_vector(float(polar), float(azimuth), self.frame))

    def named(self) -> list[np.ndarray]:
        """The frame's axes, the starts every search of this family tries."""
        return [np.eye(3)[i] for i in range(3)]


def angle_between(u: np.ndarray, v: np.ndarray) -> float:
    """The angle (degrees) between the lines ±u and ±v."""
    c = abs(float(np.dot(u, v)) / (np.linalg.norm(u) * np.linalg.norm(v)))
    return float(np.degrees(np.arccos(np.clip(c, 0.0, 1.0))))


def hemisphere(n: int, family: SphereFamily) -> np.ndarray:
    """``n`` directions spread evenly over the upper hemisphere (a Fibonacci lattice)."""
    k = np.arange(n) + 0.5
    cos_polar = 1.0 - k / n  # uniform in cos(polar) on [0, 1): equal areas
    azimuth = np.degrees(np.pi * (1.0 + 5.0**0.5) * k) % 360.0
    return np.array([family.vector(float(np.degrees(np.arccos(c))), float(a)) for c, a in zip(cos_polar, azimuth, strict=True)])


def spacing(n: int) -> float:
    """The lattice's typical neighbour distance (degrees): the hemisphere's area over ``n``."""
    return float(np.degrees(np.sqrt(2.0 * np.pi / n)))


def tangent_basis(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.eye(3)[int(np.argmin(np.abs(u)))]
    e1 = np.cross(u, a)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(u, e1)


def exp_map(u: np.ndarray, xy_deg: np.ndarray) -> np.ndarray:
    """The direction reached from ``u`` by the tangent step ``xy_deg`` (degrees)."""
    e1, e2 = tangent_basis(u)
    step = np.radians(np.asarray(xy_deg, dtype=float))
    r = float(np.hypot(*step))
    if r == 0.0:
        return u
    return np.cos(r) * u + np.sin(r) * (step[0] * e1 + step[1] * e2) / r


@dataclass(frozen=True)
class SphereMinimum:
    """A refined minimum: its direction, value, permutation p, and which starts reached it."""

    u: tuple[float, float, float]
    value: float
    p_value: float
    starts: tuple[str, ...]


@dataclass
class SphereResult:
    """What the search found on one sphere family."""

    family: SphereFamily
    points: np.ndarray  # (n, 3) the profile's directions
    values: np.ndarray
    threshold: float
    minima: list[SphereMinimum]
    alpha: float
    whole: bool = False
    circle: tuple[float, float, float] | None = None  # the pole of an accepted circle of minima
    circle_fraction: float = float("nan")  # how much of that circle lies below the null's quantile
    lattice: str = ""
    proposals: list[str] = field(default_factory=list)

    @property
    def kept(self) -> list[SphereMinimum]:
        return [m for m in self.minima if m.p_value >= self.alpha]

    def best(self) -> np.ndarray | None:
        """The kept minimum with the smallest objective (the axis the circles then turn about)."""
        kept = sorted(self.kept, key=lambda m: m.value)
        return np.asarray(kept[0].u) if kept else None

    def to_dict(self) -> dict:
        return {"family": self.family.name, "points": self.points.tolist(), "values": self.values.tolist(),
                "threshold": self.threshold, "alpha": self.alpha, "whole": self.whole,
                "circle": list(self.circle) if self.circle is not None else None,
                "circle_fraction": self.circle_fraction, "lattice": self.lattice, "proposals": list(self.proposals),
                "minima": [[list(m.u), m.value, m.p_value, list(m.starts)] for m in self.minima]}

    @classmethod
    def from_dict(cls, d: dict, family: SphereFamily) -> SphereResult:
        if d["family"] != family.name:
            raise ValueError(f"cached family {d['family']!r} is not {family.name!r}")
        return cls(family, np.asarray(d["points"], dtype=float), np.asarray(d["values"], dtype=float),
                   float(d["threshold"]),
                   [SphereMinimum(tuple(u), float(v), float(p), tuple(s)) for u, v, p, s in d["minima"]],
                   float(d["alpha"]), bool(d["whole"]), tuple(d["circle"]) if d["circle"] is not None else None,
                   float(d["circle_fraction"]), str(d["lattice"]), [str(p) for p in d["proposals"]])


def sphere_families(frame: Frame, names: list[str]) -> list[SphereFamily]:
    """The sphere families among ``names`` (already checked against the frame by
    :func:`symsweep.search.families.families`), in the order given."""
    return [SphereFamily(n, frame) for n in names if n in TEMPLATES]


def local_minima(points: np.ndarray, values: np.ndarray, radius: float) -> list[int]:
    """Lattice points no neighbour (within ``radius`` degrees, up to sign) lies below."""
    cos = np.abs(points @ points.T)
    near = cos >= np.cos(np.radians(radius))
    np.fill_diagonal(near, False)
    return [i for i in range(len(points)) if not np.any(values[near[i]] < values[i])]


def fit_circle(us: list[np.ndarray]) -> tuple[np.ndarray, float, float]:
    """The great circle nearest the lines ±u: its pole, the largest distance (degrees) of a
    line from it, and how far the lines spread along it (degrees of the 180 a circle of lines
    has: 180 minus the largest gap between neighbours)."""
    m = sum(np.outer(u, u) for u in us)
    _, vecs = np.linalg.eigh(m)
    pole = vecs[:, 0]
    off = max(90.0 - angle_between(u, pole) for u in us)
    e1, e2 = tangent_basis(pole)
    pos = sorted(float(np.degrees(np.arctan2(u @ e2, u @ e1)) % 180.0) for u in us)
    gaps = [b - a for a, b in zip(pos, pos[1:], strict=False)] + [pos[0] + 180.0 - pos[-1]]
    return pole, off, 180.0 - max(gaps)


def circle_members(us: list[np.ndarray], tolerance: float) -> list[np.ndarray]:
    """The largest set of the lines ``us`` (two or more) that lie within ``tolerance`` degrees
    of one great circle: each pair 45° or more apart names a circle (its pole is their cross
    product), the one holding the most lines wins. Empty if no pair does."""
    best: list[np.ndarray] = []
    for a in range(len(us)):
        for b in range(a + 1, len(us)):
            if angle_between(us[a], us[b]) < 45.0:
                continue
            pole = np.cross(us[a], us[b])
            pole /= np.linalg.norm(pole)
            on = [u for u in us if 90.0 - angle_between(u, pole) <= tolerance]
            if len(on) > len(best):
                best = on
    return best


def circle_points(pole: np.ndarray, step: float = CIRCLE_STEP) -> np.ndarray:
    """Lines every ``step`` degrees around the great circle perpendicular to ``pole``."""
    e1, e2 = tangent_basis(pole)
    a = np.radians(np.arange(0.0, 180.0, step))
    return np.cos(a)[:, None] * e1 + np.sin(a)[:, None] * e2


def search_sphere(objective: Callable[[str], float], p_value: Callable[[str], float], family: SphereFamily,
                  n_points: int, n_starts: int, threshold: float, alpha: float, resolution: float,
                  named_tolerance: float, whole_fraction: float = 0.9,
                  on_eval: Callable[[], None] | None = None) -> SphereResult:
    """Profile, multi-start refinement, acceptance and the set read-off for one sphere family."""
    def f(u: np.ndarray) -> float:
        value = objective(family.spec(u, decimals=3))
        if on_eval is not None:
            on_eval()
        return value

    points = hemisphere(n_points, family)
    values = np.array([f(u) for u in points])
    if np.mean(values <= threshold) >= whole_fraction:
        return SphereResult(family, points, values, threshold, [], alpha, whole=True)
    step = spacing(n_points)
    lows = sorted(local_minima(points, values, 1.6 * step), key=lambda i: values[i])[:n_starts]
    starts = [(u, "named") for u in family.named()] + [(points[i], "profile") for i in lows]
    minima: list[SphereMinimum] = []
    for u0, origin in starts:
        res = _refine(f, u0, step / 2, ROUGH_EVALS)
        u = exp_map(u0, res.x)
        # Refined to 0.05° only where the rough descent ended above the null's quantile but near
        # it: below it, the point already reads as a symmetry (and where the valley is a set,
        # refining would only rank the null's noise along it); far above it, the test rejects.
        if threshold < res.fun <= PROMISING * threshold:
            res = _refine(f, u, step / 8, FINE_EVALS)
            u = exp_map(u, res.x)
        same = next((i for i, m in enumerate(minima) if angle_between(np.asarray(m.u), u) <= 0.5), None)
        if same is not None:
            m = minima[same]
            if float(res.fun) < m.value:
                minima[same] = SphereMinimum(tuple(u), float(res.fun), p_value(family.spec(u, 3)), m.starts + (origin,))
            elif origin not in m.starts:
                minima[same] = SphereMinimum(m.u, m.value, m.p_value, m.starts + (origin,))
            continue
        minima.append(SphereMinimum(tuple(float(c) for c in u), float(res.fun), p_value(family.spec(u, 3)), (origin,)))
    result = SphereResult(family, points, values, threshold, minima, alpha)
    read_sphere(result, f, resolution, named_tolerance, whole_fraction, lambda spec: p_value(spec) >= alpha)
    return result


def _refine(f: Callable[[np.ndarray], float], u0: np.ndarray, size: float, evals: int):
    """Nelder-Mead on the tangent plane at ``u0`` (degrees), from a simplex of ``size``."""
    return minimize(lambda xy: f(exp_map(u0, xy)), np.zeros(2), method="Nelder-Mead",
                    options={"xatol": 0.05, "fatol": 0.0, "maxfev": evals,
                             "initial_simplex": np.array([[0.0, 0.0], [size, 0.0], [0.0, size]])})


def read_sphere(result: SphereResult, f: Callable[[np.ndarray], float], resolution: float, named_tolerance: float,
                whole_fraction: float, accepts: Callable[[str], bool]) -> None:
    """Fill in ``result``'s circle (if its kept minima make one), description and proposals;
    ``accepts`` is the objective's own test of a named axis proposed in place of a fitted one."""
    family, kept = result.family, [np.asarray(m.u) for m in result.kept]
    off_circle = kept
    words = []
    tolerance = max(1.0, named_tolerance)
    if family.name == "line" and spans_space(kept, tolerance):
        # Translations compose: three independent symmetric lines generate every translation,
        # so the set is all of them, proposed whole and by the frame's axes as generators.
        result.whole = True
        result.lattice = f"every translation: {len(kept)} kept lines span space ({', '.join(family.spec(u, 2) for u in kept)})"
        result.proposals = [family.spec(a) for a in family.named()]
        return
    members = circle_members(kept, tolerance)
    if members:
        pole, off, spread = fit_circle(members)
        if off <= tolerance and spread >= 45.0:
            along = np.array([f(u) for u in circle_points(pole)])
            fraction = float(np.mean(along <= result.threshold))
            if fraction >= whole_fraction:
                pole = snap_named(family, pole, named_tolerance)
                result.circle, result.circle_fraction = tuple(float(c) for c in pole), fraction
                off_circle = [u for u in kept if 90.0 - angle_between(u, pole) > tolerance]
                words.append(f"the circle of {CIRCLE_WORDS[family.name]} {family.direction_name(pole, 2)} "
                             f"({100 * fraction:.0f}% of it below the null quantile; kept minima within "
                             f"{off:.2f}° of it)")
                result.proposals.append(whole_about(family, pole))
    for u in off_circle:
        named = [family.spec(a) for a in sorted(family.named(), key=lambda a: angle_between(a, u))
                 if angle_between(a, u) <= named_tolerance]
        spec = named[0] if named and accepts(named[0]) else family.spec(snap_direction(family, u, resolution), 2)
        if spec not in result.proposals:
            result.proposals.append(spec)
        words.append(f"{family.spec(u, 2)}")
    result.lattice = "; ".join(words)


def spans_space(us: list[np.ndarray], tolerance: float) -> bool:
    """Whether three or more lines ``us`` lie on no one great circle (to ``tolerance`` degrees)."""
    return len(us) >= 3 and len(circle_members(us, tolerance)) < len(us)


def whole_sphere_spec(family: SphereFamily) -> str:
    """The cell for a sphere family read whole: each frame axis's element, composed."""
    return "+".join(TEMPLATES[family.name].format(a) for a in family.frame.axes)


def snap_named(family: SphereFamily, u: np.ndarray, tolerance: float) -> np.ndarray:
    """A named axis within ``tolerance`` of ``u``, else ``u``: the pole a circle is named by."""
    for a in family.named():
        if angle_between(a, u) <= tolerance:
            return a
    return u


def snap_direction(family: SphereFamily, u: np.ndarray, resolution: float) -> np.ndarray:
    """``u`` with its polar angle and azimuth rounded to ``resolution`` degrees."""
    polar, azimuth = family.angles(u)
    return family.vector(round(polar / resolution) * resolution, round(azimuth / resolution) * resolution)


def whole_about(family: SphereFamily, pole: np.ndarray) -> str:
    """The cell for a circle of the family about ``pole``: every mirror through the pole, or
    every translation perpendicular to it (as random elements). A circle of rotation axes is
    two axes of continuous symmetry or more, which generate every rotation: the sphere whole."""
    e1, e2 = tangent_basis(pole)
    for k in range(3):  # a named pole has named axes in its plane
        if angle_between(pole, np.eye(3)[k]) == 0.0:
            e1, e2 = (np.eye(3)[i] for i in PLANE_AXES[k])
    a, b = family.direction_name(e1), family.direction_name(e2)
    p = family.direction_name(pole)
    if family.name == "normal":
        return f"rotate_{p}+reflect_{a}"
    if family.name == "line":
        return f"translate_{a}+translate_{b}"
    return whole_sphere_spec(family)


def spec_direction(family: SphereFamily, spec: str) -> np.ndarray:
    """The direction a single-direction spec of ``family`` names (``rotate_z``, ``reflect_tilt3az40``)."""
    name = spec.split("_", 1)[1]
    if name in family.frame.axes:
        return np.eye(3)[family.frame.axes.index(name)]
    return np.asarray(direction(spec, name, family.frame))


def tilt_direction(family: SphereFamily, spec: str, degrees: float) -> np.ndarray:
    """The direction of ``spec`` tilted by ``degrees`` away from the rotation axis (towards
    azimuth 0 where it is the rotation axis; an equator direction tilts up through it)."""
    polar, azimuth = family.angles(spec_direction(family, spec))
    return family.vector(polar + degrees, azimuth if polar > 0 else 0.0)
