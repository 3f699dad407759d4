"""Stage 4: collate a sweep's runs from MLflow into paper-style tables.

One table per environment: rows are transforms in the paper's order, columns are policies,
cells are test accuracy in %, **bold** where symmetric, ``?`` inconclusive, ``†`` confounded
(the initial-state control fired), ``✗`` failed. Writes ``table.md``, ``table.tex``,
``table.csv`` and ``table.png`` under ``outputs/<experiment>/`` and prints the table.

The CSV's first columns are a contract later work relies on:
``env, policy, transform, accuracy, ci_low, ci_high, p_value, verdict, n_test``.
Repeats over seeds are pooled (their test sets are independent, so the pooled count is still
binomial) and their spread is given as ``accuracy_std`` over ``n_seeds``.
"""

from __future__ import annotations

import logging
import math
from collections import defaultdict
from dataclasses import asdict
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from symsweep.data.store import atomic_path
from symsweep.schema.transforms import sort_key
from symsweep.stages.group_summary import frames_of, group_axis, refute, write_groups
from symsweep.stages.scans import write_scans
from symsweep.stages.spec import MODES, OBSERVATIONAL, VerdictSpec
from symsweep.tracking import tables
from symsweep.tracking.answers import mark_best
from symsweep.tracking.plots import heatmap
from symsweep.tracking.results import Row
from symsweep.tracking.runs import (
    CELL_KEY,
    COMMAND,
    ENV,
    ERROR,
    POLICY,
    POOL_KEY,
    TEST_MODE,
    TRANSFORM,
    VERDICT,
    Tracker,
    ui_path,
)
from symsweep.util.errors import SymsweepError
from symsweep.verdicts.rule import (
    CONFOUNDED,
    FAILED,
    SYMMETRIC,
    VERDICT_CODES,
    cell_verdict,
    decide,
    equivalence_alpha,
)
from symsweep.verdicts.two_sample import bonferroni_min, equivalence_p, holm

log = logging.getLogger(__name__)

CONTRACT = ("env", "policy", "transform", "accuracy", "ci_low", "ci_high", "p_value", "verdict", "n_test")


def _latest_per_cell(runs: list) -> list:
    """A resumed sweep may hold a FAILED or KILLED attempt and a FINISHED one: keep the best."""
    rank = {"FINISHED": 0, "RUNNING": 1, "FAILED": 2, "KILLED": 3}
    best: dict[str, object] = {}
    for r in runs:
        key = r.data.tags.get(CELL_KEY, r.info.run_id)
        cur = best.get(key)
        if cur is None or (rank.get(r.info.status, 9), -r.info.start_time) < (rank.get(cur.info.status, 9), -cur.info.start_time):
            best[key] = r
    return list(best.values())


def _one_configuration(cell: tuple[str, ...], runs: list) -> list:
    """The runs of the latest configuration of a cell: seeds of one configuration are repeats,
    another configuration (a parent resumed with changed settings, or a grid over some other
    parameter) is not, and pooling it in would blend two different results into one row."""
    by_pool: dict[str, list] = defaultdict(list)
    for r in runs:
        by_pool[r.data.tags.get(POOL_KEY, "")].append(r)
    if len(by_pool) == 1:
        return runs
    latest = max(by_pool.values(), key=lambda rs: max(r.info.start_time for r in rs))
    log.warning("%s ran under %d configurations in this sweep; the table reports the latest (%d of %d runs). "
                "Sweep other settings under separate experiment names to compare them.",
                "/".join(cell), len(by_pool), len(latest), len(runs))
    return latest


def failed_cells(tracker: Tracker, parent_id: str) -> list[str]:
    return [r.info.run_name for r in _latest_per_cell(tracker.children(parent_id)) if r.info.status != "FINISHED"]


def collate(tracker: Tracker, parent_id: str, margin: float | None = None, alpha: float | None = None) -> list[Row]:
    """The rows of the sweep ``parent_id``, one per (env, policy, transform), refuted about the
    axis its groups turn about (:func:`~symsweep.stages.group_summary.group_axis`), as the report's."""
    return collate_runs(tracker.children(parent_id), margin, alpha, group_axis(tracker.client.get_run(parent_id)))


