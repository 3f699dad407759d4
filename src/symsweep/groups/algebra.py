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

The symmetric elements then *generate* a closed subgroup of O(2) (:func:`generate`): C_N,
D_N (with its mirror lines), SO(2) or O(2). What that group predicts and how far the margins
let it stretch is :mod:`symsweep.groups.bounds`; the largest subgroup that no broken cell
contradicts is :mod:`symsweep.groups.exact`; the summary of one sweep's (env, policy, mode)
that names both is :mod:`symsweep.groups.summary`.

Angles are exact rationals of a turn (limited to 1/``MAX_ORDER``), so ``rot5`` and ``rot90``
generate C72 exactly and floating-point drift never invents an extra element.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from symsweep.schema.fields import PLANE_AXES, Frame, Schema
from symsweep.schema.geometry import direction_angles, tilt_matrix
from symsweep.schema.transforms import parse_transform
from symsweep.util.errors import TransformError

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


def plane_axis(frame: Frame, about: str | None) -> str | None:
    """The axis a group turns about, as :func:`element` takes it: None for the frame's rotation
    axis (or a 1d or 2d frame), else a frame axis name or a direction ``tilt<polar>az<azimuth>``.

    A search that finds its axis off every frame axis (a drone logged in a tilted frame) turns
    its circles about that direction, and the group its cells certify is a group about it, not
    about the frame's axis; a wrong name raises a TransformError that says how to write one."""
    if about is None or frame.dim != 3 or about == frame.rotation_axis:
        return None
    if about not in frame.axes:
        direction_angles(about)  # raises, naming the form
    return about


def element(name: str, frame: Frame, verdict: str = "", accuracy: float = math.nan,
            about: str | None = None) -> Element:
    """Place the transform ``name`` (a cell's transform, any ``@variant`` stripped) as an element
    of the group about ``about`` (:func:`plane_axis`; default the frame's rotation axis)."""
    about = plane_axis(frame, about)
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
            return Element(name, TRANSLATION, verdict, accuracy, axis=moves[0].axis_name, offset=moves[0].offset)
        return Element(name, OTHER, verdict, accuracy)
    R, _ = transform.sample(8, np.random.default_rng(0), np.zeros((8, frame.dim)))
    if frame.dim == 1:
        return Element(name, MIRROR if R[0, 0, 0] < 0 else ROTATION, verdict, accuracy, turn=Fraction(1, 4) if R[0, 0, 0] < 0 else Fraction(0))
    block = R
    if frame.dim == 3:
        k = frame.axes.index(frame.rotation_axis)
        if about in frame.axes:
            k = frame.axes.index(about)
        elif about is not None:
            # The grammar turns about a direction by conjugating the frame-axis matrix with its
            # tilt (Q G Q^T): undo that, and the element reads about the rotation axis, with the
            # same zero angle as the grammar's mirror0_<direction>.
            Q = tilt_matrix(about, frame)
            R = np.einsum("ji,njk,kl->nil", Q, R, Q)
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
        # With every rotation, one mirror line gives them all: O(2) has one form, whichever line came first.
        return Group(INF, Fraction(0) if mirrors else None)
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


def element_name(kind: str, turn: Fraction, frame: Frame, about: str | None = None) -> str:
    """The transform spec of a group element about ``about`` (:func:`plane_axis`), as a closure
    cell runs it."""
    if frame.dim == 1:
        return "reflect_" + frame.axes[0] if kind == MIRROR else "identity"
    degrees = float(turn * 360)
    text = f"{degrees:.4f}".rstrip("0").rstrip(".")
    axis = frame.normal if frame.dim == 2 else plane_axis(frame, about) or frame.rotation_axis
    return f"{'rot' if kind == ROTATION else 'mirror'}{text}_{axis}"
