"""``python -m symsweep.compare <experiment>``: what changed between two sweeps of an experiment.

A scheduled job reruns a sweep (nightly, say, after the policy is retrained) and then asks
this command what moved. By default it compares the latest sweep with the one before it;
``--baseline`` and ``--candidate`` pick other parent runs. A cell is reported when

* its **verdict changed** (symmetric to asymmetric, say), or
* its **accuracy moved by more than the two confidence intervals' half-widths together**,
  which is the smallest shift the two tests could tell apart, or
* it exists in only one of the sweeps.

A transform is compared by its answer, the row every table and group reads
(:mod:`symsweep.tracking.answers`): a confounded cell by its re-run, so a sweep that now
answers translate_x interventionally, where it was matched before, reads as one change of
that transform (``answer``, or ``verdict`` if the verdict moved), not as one row removed and
another added.

It writes ``outputs/<experiment>/compare.md`` and ``compare.csv`` and exits 1 when any verdict
changed, so the scheduler can alert on it; 0 otherwise.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path

from rich.console import Console

from symsweep.schema.transforms import sort_key
from symsweep.stages.report import collate
from symsweep.tracking import tables
from symsweep.tracking.answers import best_answers
from symsweep.tracking.results import Row
from symsweep.tracking.runs import Tracker, tracking_uri
from symsweep.util.cli import run
from symsweep.util.errors import SymsweepError

COLUMNS = ("env", "policy", "transform", "change", "baseline_verdict", "candidate_verdict",
           "baseline_accuracy", "candidate_accuracy", "delta", "threshold")


@dataclass
class Change:
    env: str
    policy: str
    transform: str
    change: str  # verdict, accuracy, added, removed
    baseline_verdict: str
    candidate_verdict: str
    baseline_accuracy: float
    candidate_accuracy: float
    delta: float
    threshold: float


def _half_width(r: Row) -> float:
    return (r.ci_high - r.ci_low) / 2.0


def answers(rows: list[Row]) -> dict[tuple[str, str, str], Row]:
    """Each (env, policy as labelled, base transform)'s answering row: a confounded cell is
    compared by its re-run (``@intervened``, else ``@matched``; :mod:`symsweep.tracking.answers`), and a
    failed cell stands for its transform when nothing else answers it, so a failure is reported."""
    return {(env, r.policy_label, base): r
            for (env, _policy, _mode), found in best_answers(rows, failed=True).items() for base, r in found.items()}


def diff(baseline: list[Row], candidate: list[Row]) -> list[Change]:
    """The transforms whose answers changed. When another row answers a transform now (a
    matched re-run replaced by an interventional one, say), its name reads ``old → new`` and,
    verdict and accuracy unchanged, the change is ``answer``."""
    a, b = answers(baseline), answers(candidate)
    changes = []
    for key in sorted(a.keys() | b.keys(), key=lambda k: (k[0], sort_key(k[2]), k[1])):
        ra, rb = a.get(key), b.get(key)
        env, policy, _base = key
        if ra is None or rb is None:
            r = ra or rb
            changes.append(Change(env, policy, r.transform, "added" if ra is None else "removed",
                                  ra.verdict if ra else "", rb.verdict if rb else "",
                                  ra.accuracy if ra else math.nan, rb.accuracy if rb else math.nan,
                                  math.nan, math.nan))
            continue
        delta = rb.accuracy - ra.accuracy
        threshold = _half_width(ra) + _half_width(rb)
        if ra.verdict != rb.verdict:
            kind = "verdict"
        elif abs(delta) > threshold:
            kind = "accuracy"
        elif ra.transform != rb.transform:
            kind = "answer"
        else:
            continue
        name = rb.transform if ra.transform == rb.transform else f"{ra.transform} → {rb.transform}"
        changes.append(Change(env, policy, name, kind, ra.verdict, rb.verdict, ra.accuracy, rb.accuracy, delta,
                              threshold))
    return changes


def _pct(x: float) -> str:
    return "" if math.isnan(x) else f"{100 * x:.1f}"


def to_markdown(changes: list[Change], experiment: str, baseline: str, candidate: str, n_cells: int) -> str:
    lines = [f"# {experiment}: sweep {candidate} against {baseline}", ""]
    n_verdict = sum(c.change == "verdict" for c in changes)
    lines.append(f"{n_cells} cells compared; {n_verdict} verdict(s) changed; "
                 f"{sum(c.change == 'accuracy' for c in changes)} accuracy shift(s) beyond the combined intervals; "
                 f"{sum(c.change in ('added', 'removed') for c in changes)} cell(s) in only one sweep.")
    lines.append("")
    if not changes:
        lines.append("Nothing changed.")
        return "\n".join(lines) + "\n"
    header = ("env", "policy", "transform", "change", "baseline", "candidate", "Δ (pp)", "threshold (pp)")
    lines.append(tables.markdown(header, ([c.env, c.policy, c.transform, f"**{c.change}**", _side(c, "baseline"),
                                           _side(c, "candidate"), _delta(c), _pct(c.threshold)] for c in changes)))
    return "\n".join(lines) + "\n"


def _side(c: Change, which: str) -> str:
    return f"{_pct(getattr(c, which + '_accuracy'))} {getattr(c, which + '_verdict')}".strip()


def _delta(c: Change) -> str:
    return "" if math.isnan(c.delta) else f"{100 * c.delta:+.1f}"


def to_csv(changes: list[Change]) -> str:
    def value(v: object) -> object:
        return f"{v:.6g}" if isinstance(v, float) else v

    return tables.csv_text(COLUMNS, ([value(getattr(c, k)) for k in COLUMNS] for c in changes))


def compare(tracker: Tracker, experiment: str, outputs: Path, baseline: str | None = None,
            candidate: str | None = None, console: Console | None = None) -> list[Change]:
    parents = tracker.parents(experiment)
    if candidate is None:
        if not parents:
            raise SymsweepError(f"no sweep of experiment {experiment!r} at {tracker.uri}; run one first")
        candidate = parents[0]
    if baseline is None:
        older = parents[parents.index(candidate) + 1:] if candidate in parents else parents[1:]
        if not older:
            raise SymsweepError(f"experiment {experiment!r} has only one sweep ({candidate}); "
                                "compare needs two: rerun the sweep, or pass --baseline RUN")
        baseline = older[0]
    rows_a, rows_b = collate(tracker, baseline), collate(tracker, candidate)
    changes = diff(rows_a, rows_b)
    out = Path(outputs) / experiment
    n_cells = len(answers(rows_a).keys() | answers(rows_b).keys())
    tables.write_files(out, {"compare.md": to_markdown(changes, experiment, baseline, candidate, n_cells),
                             "compare.csv": to_csv(changes)})
    console = console or Console()
    table = tables.rich(f"{experiment}: {candidate[:8]} vs {baseline[:8]}", ("cell", "change", "baseline", "candidate", "Δ pp"),
                        ([f"{c.env}/{c.policy}/{c.transform}", c.change, _side(c, "baseline"), _side(c, "candidate"),
                          _delta(c)] for c in changes))
    console.print(table if changes else f"{experiment}: nothing changed between {baseline} and {candidate}")
    console.print(f"written: {out}/compare.{{md,csv}}")
    return changes


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m symsweep.compare", description=__doc__.splitlines()[0])
    ap.add_argument("experiment")
    ap.add_argument("--baseline", help="parent run id of the older sweep (default: the one before the candidate)")
    ap.add_argument("--candidate", help="parent run id of the newer sweep (default: the latest)")
    ap.add_argument("--tracking-uri", default=os.environ.get("MLFLOW_TRACKING_URI", "sqlite:///mlflow.db"))
    ap.add_argument("--outputs", default="outputs")
    args = ap.parse_args(argv)
    changes = compare(Tracker(tracking_uri(args.tracking_uri)), args.experiment, Path(args.outputs),
                      args.baseline, args.candidate)
    return 1 if any(c.change == "verdict" for c in changes) else 0


if __name__ == "__main__":
    run(main, sys.argv[1:])
