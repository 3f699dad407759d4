"""The one table writer: the same rows as Markdown, CSV and a rich table for the terminal.

The report, ``compare`` and ``evaluate`` all print a table and write it beside the sweep's
outputs. Formatting lives here once, so the three read alike and a fix reaches all of them.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from rich.table import Table

from symsweep.data.store import atomic_path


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
