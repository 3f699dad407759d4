"""The report's collation, on real MLflow runs in a scratch sqlite store."""

from __future__ import annotations

import io

import pytest
from rich.console import Console

from symsweep.stages.report import CONTRACT, LEGEND, collate, to_csv, to_latex, to_markdown, to_rich
from symsweep.tracking.results import Row
from symsweep.tracking.runs import Tracker
from symsweep.tracking.tables import MARKS
from symsweep.verdicts.rule import VERDICT_CODES


@pytest.fixture
def tracker(tmp_path):
    return Tracker(f"sqlite:///{tmp_path}/mlflow.db")


POWER = {"planted_rarity": 0.02, "planted_required": 0.05, "learned": 1.0}


def _cell(tracker, exp, parent, transform, seed, correct, n, verdict, status="FINISHED", config="a", extra=POWER):
    tags = {"symsweep.cell_key": f"{transform}-{seed}-{config}", "symsweep.env": "billiard",
            "symsweep.policy": "random", "symsweep.transform": transform, "symsweep.seed": str(seed),
            "symsweep.pool_key": config}
    with tracker.cell_run(exp, parent, f"billiard/random/{transform}/seed{seed}", tags) as run:
        run.log(params={"verdict.margin": 0.05, "verdict.alpha": 0.01, "verdict.confidence": 0.95},
                metrics={"test_accuracy": correct / n, "n_test": n, "init_accuracy": 0.5, **extra},
                tags={"symsweep.verdict": verdict})
        if status == "FAILED":
            raise RuntimeError("diverged")


def test_seeds_pool_into_one_binomial_row_and_failures_are_marked(tracker):
    exp = tracker.ensure_experiment("rep")
    parent = tracker.open_parent(exp, "k", "sweep rep", {})
    # Three seeds of a symmetric cell: each alone is too small to be "symmetric", pooled it is.
    for seed, correct in enumerate((410, 395, 402)):
        _cell(tracker, exp, parent, "c4", seed, correct, 800, "inconclusive")
    _cell(tracker, exp, parent, "c3", 0, 760, 800, "asymmetric")
    with pytest.raises(RuntimeError):
        _cell(tracker, exp, parent, "c8", 0, 1, 2, "failed", status="FAILED")
    rows = {r.transform: r for r in collate(tracker, parent)}
    c4 = rows["c4"]
    assert c4.n_test == 2400 and c4.n_seeds == 3
    assert c4.accuracy == pytest.approx(1207 / 2400)
    assert c4.verdict == "symmetric"  # pooled interval [0.483, 0.523] lies in 0.5 +- 0.05
    assert 0 < c4.accuracy_std < 0.02
    assert rows["c3"].verdict == "asymmetric"
    assert rows["c8"].verdict == "failed" and "diverged" in rows["c8"].error
    assert [r.transform for r in collate(tracker, parent)] == ["c3", "c4", "c8"]  # paper order
    csv_text = to_csv(list(rows.values()))
    assert csv_text.splitlines()[0].startswith(",".join(CONTRACT))
    md, tex = to_markdown(list(rows.values())), to_latex(list(rows.values()))
    assert "**50.3±0.8**" in md and "✗" in md
    assert "\\textbf{50.3$\\pm$0.8}" in tex


def test_a_cell_run_under_two_configurations_reports_the_latest_not_a_blend(tracker, caplog):
    """A parent resumed with changed settings holds both: only the latest is pooled."""
    exp = tracker.ensure_experiment("mixed")
    parent = tracker.open_parent(exp, "k", "sweep mixed", {})
    for seed in (0, 1):
        _cell(tracker, exp, parent, "c4", seed, 780, 800, "asymmetric", config="old")
    _cell(tracker, exp, parent, "c4", 0, 404, 800, "inconclusive", config="new")
    with caplog.at_level("WARNING"):
        (row,) = collate(tracker, parent)
    assert row.n_test == 800 and row.n_seeds == 1 and row.accuracy == pytest.approx(404 / 800)
    assert "billiard/random/c4 ran under 2 configurations" in caplog.text


