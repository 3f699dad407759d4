"""scripts/doc_tables.py: a docs table is rebuilt from its command's table.csv, and only between its markers."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from scripts import doc_tables
from scripts.doc_tables import TableError, read_block, refresh

FIELDS = ["env", "policy", "transform", "accuracy", "ci_low", "ci_high", "p_value", "verdict", "n_test", "test",
          "p_adjusted", "trees_accuracy", "planted_rarity", "init_accuracy"]
QUICK = [  # two rows of the quick sweep's table.csv at seed 0, as the report writes them
    ["billiard", "random", "c2", "0.4815", "0.4660409035101347", "0.49699459589158423", "0.6722393249152724",
     "symmetric", "4000", "observational", "1.0", "0.50325", "0.02", "0.516"],
    ["billiard", "random", "translate_x@matched", "0.7045177045177046", "0.681964417005608", "0.726113961330172",
     "1.437387035603798e-211", "asymmetric", "1638", "observational", "8.62e-211", "0.85", "0.02", "0.509"],
]
MARK = "<!-- table: rows outputs/quick/table.csv  (python -m symsweep +experiment=quick -m) -->"


def _csv(root: Path, rows: list[list[str]]) -> Path:
    path = root / "outputs" / "quick" / "table.csv"
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        csv.writer(fh).writerows([FIELDS, *rows])
    return path


def test_a_marked_table_is_rebuilt_from_its_csv_and_nothing_else_changes(tmp_path):
    _csv(tmp_path, QUICK)
    doc = tmp_path / "README.md"
    text = f"# Title\n\nbefore\n\n{MARK}\n| stale |\n<!-- /table -->\n\nafter\n"
    new = refresh(text, doc, tmp_path / "outputs")
    assert new.startswith("# Title\n\nbefore\n\n" + MARK + "\n| transform | GRU accuracy (%) |")
    assert new.endswith("<!-- /table -->\n\nafter\n")
    assert "| c2 | **48.1** | [46.6, 49.7] | 50.3 | 0.67 | 1 | 2% | 51.6 | symmetric |" in new
    assert ("| translate_x@matched | 70.5 | [68.2, 72.6] | 85.0 | 1e-211 | 9e-211 | 2% | 50.9 | asymmetric |"
            in new)
    assert refresh(new, doc, tmp_path / "outputs") == new  # idempotent
    doc.write_text(new)
    rows = read_block(doc, "outputs/quick/table.csv")
    assert rows["c2"]["verdict"] == "symmetric" and rows["c2"]["GRU accuracy (%)"] == "**48.1**"


def test_the_command_line_checks_then_refreshes(tmp_path, capsys):
    _csv(tmp_path, QUICK)
    doc = tmp_path / "x.md"
    doc.write_text(f"{MARK}\nold\n<!-- /table -->\n")
    args = [str(doc), "--outputs", str(tmp_path / "outputs")]
    assert doc_tables.main([*args, "--check"]) == 1 and "old" in doc.read_text()
    assert doc_tables.main(args) == 0 and "old" not in doc.read_text()
    assert doc_tables.main([*args, "--check"]) == 0
    assert "refreshed:" in capsys.readouterr().out


@pytest.mark.parametrize(("text", "why"), [
    (f"{MARK}\n| a |\n", "has no closing"),
    ("<!-- table: bars outputs/quick/table.csv  (python -m symsweep +experiment=quick -m) -->\n<!-- /table -->",
     "unknown table format 'bars'"),
    ("<!-- table: rows outputs/quick/table.csv -->\n<!-- /table -->", "a table marker must read"),
    (f"{MARK.replace('quick/', 'gone/')}\n<!-- /table -->", r"gone/table.csv does not exist; run `python -m symsweep \+experiment=quick -m` first"),
])
def test_a_bad_marker_is_one_line_that_names_the_file_and_line(tmp_path, text, why):
    _csv(tmp_path, QUICK)
    with pytest.raises(TableError, match=why) as e:
        refresh(text, tmp_path / "x.md", tmp_path / "outputs")
    assert str(e.value).startswith(f"{tmp_path / 'x.md'}:1: ") and "\n" not in str(e.value)


def test_the_modes_table_puts_test_modes_side_by_side(tmp_path):
    rows = [dict(zip(FIELDS, r, strict=True)) for r in QUICK]
    other = [{**r, "test": "replay", "verdict": "inconclusive" if r["transform"] == "c2" else "asymmetric"}
             for r in rows]
    lines = doc_tables.modes_table(rows + other)
    assert lines[0] == "| transform | observational | replay |"
    assert lines[2] == "| c2 | **48.1** | 48.1 (trees 50.3), inconclusive |"
    assert lines[3] == "| translate_x@matched | 70.5 (trees 85.0) | 70.5 (trees 85.0) |"
    with pytest.raises(TableError, match="several test modes"):
        doc_tables.modes_table(rows)
