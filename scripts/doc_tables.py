"""Regenerate the docs' result tables from the ``table.csv`` of the command that measured them.

A table that a command prints is written into README.md or docs/*.md between two markers,
and never by hand, so it cannot drift from what the command gives::

    <!-- table: rows outputs/quick/table.csv  (python -m symsweep +experiment=quick -m) -->
    | transform | GRU accuracy (%) | ... |
    <!-- /table -->

The marker names a format (``rows``: one line per cell with its statistics and verdict;
``modes``: transforms down, test modes across), the ``table.csv`` to read (relative to the
repository root, or the directory given by ``--outputs``), and, in brackets, the command that
writes that file: the figure names its command. After a rerun, one command refreshes them::

    python -m symsweep +experiment=quick -m && python scripts/doc_tables.py README.md

``--check`` changes nothing and exits 1 if a file would change. ``tests/test_sweep_verdicts.py``
holds the README's quick table to a fresh run of its command (:func:`read_block` reads it back).

It lives in ``scripts/``, beside the package rather than in it: it edits this repository's
docs, which an installed symsweep does not ship, and it is not a benchmark (``benchmarks/``
prints ratios).
"""

from __future__ import annotations

import argparse
import csv
import math
import re
import sys
from collections.abc import Callable
from pathlib import Path

from symsweep.util.errors import SymsweepError

ROOT = Path(__file__).resolve().parents[1]
MARKER = re.compile(r"^<!-- table: (?P<format>\w+) (?P<csv>\S+)\s+\((?P<command>[^)]*)\) -->$")
END = "<!-- /table -->"
ROWS_HEADER = ("transform", "GRU accuracy (%)", "95% CI", "trees (%)", "p", "p (Holm)",
               "planted detected at", "initial-state control (%)", "verdict")
MODES = ("observational", "interventional", "replay")


class TableError(SymsweepError):
    """A marker this script cannot fill: the one line says which file, line and why."""


def _pct(x: str) -> str:
    return "" if x in ("", "nan") else f"{100 * float(x):.1f}"


def _p(x: str) -> str:
    """A p-value as the README shows it: two significant digits, or a power of ten below 1e-3,
    or ``< 1e-300`` where it underflows to 0."""
    if x in ("", "nan"):
        return ""
    p = float(x)
    if p == 0:
        return "< 1e-300"
    return f"{p:.0e}" if p < 1e-3 else f"{p:.2g}"


def _rarity(x: str) -> str:
    return "none" if x in ("", "nan") or math.isnan(float(x)) else f"{100 * float(x):g}%"


def _gru(row: dict[str, str]) -> str:
    acc = _pct(row["accuracy"])
    return f"**{acc}**" if row["verdict"] == "symmetric" else acc


def rows_table(rows: list[dict[str, str]]) -> list[str]:
    """One line per cell (the README's quick table): GRU accuracy (bold when symmetric), its
    interval, the trees, the p-values, the planted control, the initial-state control, the verdict."""
    out = ["| " + " | ".join(ROWS_HEADER) + " |", "|---" * len(ROWS_HEADER) + "|"]
    for r in rows:
        cells = [r["transform"], _gru(r), f"[{_pct(r['ci_low'])}, {_pct(r['ci_high'])}]", _pct(r["trees_accuracy"]),
                 _p(r["p_value"]), _p(r["p_adjusted"]), _rarity(r["planted_rarity"]), _pct(r["init_accuracy"]),
                 r["verdict"]]
        out.append("| " + " | ".join(cells) + " |")
    return out


def modes_table(rows: list[dict[str, str]]) -> list[str]:
    """Transforms down, test modes across: the GRU accuracy, bold when symmetric, with the trees
    in brackets where the cell is not symmetric, and the verdict where it is neither symmetric
    nor asymmetric."""
    modes = [m for m in MODES if any(r["test"] == m for r in rows)]
    if len(modes) < 2:
        raise TableError(f"a 'modes' table needs a sweep of several test modes; this table.csv has {modes}")
    cells: dict[str, dict[str, str]] = {}
    for r in rows:
        text = _gru(r)
        if r["verdict"] != "symmetric":
            text += f" (trees {_pct(r['trees_accuracy'])})"
        if r["verdict"] not in ("symmetric", "asymmetric"):
            text += f", {r['verdict']}"
        cells.setdefault(r["transform"], {})[r["test"]] = text
    out = ["| transform | " + " | ".join(modes) + " |", "|---" * (len(modes) + 1) + "|"]
    out += [f"| {t} | " + " | ".join(c.get(m, "") for m in modes) + " |" for t, c in cells.items()]
    return out


FORMATS: dict[str, Callable[[list[dict[str, str]]], list[str]]] = {"rows": rows_table, "modes": modes_table}


def read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _blocks(lines: list[str], where: Path) -> list[tuple[int, int, re.Match]]:
    """(marker line, end line, marker) of each table block."""
    out, i = [], 0
    while i < len(lines):
        m = MARKER.match(lines[i].strip())
        if m is None and lines[i].strip().startswith("<!-- table:"):
            raise TableError(f"{where}:{i + 1}: a table marker must read "
                             "'<!-- table: <format> <table.csv> (<command>) -->'")
        if m:
            if m["format"] not in FORMATS:
                raise TableError(f"{where}:{i + 1}: unknown table format {m['format']!r}; "
                                 f"use one of {', '.join(FORMATS)}")
            end = next((j for j in range(i + 1, len(lines)) if lines[j].strip() == END), None)
            if end is None:
                raise TableError(f"{where}:{i + 1}: the table has no closing '{END}'")
            out.append((i, end, m))
            i = end
        i += 1
    return out


def refresh(text: str, where: Path, outputs: Path | None = None) -> str:
    """``text`` with every marked table rebuilt from its ``table.csv``."""
    lines = text.split("\n")
    for start, end, m in reversed(_blocks(lines, where)):
        source = (outputs / Path(m["csv"]).relative_to("outputs")) if outputs else ROOT / m["csv"]
        if not source.is_file():
            raise TableError(f"{where}:{start + 1}: {source} does not exist; run `{m['command']}` first")
        lines[start + 1:end] = FORMATS[m["format"]](read_csv(source))
    return "\n".join(lines)


def read_block(path: Path, csv_name: str) -> dict[str, dict[str, str]]:
    """The ``rows`` table of ``path`` read from ``csv_name``, as {transform: {column: text}}."""
    lines = Path(path).read_text().split("\n")
    for start, end, m in _blocks(lines, path):
        if m["csv"] == csv_name and m["format"] == "rows":
            header = [c.strip() for c in lines[start + 1].strip("|").split("|")]
            body = [[c.strip() for c in line.strip().strip("|").split("|")] for line in lines[start + 3:end]]
            return {row[0]: dict(zip(header, row, strict=True)) for row in body}
    raise TableError(f"{path}: no 'rows' table from {csv_name}")


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python scripts/doc_tables.py", description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+", type=Path, help="Markdown files with table markers, e.g. README.md")
    ap.add_argument("--outputs", type=Path, help="read outputs/<experiment>/table.csv from here instead")
    ap.add_argument("--check", action="store_true", help="change nothing; exit 1 if a table would change")
    args = ap.parse_args(argv)
    stale = []
    try:
        for path in args.files:
            old = path.read_text()
            new = refresh(old, path, args.outputs)
            if new != old:
                stale.append(path)
                if not args.check:
                    path.write_text(new)
    except (TableError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    verb = "would change" if args.check else "refreshed"
    for path in stale:
        print(f"{verb}: {path}")
    return 1 if args.check and stale else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