def collate_runs(children: list, margin: float | None = None, alpha: float | None = None,
                 about: str | None = None) -> list[Row]:
    """:func:`collate` on a sweep's child runs, already fetched.

    Each row is decided again here, after Holm's correction across every row of the sweep
    (the family the report names): a sweep of twenty cells tests twenty hypotheses, and its
    "asymmetric" and "symmetric" verdicts must hold for the table as a whole. Then a symmetric
    row that another row refutes becomes underpowered (:func:`~symsweep.stages.group_summary.refute`), and each
    transform's answering row is marked (``best_answer``, :mod:`symsweep.tracking.answers`).
    ``about``: the axis the groups turn about (:func:`~symsweep.stages.group_summary.group_axis`)."""
    groups: dict[tuple[str, str, str, str], list] = defaultdict(list)
    for r in _latest_per_cell(children):
        t = r.data.tags
        groups[(t.get(ENV, "?"), t.get(POLICY, "?"), t.get(TRANSFORM, "?"), t.get(TEST_MODE, OBSERVATIONAL))].append(r)
    rows, rules = [], []
    for (env, policy, transform, mode), runs in groups.items():
        runs = _one_configuration((env, policy, transform) + ((mode,) if mode != OBSERVATIONAL else ()), runs)
        ok = [r for r in runs if r.info.status == "FINISHED" and "n_test" in r.data.metrics]
        if not ok:
            err = next((r.data.tags.get(ERROR, "") for r in runs if r.data.tags.get(ERROR)), "not finished")
            rows.append(Row(env, policy, transform, math.nan, math.nan, math.nan, math.nan, FAILED, 0, math.nan, 0,
                            math.nan, err, test=mode))
            rules.append(None)
            continue
        params = ok[0].data.params
        rule = VerdictSpec(
            margin=float(params.get("verdict.margin", 0.05) if margin is None else margin),
            alpha=float(params.get("verdict.alpha", 0.01) if alpha is None else alpha),
            confidence=float(params.get("verdict.confidence", 0.95)),
        )
        rows.append(_pooled((env, policy, transform), ok, rule, mode))
        rules.append(rule)
    _correct_for_sweep(rows, rules)
    live = [rule for rule in rules if rule is not None]
    refute(rows, frames_of(children), live[0].margin if live else 0.05, about)
    mark_best(rows)
    rows.sort(key=lambda r: (r.env, sort_key(r.transform), r.policy, MODES.index(r.test) if r.test in MODES else 9))
    return rows


def _pooled(cell: tuple[str, str, str], ok: list, rule: VerdictSpec, mode: str = OBSERVATIONAL) -> Row:
    """One row from a cell's finished repeats: their test sets are independent, so the pooled
    correct counts are binomial, and "some statistic fired" over seeds is Bonferroni's."""
    m = [r.data.metrics for r in ok]
    n = int(sum(x["n_test"] for x in m))

    def pooled_correct(metric: str) -> int | None:
        if not all(metric in x for x in m):
            return None
        return int(round(sum(x[metric] * x["n_test"] for x in m)))

    gru = decide(pooled_correct("test_accuracy"), n, rule.margin, rule.alpha, rule.confidence)
    trees_correct = pooled_correct("trees_accuracy")
    # Runs recorded before the six-statistic rule carry only the GRU's accuracy.
    p_asym = [x.get("p_asymmetry", gru.p_value if len(m) == 1 else math.nan) for x in m]
    p_asymmetry = p_asym[0] if len(m) == 1 else bonferroni_min(p_asym)
    if not math.isfinite(p_asymmetry):
        p_asymmetry = gru.p_value
    p_equiv = [equivalence_p(gru.correct, n, rule.margin)]
    if trees_correct is not None:
        p_equiv.append(equivalence_p(trees_correct, n, rule.margin))
    # A cell planned at several sizes (data.max_traj) pays for its looks, as its own p-values did.
    p_equiv = [min(1.0, p / min(x.get("look_share", 1.0) for x in m)) for p in p_equiv]
    required = [x.get("planted_required", math.nan) for x in m]
    detected = [x.get("planted_rarity", math.nan) for x in m]
    planted = max(detected) if all(math.isfinite(d) for d in detected) else math.nan
    accs = [x["test_accuracy"] for x in m]
    inits = [x["init_accuracy"] for x in m if "init_accuracy" in x]
    confounded = any(r.data.tags.get(VERDICT) == CONFOUNDED for r in ok)
    return Row(
        *cell, gru.accuracy, gru.ci_low, gru.ci_high, p_asymmetry, CONFOUNDED if confounded else "", n,
        float(np.std(accs)) if len(accs) > 1 else 0.0, len(ok), float(np.mean(inits)) if inits else math.nan, "",
        p_equivalence=max(p_equiv),
        trees_accuracy=trees_correct / n if trees_correct is not None and n else math.nan,
        gru_auc=_mean_metric(m, "gru_auc"), trees_auc=_mean_metric(m, "trees_auc"),
        learned=all(x.get("learned", 1.0) > 0 for x in m),
        planted_rarity=planted, planted_required=min(required) if all(math.isfinite(q) for q in required) else math.nan,
        test=mode,
        n_traj=int(sum(x.get("n_traj", 0) for x in m)),
    )