def test_verdicts_are_holm_corrected_across_the_sweep(tracker):
    """A p-value that is "asymmetric" alone at alpha = 0.01 is not, among four cells, once
    Holm multiplies the smallest by four; the CSV keeps both values."""
    exp = tracker.ensure_experiment("holm")
    parent = tracker.open_parent(exp, "k", "sweep holm", {})
    _cell(tracker, exp, parent, "c3", 0, 1900, 2000, "asymmetric", extra={**POWER, "p_asymmetry": 0.004})
    for t in ("identity", "c2", "c4"):
        _cell(tracker, exp, parent, t, 0, 1000, 2000, "symmetric", extra={**POWER, "p_asymmetry": 0.5})
    rows = {r.transform: r for r in collate(tracker, parent)}
    assert rows["c3"].p_value == pytest.approx(0.004) and rows["c3"].p_adjusted == pytest.approx(0.016)
    assert rows["c3"].verdict == "inconclusive" and rows["c3"].holm_family == 4
    assert all(rows[t].verdict == "symmetric" for t in ("identity", "c2", "c4"))
    header = to_csv(list(rows.values())).splitlines()[0].split(",")
    assert {"p_adjusted", "p_equivalence_adjusted", "planted_rarity", "trees_accuracy"} <= set(header)


def test_no_symmetric_without_shown_power(tracker):
    exp = tracker.ensure_experiment("power")
    for power, why in [
        ({"learned": 1.0}, "no planted control recorded (a run from before it existed)"),
        ({"planted_required": 0.05, "learned": 1.0}, "the planted violation was never detected"),
        ({"planted_rarity": 0.1, "planted_required": 0.05, "learned": 1.0}, "detected only above the required rarity"),
        ({**POWER, "learned": 0.0}, "the GRU never left its starting loss"),
    ]:
        parent = tracker.open_parent(exp, why, f"sweep {why}", {})
        _cell(tracker, exp, parent, "c4", 0, 1000, 2000, "symmetric", extra=power)
        (row,) = collate(tracker, parent)
        assert row.verdict == "underpowered", why


def test_every_verdict_reads_in_a_piped_table_symmetric_included():
    # What `make demo > log` or CI captures: rich writes to a file, not a terminal, so the
    # bold green of a symmetric cell is gone and only the text is left.
    verdicts = list(VERDICT_CODES)
    rows = [Row("billiard", "random", f"c{i + 2}", 0.49 + 0.01 * i, 0.47, 0.51, 0.5, v, 4000, 0.0, 1, 0.5, "")
            for i, v in enumerate(verdicts)]
    buf = io.StringIO()
    console = Console(file=buf, width=200)
    assert not console.is_terminal
    for tab in to_rich(rows):
        console.print(tab)
    console.print(LEGEND)
    text = buf.getvalue()
    assert "\x1b[" not in text  # no style survives the pipe
    cells = {v: f"{100 * r.accuracy:.1f}" for v, r in zip(verdicts, rows, strict=True)}
    assert f"{cells['symmetric']}{MARKS['symmetric']}" in text
    assert f"{cells['asymmetric']} " in text and f"{cells['asymmetric']}{MARKS['symmetric']}" not in text
    for v in ("underpowered", "inconclusive", "confounded"):
        assert f"{cells[v]}{MARKS[v]}" in text, v
    assert MARKS["failed"] in text
    assert len(set(MARKS.values())) == len(MARKS)  # no two verdicts share a mark
    for v, mark in MARKS.items():
        assert f"{mark} {v}" in LEGEND, v
    assert "no mark: asymmetric" in LEGEND
    md = to_markdown(rows)
    assert f"**{cells['symmetric']}**{MARKS['symmetric']}" in md
    assert MARKS["symmetric"] not in to_latex(rows)  # bold carries it in print


