"""Scan reports: a sweep's fixed elements (rot<deg>, mirror<deg>, shift<offset>) as curves.

A scan asks which angles or offsets a system is symmetric under, not whether one hand-picked
element is. So the report gathers each scanned family (``rot_z``: every ``rot<deg>_z`` cell) per
environment and policy, and writes, under ``outputs/<experiment>/``:

* ``scan_<family>.csv``: one row per point, with the GRU's test accuracy, its interval, the
  verdict and the trees' accuracy;
* ``scan_<family>.png``: the GRU's accuracy against the parameter with its intervals, the trees'
  accuracy beside it, and the band
  0.5 +- margin shaded (a point is symmetric when its whole interval lies inside the band);
* ``scan_<family>.md``: the same points, and the set the scan found symmetric.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

from symsweep.data.store import atomic_path
from symsweep.schema.transforms import scan_point
from symsweep.tracking import tables
from symsweep.tracking.plots import scan_plot
from symsweep.tracking.results import Row
from symsweep.verdicts.rule import SYMMETRIC

UNITS = {"rot": "angle (degrees)", "mirror": "mirror line angle (degrees)", "shift": "offset"}


@dataclass(frozen=True)
class Point:
    env: str
    policy: str
    value: float
    row: Row


def scan_families(rows: list[Row]) -> dict[str, list[Point]]:
    """Each family with at least two points, its points sorted by env, policy and parameter."""
    families: dict[str, list[Point]] = defaultdict(list)
    for r in rows:
        hit = scan_point(r.transform)
        if hit is not None:
            families[hit[0]].append(Point(r.env, r.policy_label, hit[1], r))
    return {f: sorted(pts, key=lambda p: (p.env, p.policy, p.value)) for f, pts in families.items() if len(pts) > 1}


def symmetric_set(points: list[Point]) -> list[float]:
    return [p.value for p in points if p.row.verdict == SYMMETRIC]


def write_scans(rows: list[Row], out: Path, margin: float) -> tuple[list[Path], list[str]]:
    """The scan files of every family in ``rows``; returns the paths written, and one line per
    family and env/policy saying what the scan found symmetric."""
    written: list[Path] = []
    found_lines: list[str] = []
    for family, points in scan_families(rows).items():
        header = ("env", "policy", "value", "accuracy", "ci_low", "ci_high", "verdict", "n_test", "trees_accuracy")
        body = [(p.env, p.policy, p.value, p.row.accuracy, p.row.ci_low, p.row.ci_high, p.row.verdict, p.row.n_test,
                 p.row.trees_accuracy) for p in points]
        lines = [f"# Scan {family}", ""]
        by_cell: dict[tuple[str, str], list[Point]] = defaultdict(list)
        for p in points:
            by_cell[(p.env, p.policy)].append(p)
        for (env, policy), pts in by_cell.items():
            found = symmetric_set(pts)
            said = f"symmetric at {', '.join(f'{v:g}' for v in found) or 'no scanned value'} (of {len(pts)} scanned)"
            lines.append(f"- **{env}/{policy}**: {said}")
            found_lines.append(f"scan {family}, {env}/{policy}: {said}")
        lines += ["", tables.markdown(("env", "policy", "value", "GRU accuracy (%)", "95% CI", "trees (%)", "verdict"),
                                      ([p.env, p.policy, f"{p.value:g}", f"{100 * p.row.accuracy:.1f}",
                                        f"[{100 * p.row.ci_low:.1f}, {100 * p.row.ci_high:.1f}]",
                                        f"{100 * p.row.trees_accuracy:.1f}", p.row.verdict]
                                       for p in points)), ""]
        tables.write_files(out, {f"scan_{family}.csv": tables.csv_text(header, body),
                                 f"scan_{family}.md": "\n".join(lines)})
        # The trees decide with the GRU, and see what it misses (the pusher's walls at 5 degrees),
        # so a GRU-only curve would hide why a point inside the band is not symmetric. Each
        # trees curve follows its GRU curve, whose colour it takes.
        curves: dict[str, list[tuple[float, float, float, float, str]]] = {}
        for (env, policy), pts in by_cell.items():
            curves[f"{env}/{policy}"] = [(p.value, p.row.accuracy, p.row.ci_low, p.row.ci_high, p.row.verdict)
                                         for p in pts]
            if all(p.row.trees_accuracy == p.row.trees_accuracy for p in pts):  # no NaN
                curves[f"{env}/{policy} (trees)"] = [(p.value, p.row.trees_accuracy, p.row.trees_accuracy,
                                                      p.row.trees_accuracy, p.row.verdict) for p in pts]
        with atomic_path(out / f"scan_{family}.png") as tmp:
            scan_plot(curves, margin, UNITS[family.split("_")[0]], f"scan {family}", tmp)
        written += [out / f"scan_{family}.{ext}" for ext in ("csv", "md", "png")]
    return written, found_lines