def _mean_metric(metrics: list[dict], name: str) -> float:
    values = [x[name] for x in metrics if name in x]
    return float(np.mean(values)) if len(values) == len(metrics) else math.nan


def _correct_for_sweep(rows: list[Row], rules: list[VerdictSpec | None]) -> None:
    """Holm-adjust the rows' p-values over the sweep, then give each row its verdict.

    The family is the sweep's cells of one test mode. Each mode asks its own question of the
    same transforms (is the data symmetric; is the closed loop; is the environment), and a
    mode's table must read the same whether it was swept alone or beside the others: one
    family over all of them would make each mode's verdicts weaker for every mode added."""
    for mode in dict.fromkeys(r.test for r in rows):
        _correct_family(rows, rules, [i for i, rule in enumerate(rules) if rule is not None and rows[i].test == mode])


def _correct_family(rows: list[Row], rules: list[VerdictSpec | None], live: list[int]) -> None:
    p_adj = holm([rows[i].p_value for i in live])
    eq_adj = holm([rows[i].p_equivalence for i in live])
    for i, pa, pe in zip(live, p_adj, eq_adj, strict=True):
        row, rule = rows[i], rules[i]
        row.p_adjusted, row.p_equivalence_adjusted, row.holm_family = pa, pe, len(live)
        if row.verdict == CONFOUNDED:
            continue
        sensitive = row.planted_rarity <= row.planted_required  # False when either is NaN
        row.verdict = cell_verdict(pa, pe, row.learned, sensitive, rule.alpha, equivalence_alpha(rule.confidence))


def cell_text(row: Row, bold: tuple[str, str] = ("", "")) -> str:
    """A cell's GRU accuracy (%), ± its spread over seeds, and its verdict's mark."""
    txt = f"{100 * row.accuracy:.1f}"
    if row.n_seeds > 1:
        txt += f"±{100 * row.accuracy_std:.1f}"
    return tables.marked(txt, row.verdict, bold)


def column_name(row: Row, modes: set[str]) -> str:
    """A table column: the policy, and the test mode when the env's rows have more than one."""
    return row.policy if len(modes) <= 1 else f"{row.policy} ({row.test})"  # what Row.policy_label reads


def _grid(rows: list[Row]) -> dict[str, tuple[list[str], list[str], dict[tuple[str, str], Row]]]:
    """Per env: its transforms, its columns (policies; side by side per test mode when a sweep
    ran several), and the row of each (transform, column)."""
    modes: dict[str, set[str]] = defaultdict(set)
    for r in rows:
        modes[r.env].add(r.test)
    out: dict[str, tuple[list[str], list[str], dict]] = {}
    order: dict[str, tuple] = {}
    for r in rows:
        transforms, columns, cells = out.setdefault(r.env, ([], [], {}))
        col = column_name(r, modes[r.env])
        if r.transform not in transforms:
            transforms.append(r.transform)
        if col not in columns:
            columns.append(col)
            order[col] = (r.policy != "random", r.policy, MODES.index(r.test) if r.test in MODES else 9)
        cells[(r.transform, col)] = r
    for transforms, columns, _ in out.values():
        transforms.sort(key=sort_key)
        columns.sort(key=lambda c: order[c])
    return out


LEGEND = (f"GRU test accuracy (%) and its verdict's mark: {tables.MARKS_LEGEND}. Symmetric cells are also bold. "
          "A confounded transform is answered by its re-run below it: @intervened (from the transformed "
          "starts) where the simulator restarts from states, else @matched (table.csv: best_answer). "
          "Verdicts are Holm-corrected over the sweep's cells, re-runs included.")


def _pivot(rows: list[Row], bold: tuple[str, str]) -> list[tuple[str, list[str], list[list[str]]]]:
    """Per environment: the header (transform, then the policies) and one text row per transform."""
    out = []
    for env, (transforms, policies, cells) in _grid(rows).items():
        body = [[t, *(cell_text(cells[(t, p)], bold) if (t, p) in cells else "" for p in policies)] for t in transforms]
        out.append((env, ["transform", *policies], body))
    return out


def to_markdown(rows: list[Row]) -> str:
    lines = []
    for env, header, body in _pivot(rows, ("**", "**")):
        lines += [f"### {env}", "", tables.markdown(header, body), ""]
    return "\n".join(lines + [LEGEND, ""])


