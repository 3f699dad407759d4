"""The one table writer: the same rows as Markdown, CSV and a rich table for the terminal.

The report, ``compare`` and ``evaluate`` all print a table and write it beside the sweep's
outputs. Formatting lives here once, so the three read alike and a fix reaches all of them.

A verdict is written as a plain-text mark after the accuracy (:data:`MARKS`), never by style
alone: rich drops its colours when the output is a pipe or a log (``make demo > log``, CI),
and a symmetric cell must still read apart from an asymmetric one there.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from rich.table import Table

from symsweep.data.store import atomic_path
from symsweep.verdicts.rule import CONFOUNDED, FAILED, INCONCLUSIVE, SYMMETRIC, UNDERPOWERED

# The mark of each verdict after a cell's accuracy; an asymmetric cell is the bare number.
MARKS = {SYMMETRIC: "✓", UNDERPOWERED: "°", INCONCLUSIVE: "?", CONFOUNDED: "†", FAILED: "✗"}
MARKS_LEGEND = ("✓ symmetric (both discriminators inside 0.5±margin, planted violation detected); no mark: "
                "asymmetric; ° underpowered (no difference, but no power shown); ? inconclusive; "
                "† confounded (initial states differ); ✗ failed")


def marked(text: str, verdict: str, bold: tuple[str, str] = ("", "")) -> str:
    """``text`` with its verdict's mark; a symmetric cell is also wrapped in ``bold``."""
    if verdict == FAILED:
        return MARKS[FAILED]
    if verdict == SYMMETRIC:
        text = f"{bold[0]}{text}{bold[1]}"
    return text + MARKS.get(verdict, "")


def markdown(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A GitHub Markdown table (no trailing newline)."""
    lines = ["| " + " | ".join(map(str, header)) + " |", "|---" * len(header) + "|"]
    lines += ["| " + " | ".join(map(str, row)) + " |" for row in rows]
    return "\n".join(lines)


def csv_text(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def rich(title: str, header: Sequence[str], rows: Iterable[Sequence[Any]], right: Sequence[str] = ()) -> Table:
    """A rich table; the columns named in ``right`` are right-aligned (numbers)."""
    table = Table(title=title, title_justify="left")
    for name in header:
        table.add_column(name, justify="right" if name in right else "left")
    for row in rows:
        table.add_row(*map(str, row))
    return table


def write_files(out: Path, files: Mapping[str, str]) -> None:
    """Write each ``name: text`` under ``out``, atomically."""
    for name, text in files.items():
        with atomic_path(Path(out) / name) as tmp:
            tmp.write_text(text)
