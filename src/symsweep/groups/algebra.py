"""From a sweep's verdicts to the symmetry group they imply, and what that group predicts.

A sweep tests elements one at a time; a user wants the group. Every tested transform is
first placed as a group element acting on the plane about the frame's rotation axis (the
plane itself in 2d):

* a **rotation** by a fixed angle (``c4``, ``rot90_z``) or a **mirror** across a fixed line
  (``reflect_x``, ``mirror45_z``); compositions of these are again one of the two;
* **all rotations** (``rotate``: a uniformly random angle per trajectory, symmetric only if
  almost every angle is) or **all mirrors** (``rotate+reflect_x``);
* a **translation** along one axis (random, ``translate_x``, or fixed, ``shift0.5_x``);
* anything else (a rotation about another axis, a flip of the rotation axis, a rotation
  composed with a translation) is kept as an **other** element and listed, not placed.

The symmetric elements then *generate* a closed subgroup of O(2): C_N, D_N (with its mirror
lines), SO(2) or O(2). That is the smallest group the verdicts prove; the broken elements
say what it is not. A group predicts more than it was told: every element of a finite group
must be symmetric too. :func:`summarise_group` lists the predicted elements no cell tested
(the sweep can run them: ``report.closure=true``) and flags every **contradiction**, a
predicted element that a cell found asymmetric, naming the cells involved.

"Symmetric" is a claim up to a margin: the discriminators' accuracy is below 0.5 + margin,
so the total-variation distance between the data and its image is below 2 x margin. Such
bounds add along a word: if a and b each move the data by TV <= d, then ab moves it by at most
2d (the triangle inequality, and TV(aP, abP) = TV(P, bP)). A random-angle cell tests the data
against its average over all rotations U, and TV(P, gP) <= TV(P, U) + TV(U, gP) = 2 TV(P, U),
so it bounds each fixed rotation at twice its own margin. A predicted element is therefore only
guaranteed to read below 0.5 + L x margin, with L its shortest word in the generators (2 for a
random family). An asymmetric reading **above** that bound is a **contradiction**: low power or
a bug, never something to absorb. One below it is a **strain**: the group holds only to
within the margins, which the summary says too.

Angles are exact rationals of a turn (limited to 1/``MAX_ORDER``), so ``rot5`` and ``rot90``
generate C72 exactly and floating-point drift never invents an extra element.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from symsweep.schema.fields import PLANE_AXES, Frame, Schema
from symsweep.transforms import parse_transform
from symsweep.util.errors import TransformError
from symsweep.verdicts.rule import ASYMMETRIC, SYMMETRIC

#: The finest rotation a group can hold: 1/720 of a turn (half a degree).
MAX_ORDER = 720
INF = math.inf

ROTATION, MIRROR, ALL_ROTATIONS, ALL_MIRRORS, TRANSLATION, OTHER = (
    "rotation", "mirror", "all rotations", "all mirrors", "translation", "other")


@dataclass(frozen=True)
class Element:
    """One tested transform as a group element, with its cell's verdict and accuracy (the
    larger of the two discriminators', which is what bounds the violation from below).

    ``turn`` is a rotation's angle, or a mirror line's angle (from the first in-plane axis),
    as an exact fraction of a full turn in [0, 1); a mirror line's lies in [0, 1/2).
    """

    name: str
    kind: str
    verdict: str
    accuracy: float
    turn: Fraction | None = None
    axis: str | None = None  # a translation's axis
    offset: float | None = None  # a fixed translation's offset


@dataclass(frozen=True)
class Group:
    """A closed subgroup of O(2) about the frame's rotation axis.

    ``n`` is the order of its rotations (``INF``: all of SO(2)); ``mirror`` the turn of one of
    its mirror lines (the others follow by its rotations), or None if it has no mirrors.
    """

    n: float
    mirror: Fraction | None

    @property
    def order(self) -> float:
        return self.n * (2 if self.mirror is not None else 1)

    @property
    def name(self) -> str:
        if self.n == INF:
            return "O(2)" if self.mirror is not None else "SO(2)"
        if self.mirror is None:
            return "trivial" if self.n == 1 else f"C{int(self.n)}"
        return f"D{int(self.n)}"

    def contains(self, e: Element) -> bool:
        """Whether ``e`` (a rotation, mirror, or all of either) lies in this group."""
        if e.kind == ALL_ROTATIONS:
            return self.n == INF
        if e.kind == ALL_MIRRORS:
            return self.n == INF and self.mirror is not None
        if e.kind == ROTATION:
            return self.n == INF or (e.turn * int(self.n)).denominator == 1
        if e.kind == MIRROR:
            if self.mirror is None:
                return False
            # Mirror lines of D_N lie at mirror + k/(2N) of a turn.
            return self.n == INF or ((e.turn - self.mirror) * 2 * int(self.n)).denominator == 1
        return False

    def elements(self) -> list[tuple[str, Fraction]]:
        """Every element of a finite group as (kind, turn): rotations first, then mirror lines."""
        if self.n == INF:
            raise ValueError(f"{self.name} is infinite")
        n = int(self.n)
        out = [(ROTATION, Fraction(k, n)) for k in range(n)]
        if self.mirror is not None:
            out += [(MIRROR, (self.mirror + Fraction(k, 2 * n)) % Fraction(1, 2)) for k in range(n)]
        return out


def frame_tag(frame: Frame) -> str:
    """The parts of a frame that place its transforms as group elements, as a run tag."""
    return json.dumps({"dim": frame.dim, "axes": list(frame.axes), "normal": frame.normal,
                       "rotation_axis": frame.rotation_axis})


def frame_from_tag(tag: str) -> Frame:
    d = json.loads(tag)
    return Frame(dim=int(d["dim"]), axes=tuple(d["axes"]), normal=d.get("normal", "z"),
                 rotation_axis=d.get("rotation_axis", "z"))


def _turn(radians: float, period: Fraction) -> Fraction:
    exact = Fraction(radians / (2 * np.pi)).limit_denominator(MAX_ORDER)
    return exact % period


def element(name: str, frame: Frame, verdict: str = "", accuracy: float = math.nan) -> Element:
    """Place the transform ``name`` (a cell's transform, any ``@variant`` stripped) as an element."""
    spec = name.partition("@")[0]
    # Translations only need the axis; a placeholder bound and anchor let the parser accept them.
    probe = Frame(dim=frame.dim, axes=frame.axes, bounds={a: (-1.0, 1.0) for a in frame.axes}, anchor="p",
                  normal=frame.normal, rotation_axis=frame.rotation_axis)
    try:
        transform = parse_transform(spec, Schema(frame=probe, fields=()))
    except TransformError:
        return Element(name, OTHER, verdict, accuracy)
    moves = [t for t in transform.tokens if t.op == "translate"]
    if moves:
        if len(moves) == 1 and all(t.op in ("identity", "translate") for t in transform.tokens):
            return Element(name, TRANSLATION, verdict, accuracy, axis=frame.axes[moves[0].axis], offset=moves[0].offset)
        return Element(name, OTHER, verdict, accuracy)
    R, _ = transform.sample(8, np.random.default_rng(0), np.zeros((8, frame.dim)))
    if frame.dim == 1:
        return Element(name, MIRROR if R[0, 0, 0] < 0 else ROTATION, verdict, accuracy, turn=Fraction(1, 4) if R[0, 0, 0] < 0 else Fraction(0))
    block = R
    if frame.dim == 3:
        k = frame.axes.index(frame.rotation_axis)
        if not np.allclose(R[:, k, k], 1.0, atol=1e-9) or not np.allclose(np.delete(R[:, :, k], k, axis=1), 0.0, atol=1e-9):
            return Element(name, OTHER, verdict, accuracy)  # moves or flips the rotation axis
        plane = list(PLANE_AXES[k])
        block = R[:, plane][:, :, plane]
    det = np.linalg.det(block)
    if transform.is_random:
        return Element(name, ALL_ROTATIONS if det[0] > 0 else ALL_MIRRORS, verdict, accuracy)
    c, s = block[0, 0, 0], block[0, 1, 0]
    if det[0] > 0:
        return Element(name, ROTATION, verdict, accuracy, turn=_turn(math.atan2(s, c), Fraction(1)))
    # A mirror across the line at phi is [[cos 2phi, sin 2phi], [sin 2phi, -cos 2phi]].
    return Element(name, MIRROR, verdict, accuracy, turn=_turn(math.atan2(s, c) / 2.0, Fraction(1, 2)))


def generate(elements: list[Element]) -> Group:
    """The closed subgroup of O(2) that ``elements`` generate."""
    if any(e.kind == ALL_MIRRORS for e in elements):
        return Group(INF, Fraction(0))  # all mirrors, and their products: all rotations
    infinite = any(e.kind == ALL_ROTATIONS for e in elements)
    mirrors = [e.turn for e in elements if e.kind == MIRROR]
    # Rotations: the given ones, and the product of two mirrors (a turn of twice their angle).
    turns = [e.turn for e in elements if e.kind == ROTATION] + [2 * (m - mirrors[0]) for m in mirrors[1:]]
    n = 1
    for t in turns:
        n = math.lcm(n, (t % 1).denominator)
    if infinite or n > MAX_ORDER:
        return Group(INF, mirrors[0] if mirrors else None)
    mirror = None
    if mirrors:
        step = Fraction(1, 2 * n)
        mirror = mirrors[0] % step  # the first of the group's mirror lines
    return Group(n, mirror)


def _priority(e: Element) -> tuple:
    """Which symmetric elements to name as generators first: whole families, then the
    highest-order rotation, then mirrors, each family in the order the sweep lists them."""
    rank = {ALL_MIRRORS: 0, ALL_ROTATIONS: 1, ROTATION: 2, MIRROR: 3}[e.kind]
    order = -(e.turn.denominator if e.turn is not None else 0) if e.kind == ROTATION else 0
    return rank, order


def generators(elements: list[Element]) -> list[Element]:
    """A small generating set, picked from the tested elements: each one added enlarges the group."""
    chosen: list[Element] = []
    current = generate([])
    for e in sorted(elements, key=_priority):
        candidate = generate([*chosen, e])
        if candidate != current:
            chosen.append(e)
            current = candidate
    return chosen


@dataclass
class GroupSummary:
    """What one (env, policy, test mode)'s verdicts say about its symmetry group."""

    env: str
    policy: str
    mode: str
    frame: Frame
    group: Group
    generators: list[Element]
    symmetric: list[Element]
    broken: list[Element]
    undecided: list[Element]
    translations: list[Element] = field(default_factory=list)
    other_symmetric: list[Element] = field(default_factory=list)
    predicted: list[str] = field(default_factory=list)  # elements the group holds that no cell tested
    contradictions: list[str] = field(default_factory=list)
    strains: list[str] = field(default_factory=list)  # asymmetric, but within the composed margins

    @property
    def description(self) -> str:
        g = self.group
        about = f" about {self.frame.rotation_axis}" if self.frame.dim == 3 else ""
        if g.n == INF:
            text = f"{g.name}{about}"
        elif g.name == "trivial":
            text = "trivial"
        else:
            text = f"{g.name}{about}, order {int(g.order)}"
        if self.generators:
            text += ", generated by " + " and ".join(e.name for e in self.generators)
        return text


def compose(a: tuple[str, Fraction], b: tuple[str, Fraction]) -> tuple[str, Fraction]:
    """The product a*b (b acts first) of two fixed elements given as (kind, turn).

    With R_a the rotation by a and M_p the mirror across the line at p (turns):
    R_a R_b = R_(a+b), R_a M_p = M_(p+a/2), M_p R_a = M_(p-a/2), M_p M_q = R_(2(p-q))."""
    (ka, ta), (kb, tb) = a, b
    if ka == ROTATION and kb == ROTATION:
        return ROTATION, (ta + tb) % 1
    if ka == ROTATION:
        return MIRROR, (tb + ta / 2) % Fraction(1, 2)
    if kb == ROTATION:
        return MIRROR, (ta - tb / 2) % Fraction(1, 2)
    return ROTATION, (2 * (ta - tb)) % 1


def word_lengths(group: Group, gens: list[Element]) -> dict[tuple[str, Fraction], int]:
    """Each element of a finite group: the fewest generators (or inverses) whose product it is."""
    steps = [(e.kind, e.turn) for e in gens if e.kind in (ROTATION, MIRROR)]
    steps += [(ROTATION, (-t) % 1) for k, t in steps if k == ROTATION]
    lengths = {(ROTATION, Fraction(0)): 0}
    frontier = [(ROTATION, Fraction(0))]
    while frontier:
        nxt = []
        for g in frontier:
            for s in steps:
                h = compose(s, g)
                if h not in lengths:
                    lengths[h] = lengths[g] + 1
                    nxt.append(h)
        frontier = nxt
    return lengths


def guaranteed_bound(e: Element, group: Group, gens: list[Element], margin: float) -> float:
    """The accuracy the symmetric generators guarantee ``e`` stays below (see the module doc)."""
    if e.kind in (ROTATION, MIRROR) and group.n != INF:
        words = word_lengths(group, gens)
        length = words.get((e.kind, e.turn), 2)
    elif e.kind in (ALL_ROTATIONS, ALL_MIRRORS):
        length = 1 if any(g.kind == e.kind for g in gens) else 2
    else:  # a fixed element of an infinite group: twice a random family's margin, plus a mirror
        length = 2 if e.kind == ROTATION or any(g.kind == ALL_MIRRORS for g in gens) else 3
    return min(1.0, 0.5 + length * margin)


def element_name(kind: str, turn: Fraction, frame: Frame) -> str:
    """The transform spec of a group element, as a closure cell runs it."""
    if frame.dim == 1:
        return "reflect_" + frame.axes[0] if kind == MIRROR else "identity"
    degrees = float(turn * 360)
    text = f"{degrees:.4f}".rstrip("0").rstrip(".")
    axis = frame.normal if frame.dim == 2 else frame.rotation_axis
    return f"{'rot' if kind == ROTATION else 'mirror'}{text}_{axis}"


def summarise_group(env: str, policy: str, mode: str, frame: Frame,
                    cells: list[tuple[str, str, float]], margin: float = 0.05) -> GroupSummary:
    """The group that the symmetric cells of one (env, policy, mode) generate, with its checks.

    ``cells`` holds each tested transform's (name, verdict, accuracy)."""
    placed = [element(name, frame, verdict, acc) for name, verdict, acc in cells]
    planar = [e for e in placed if e.kind in (ROTATION, MIRROR, ALL_ROTATIONS, ALL_MIRRORS)]
    symmetric = [e for e in planar if e.verdict == SYMMETRIC]
    group = generate(symmetric)
    gens = generators(symmetric)
    broken = [e for e in placed if e.verdict == ASYMMETRIC]
    undecided = [e for e in placed if e.verdict not in (SYMMETRIC, ASYMMETRIC)]
    summary = GroupSummary(env, policy, mode, frame, group, gens, symmetric, broken, undecided,
                           translations=[e for e in placed if e.kind == TRANSLATION and e.verdict == SYMMETRIC],
                           other_symmetric=[e for e in placed if e.kind == OTHER and e.verdict == SYMMETRIC])
    by = " and ".join(e.name for e in gens) or "the identity"
    for e in planar:
        if e.verdict == ASYMMETRIC and group.contains(e):
            bound = guaranteed_bound(e, group, gens, margin)
            said = f"{env}/{policy}: {e.name} reads asymmetric ({100 * e.accuracy:.1f}%), but {by} (symmetric) generate it"
            if e.accuracy > bound:
                summary.contradictions.append(f"{said}, and their margins keep it below {100 * bound:.0f}%")
            else:
                summary.strains.append(f"{said}: within the {100 * bound:.0f}% their margins allow, so the group "
                                       "holds only approximately")
    _translation_contradictions(summary, placed, margin)
    if group.n != INF:
        tested = [(e.kind, e.turn) for e in planar if e.kind in (ROTATION, MIRROR)]
        summary.predicted = [element_name(kind, turn, frame) for kind, turn in group.elements()
                             if (kind, turn) not in tested and not (kind == ROTATION and turn == 0)]
    return summary


def refutations(frame: Frame, cells: list[tuple[str, str, float]], margin: float = 0.05) -> dict[str, str]:
    """The symmetric cells whose claim another cell refutes on its own: name -> the reason.

    A contradiction in :func:`summarise_group` may need several symmetric generators, and then
    it cannot say which of them is wrong. A symmetric cell whose *own* group holds an element
    read asymmetric beyond the bound that cell alone guarantees (:func:`guaranteed_bound`) is
    refuted without that ambiguity: the general rotation read symmetric bounds every fixed
    rotation at 0.5 + 2 x margin, so a C3 read above that proves the rotation cell missed a
    difference that exists. Its discriminators lacked the power the verdict claimed.

    Only rotations are judged, where the bound is proven: a fixed rotation bounds its powers
    along their shortest word, and the random angle bounds every fixed rotation at twice its
    margin. A mirror alone generates nothing to refute it by, and for the all-mirrors family
    the average over mirrors is not mirror-invariant, so the bound on a fixed mirror is not
    its own claim alone. ``cells`` is as for :func:`summarise_group`."""
    placed = [element(name, frame, verdict, acc) for name, verdict, acc in cells]
    broken = [e for e in placed if e.verdict == ASYMMETRIC and e.kind == ROTATION]
    out: dict[str, str] = {}
    for s in placed:
        if s.verdict != SYMMETRIC or s.kind not in (ROTATION, ALL_ROTATIONS):
            continue
        group = generate([s])
        for e in broken:
            bound = guaranteed_bound(e, group, [s], margin) if group.contains(e) else 1.0
            if e.accuracy > bound:
                out[s.name] = (f"{e.name} reads {100 * e.accuracy:.1f}%, above the {100 * bound:.0f}% that "
                               f"{s.name} symmetric allows it")
                break
    return out


def _translation_contradictions(summary: GroupSummary, placed: list[Element], margin: float) -> None:
    """Symmetric under every offset along an axis, yet broken at one of them (beyond the
    twice-the-margin bound a random family gives each of its members: a strain within it)."""
    for e in placed:
        if e.kind != TRANSLATION or e.offset is None or e.verdict != ASYMMETRIC:
            continue
        for whole in summary.translations:
            if whole.axis == e.axis and whole.offset is None:
                bound = min(1.0, 0.5 + 2 * margin)
                said = (f"{summary.env}/{summary.policy}: {e.name} reads asymmetric "
                        f"({100 * e.accuracy:.1f}%), but {whole.name} (every offset along {e.axis}) reads symmetric")
                (summary.contradictions if e.accuracy > bound else summary.strains).append(
                    f"{said} (its margin allows {100 * bound:.0f}%)")
