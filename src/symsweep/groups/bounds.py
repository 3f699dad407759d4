"""How far the symmetric verdicts bound the elements no cell read symmetric: the bounds that the
contradiction check, the refutations and the "within TV" label of a group use.

A symmetric verdict claims both discriminators' accuracies are below 0.5 + margin. A balanced
classifier's accuracy is at most (1 + TV) / 2, so the claim, read as one about the data P and
its image gP, is TV(P, gP) <= 2 x margin. Every bound here is a **cost** c, in units of that
one claim: TV(P, gP) <= c x 2 x margin, so an accuracy at most 0.5 + c x margin. Each rule,
with its one-line proof (docs/groups.md repeats them; P is the data, U its average over all
rotations, V its average over all mirror lines):

1. **A word.** TV(P, abP) <= TV(P, aP) + TV(aP, abP) = TV(P, aP) + TV(P, bP), since TV is
   unchanged when both sides are moved by a; and TV(P, a^-1 P) = TV(aP, P). So a product of
   fixed symmetric elements costs its shortest word (:func:`word_lengths`, a breadth-first
   search).
2. **All rotations, on a fixed rotation R** (cost 2): RU = U, so TV(P, RP) <= TV(P, U) +
   TV(U, RP) = TV(P, U) + TV(RU, RP) = 2 TV(P, U).
3. **All mirrors, on a fixed rotation R** (cost 2): R maps the mirror lines onto themselves,
   keeping their uniform measure, so RV = V, and as in 2, TV(P, RP) <= 2 TV(P, V).
4. **All mirrors, on a fixed mirror M** (cost 3, not 2): MV = U (a mirror after a mirror is
   a rotation), so TV(P, MP) <= TV(P, V) + TV(V, MP) = TV(P, V) + TV(U, P), and by 3 and
   convexity TV(P, U) <= mean over R of TV(P, RP) <= 2 TV(P, V). The cost-2 bound that an
   earlier version used does not follow, and is false: ``tests/test_group_exact.py`` builds a P on
   D4 with TV(P, MP) = 0.4 where TV(P, V) = 0.175.
5. **All rotations and all mirrors, on a fixed mirror M** (cost 2): the first step of 4 with
   both families' own claims, TV(P, MP) <= TV(P, V) + TV(U, P).
6. **All rotations and a fixed mirror M, on every other mirror R M** (cost 2 + M's): rule 1
   with rule 2's cost for R.
7. **A family, from its members** (its members' largest cost): TV(P, mean of gP) <= mean of
   TV(P, gP), by convexity. All rotations from all mirrors costs 2 (rule 3); all mirrors from
   all rotations and a fixed mirror M costs 1 + M's: V = mean over R of RMP, and
   TV(MP, mean of RMP) = TV(P, mean of M R M P) = TV(P, U), so TV(P, V) <= TV(P, MP) + TV(P, U).

A fixed-angle translation within the random translation along its axis (cost 2) is rule 2
for the circle of offsets that a wrapped translation draws uniformly.
"""

from __future__ import annotations

from fractions import Fraction

from symsweep.groups.algebra import (
    ALL_MIRRORS,
    ALL_ROTATIONS,
    INF,
    MIRROR,
    ROTATION,
    Element,
    Group,
    compose,
    generate,
)

#: The cost of a fixed translation within a symmetric random translation along its axis.
TRANSLATION_COST = 2


def word_lengths(group: Group, gens: list[Element]) -> dict[tuple[str, Fraction], int]:
    """Each element of the finite group ``gens`` generate: the fewest of them (or their inverses)
    whose product it is (``group`` is that group; the families among ``gens`` are skipped)."""
    if group.n == INF:
        return {(ROTATION, Fraction(0)): 0}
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


class Costs:
    """The cost (docstring of this module) of every element, given the symmetric claims."""

    def __init__(self, symmetric: list[Element]) -> None:
        kinds = {e.kind for e in symmetric}
        self.rotations, self.mirrors = ALL_ROTATIONS in kinds, ALL_MIRRORS in kinds
        fixed = [e for e in symmetric if e.kind in (ROTATION, MIRROR)]
        self.words = word_lengths(generate(fixed), fixed)
        # Rules 2 and 3: any fixed rotation, from either family.
        self.any_rotation = 2 if self.rotations or self.mirrors else INF
        self.nearest_mirror = min((n for (k, _), n in self.words.items() if k == MIRROR), default=INF)
        # Rules 4 to 6: a mirror no word reaches.
        self.any_mirror = min(2 if self.rotations and self.mirrors else INF, 3 if self.mirrors else INF,
                              self.any_rotation + self.nearest_mirror)

    def fixed(self, kind: str, turn: Fraction) -> float:
        """A fixed rotation's or mirror's cost: its shortest word, or a family's bound."""
        word = self.words.get((kind, turn), INF)
        return min(word, self.any_rotation if kind == ROTATION else self.any_mirror)

    def of(self, e: Element) -> float:
        """The cost of a placed element (a family: rule 7, or its own claim)."""
        if e.kind in (ROTATION, MIRROR):
            return self.fixed(e.kind, e.turn)
        if e.kind == ALL_ROTATIONS:
            return 1 if self.rotations else self.any_rotation
        if e.kind == ALL_MIRRORS:
            return 1 if self.mirrors else min(1 + self.nearest_mirror if self.rotations else INF, self.any_mirror)
        return INF

    def of_group(self, group: Group) -> float:
        """The largest cost over the group's elements: how far the whole group is guaranteed to hold."""
        if group.n != INF:
            return max(self.fixed(kind, turn) for kind, turn in group.elements())
        return max(self.any_rotation, self.any_mirror if group.mirror is not None else 0)


def accuracy_bound(cost: float, margin: float) -> float:
    """The accuracy that a cost guarantees an element stays below: 0.5 + cost x margin (at most 1)."""
    return min(1.0, 0.5 + cost * margin)


def guaranteed_bound(e: Element, symmetric: list[Element], margin: float) -> float:
    """The accuracy that the symmetric claims ``symmetric`` guarantee ``e`` stays below."""
    return accuracy_bound(Costs(symmetric).of(e), margin)


def within_tv(group: Group, symmetric: list[Element], margin: float) -> float:
    """The total-variation distance that every element of ``group`` is guaranteed to move the
    data by at most, from the symmetric claims that lie in the group (1: nothing is proven).
    An infinite group that fixed angles alone generate (finer than 1/``MAX_ORDER`` of a turn) has
    no such guarantee: its words are unbounded."""
    own = [e for e in symmetric if group.contains(e)]
    cost = Costs(own).of_group(group)
    return 1.0 if cost == INF else min(1.0, round(2 * margin * cost, 6))

