"""Which row answers a transform: the cell as run, or the re-run a confounded cell got.

A confounded cell (its starts alone tell the classes apart) answers nothing about the
dynamics, so the sweep re-runs it (:mod:`symsweep.sweep.cell`): interventionally, from the
transformed starts, where the simulator can restart from given states (``@intervened``), or
else on the starts the two classes share (``@matched``). Every reader of a sweep (the table's
``best_answer`` column, ``groups.md``, ``export`` and ``compare``) must pick the same row for
a transform, so the choice is made here, once.

The interventional re-run comes before the matched one: it uses every trajectory, and it
cannot be confounded, while matching keeps only the starts both classes share and may still
read confounded in fields its support does not cover.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable

from symsweep.tracking.results import Row
from symsweep.verdicts.rule import CONFOUNDED, FAILED

#: The re-run variants of a confounded cell, best first. Their names end the transform's name
#: (``translate_x@intervened``) in runs, logs and tables.
INTERVENED, MATCHED = "@intervened", "@matched"
RERUNS = (INTERVENED, MATCHED)
#: The re-runs' key variants: each changes whenever its method does, so results of an older
#: method are never reused. "cem": coarsened exact matching on the start; "g-s0": a new
#: episode from each transformed start, the policy in the loop (stages/intervene).
MATCHED_KEY, INTERVENED_KEY = MATCHED + ":cem", INTERVENED + ":g-s0"


def base_transform(name: str) -> str:
    """The transform a row tests, without the variant that says how it was run."""
    return name.partition("@")[0]


def answer_rank(row: Row) -> int:
    """Lower is a better answer: the cell as run unless confounded, then the re-runs in
    :data:`RERUNS` order, then the confounded cell itself, then any other variant."""
    base, at, rest = row.transform.partition("@")
    if not at:
        return 0 if row.verdict != CONFOUNDED else len(RERUNS) + 1
    variant = at + rest
    return 1 + RERUNS.index(variant) if variant in RERUNS else len(RERUNS) + 2


def best_answers(rows: Iterable[Row], failed: bool = False) -> dict[tuple[str, str, str], dict[str, Row]]:
    """Per (env, policy, test mode), each base transform's answering row. A failed row answers
    nothing; with ``failed`` it stands for a transform that has no other row, so a reader that
    must report failures (``compare``) still sees it. Ties keep the first row given."""
    out: dict[tuple[str, str, str], dict[str, Row]] = defaultdict(dict)
    for r in rows:
        if r.verdict == FAILED and not failed:
            continue
        answers = out[(r.env, r.policy, r.test)]
        base = base_transform(r.transform)
        current = answers.get(base)
        if current is None or _rank(r) < _rank(current):
            answers[base] = r
    return out


def _rank(row: Row) -> int:
    return len(RERUNS) + 3 if row.verdict == FAILED else answer_rank(row)


def mark_best(rows: list[Row]) -> None:
    """Set each row's ``best_answer``: True for the one row that answers its transform."""
    chosen = {id(r) for answers in best_answers(rows).values() for r in answers.values()}
    for r in rows:
        r.best_answer = id(r) in chosen