def test_a_searchs_groups_turn_about_the_axis_it_found_and_export_says_it_cannot(tracker, tmp_path):
    """A search that found its axis off the frame's (tilt30az60) records it on its parent run;
    the report's groups.md names the group about that axis, and export, whose group.yaml turns
    about the frame's axis, refuses with the axis named rather than write a trivial group."""
    from symsweep.export import export
    from symsweep.groups.algebra import frame_tag
    from symsweep.schema.fields import Frame
    from symsweep.stages.report import write_report
    from symsweep.tracking.runs import FRAME, GROUP_AXIS
    from symsweep.util.errors import ConfigError

    exp = tracker.ensure_experiment("search_drone")
    parent = tracker.open_parent(exp, "k", "search search_drone", {GROUP_AXIS: "tilt30az60"})
    frame = frame_tag(Frame(dim=3, axes=("x", "y", "z")))
    for transform, correct, n in (("identity", 1200, 2400), ("rot90_tilt30az60", 1203, 2400),
                                  ("mirror30_tilt30az60", 1195, 2400), ("rotate_z", 760, 800)):
        tags = {"symsweep.cell_key": transform, "symsweep.env": "drone", "symsweep.policy": "random",
                "symsweep.transform": transform, "symsweep.seed": "0", "symsweep.pool_key": "a", FRAME: frame}
        with tracker.cell_run(exp, parent, f"drone/random/{transform}", tags) as run:
            run.log(params={"verdict.margin": 0.05, "verdict.alpha": 0.01, "verdict.confidence": 0.95},
                    metrics={"test_accuracy": correct / n, "n_test": n, "init_accuracy": 0.5, **POWER})
    tracker.close_parent(parent, failed=False)
    write_report(tracker, "search_drone", tmp_path, parent, console=Console(file=io.StringIO()))
    groups = (tmp_path / "search_drone" / "groups.md").read_text()
    assert "**D4 about tilt30az60, order 8, generated by rot90_tilt30az60 and mirror30_tilt30az60**" in groups
    assert "rot180_tilt30az60" in groups  # predicted, named about the same axis
    # the closure round (a sweep's, and a search's with report.closure=true) runs them about it too
    from symsweep.sweep.closure import predicted_cells

    cells = predicted_cells(tracker, parent)
    assert {cell[:3] for cell in cells} == {("drone", "random", "observational")}
    assert sorted(name for *_, name in cells) == sorted(["rot180_tilt30az60", "rot270_tilt30az60", "mirror75_tilt30az60",
                                        "mirror120_tilt30az60", "mirror165_tilt30az60"])
    with pytest.raises(ConfigError, match="turn about tilt30az60"):
        export(tracker, "search_drone", "drone", "random", outputs=tmp_path, parent_id=parent)


def _symmetric_cells(tracker, experiment: str, transforms: tuple[str, ...]) -> str:
    """A closed parent whose cells (billiard, 2d frame) each read symmetric at 50% of 2,400."""
    from symsweep.groups.algebra import frame_tag
    from symsweep.schema.fields import Frame
    from symsweep.tracking.runs import FRAME

    exp = tracker.ensure_experiment(experiment)
    parent = tracker.open_parent(exp, experiment, f"search {experiment}", {})
    frame = frame_tag(Frame(dim=2, axes=("x", "y")))
    for transform in transforms:
        tags = {"symsweep.cell_key": transform, "symsweep.env": "billiard", "symsweep.policy": "random",
                "symsweep.transform": transform, "symsweep.seed": "0", "symsweep.pool_key": "a", FRAME: frame}
        with tracker.cell_run(exp, parent, f"billiard/random/{transform}", tags) as run:
            run.log(params={"verdict.margin": 0.05, "verdict.alpha": 0.01, "verdict.confidence": 0.95},
                    metrics={"test_accuracy": 0.5, "n_test": 2400, "init_accuracy": 0.5, **POWER})
    tracker.close_parent(parent, failed=False)
    return parent


def test_closure_predicts_a_finite_groups_untested_elements_and_not_a_dense_ones(tracker, caplog):
    """Two mirror lines 45 degrees apart generate D4: its three turns and two other lines are
    predicted. Two lines half a degree apart generate D360: 719 untested elements, each a cell,
    so no closure cell runs and the log says why (groups.md still names the group)."""
    from symsweep.sweep.closure import MAX_CLOSURE, predicted_cells

    d4 = _symmetric_cells(tracker, "d4", ("identity", "mirror0", "mirror45"))
    assert sorted(name for *_, name in predicted_cells(tracker, d4)) == ["mirror135_z", "mirror90_z", "rot180_z",
                                                                         "rot270_z", "rot90_z"]
    dense = _symmetric_cells(tracker, "dense", ("identity", "mirror0", "mirror0.5"))
    assert predicted_cells(tracker, dense) == []
    assert any(f"more than the {MAX_CLOSURE}" in r.message and "billiard/random" in r.message for r in caplog.records)