def to_latex(rows: list[Row]) -> str:
    out = []
    for env, (transforms, policies, cells) in _grid(rows).items():
        out += [
            "\\begin{table}[t]", "\\centering",
            f"\\caption{{Discriminator test accuracy (\\%) for {env.replace('_', chr(92) + '_')}. Bold: symmetric.}}",
            "\\begin{tabular}{|l|" + "c|" * len(policies) + "}", "\\hline",
            "\\textbf{Transformation} & " + " & ".join(f"\\textbf{{{p}}}" for p in policies) + " \\\\", "\\hline",
        ]
        for t in transforms:
            vals = [cell_text(cells[(t, p)], ("\\textbf{", "}")).replace(tables.MARKS[SYMMETRIC], "").replace("†", "$^\\dagger$").replace("✗", "--").replace("±", "$\\pm$")
                    if (t, p) in cells else "" for p in policies]
            out.append(t.replace("_", "\\_") + " & " + " & ".join(vals) + " \\\\ \\hline")
        out += ["\\end{tabular}", "\\end{table}", ""]
    return "\n".join(out)


def to_csv(rows: list[Row]) -> str:
    first = [*CONTRACT, "test"]  # the contract, then the test mode: a row per (cell, mode)
    fields = first + [f for f in asdict(rows[0]) if f not in first] if rows else first
    return tables.csv_text(fields, ([asdict(r)[f] for f in fields] for r in rows))


def to_rich(rows: list[Row]) -> list[Table]:
    return [tables.rich(f"{env}: test accuracy (%)", header, body, right=header[1:])
            for env, header, body in _pivot(rows, ("[bold green]", "[/]"))]


def write_report(tracker: Tracker, experiment: str, outputs: Path, parent_id: str | None = None,
                 console: Console | None = None) -> list[Row]:
    parent_id = parent_id or tracker.latest_parent(experiment)
    if parent_id is None:
        raise SymsweepError(f"no sweep found for experiment {experiment!r} at {tracker.uri}; run `python -m symsweep +experiment={experiment} -m` first")
    parent, children = tracker.client.get_run(parent_id), tracker.children(parent_id)
    about = group_axis(parent)
    rows = collate_runs(children, about=about)
    out = Path(outputs) / experiment
    tables.write_files(out, {"table.md": to_markdown(rows), "table.tex": to_latex(rows), "table.csv": to_csv(rows)})
    panels = {}
    for env, (transforms, policies, cells) in _grid(rows).items():
        acc = np.array([[cells[(t, p)].accuracy if (t, p) in cells else np.nan for p in policies] for t in transforms])
        labels = [[cell_text(cells[(t, p)]) if (t, p) in cells else "" for p in policies] for t in transforms]
        panels[env] = (transforms, policies, acc, labels)
    if panels:
        with atomic_path(out / "table.png") as tmp:
            heatmap(panels, tmp)
    margin = float(children[0].data.params.get("verdict.margin", 0.05)) if children else 0.05
    scan_files, scan_lines = write_scans(rows, out, margin)
    group_files, group_lines = write_groups(rows, frames_of(children), out, margin, about)
    summarise(tracker, parent, children, rows,
              [out / n for n in ("table.md", "table.csv", "table.png")] + scan_files + group_files)
    console = console or Console()
    for tab in to_rich(rows):
        console.print(tab)
    console.print(LEGEND)
    families = {r.test: r.holm_family for r in rows}
    over = (f"the {max(families.values(), default=0)} cells of this sweep" if len(families) <= 1 else
            "each test mode's cells of this sweep (" + ", ".join(f"{m}: {k}" for m, k in families.items()) + ")")
    console.print(f"multiple testing: Holm over {over} (parent run {parent_id}), for both the asymmetry and the "
                  "equivalence p-values (table.csv: p_adjusted, p_equivalence_adjusted)")
    console.print(f"written: {out}/table.{{md,tex,csv,png}}  (MLflow parent run {parent_id})")
    for line in scan_lines + group_lines:
        console.print(line)
    console.print(f"browse: mlflow ui --backend-store-uri {tracker.uri}, then "
                  f"http://127.0.0.1:5000/{ui_path(parent.info.experiment_id)}")
    return rows


def summarise(tracker: Tracker, parent, children: list, rows: list[Row], files: list[Path]) -> None:
    """The sweep's outcome on its parent run, where the UI shows it: how many cells got each
    verdict, how long the sweep took, its tables as artifacts, and the table as its description."""
    ends = [r.info.end_time for r in children if r.info.end_time]
    metrics: dict[str, float] = {"n_cells": len(rows), **{f"n_{v}": sum(r.verdict == v for r in rows) for v in VERDICT_CODES}}
    if ends:
        metrics["wall_time_s"] = (max(ends) - parent.info.start_time) / 1000.0
    command = parent.data.tags.get(COMMAND, "")
    note = "\n".join([f"**Sweep** `{command}`" if command else "**Sweep**", "",
                      ", ".join(f"{int(metrics[f'n_{v}'])} {v}" for v in VERDICT_CODES if metrics[f"n_{v}"]), "",
                      to_markdown(rows)])
    tracker.summarise_sweep(parent.info.run_id, metrics, note, files)
