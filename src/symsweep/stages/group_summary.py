"""The report's group summary: ``groups.md`` and ``groups.csv`` under ``outputs/<experiment>/``.

For each (env, policy, test mode) of a sweep, the group its symmetric cells generate
(:mod:`symsweep.groups.algebra`), the elements found broken with their accuracies, the escnn gspace
that builds the group in, the elements the group predicts that no cell tested, and every
contradiction, a predicted element that a cell found asymmetric. Contradictions are also
logged as warnings: they mean low power or a bug, and must be seen.

Each transform counts once, with the best answer the sweep has for it: the cell as run, or,
where that cell is confounded (its starts alone differ), its re-run, shown under its name:
interventional (``<transform>@intervened``) where the simulator restarts from states, else on
matched starts (``<transform>@matched``); :mod:`symsweep.tracking.answers` decides. Each test mode
(observational, interventional, replay) gets summaries of its own: the data's group, the closed
loop's and the environment's.
"""

from __future__ import annotations

import logging
from pathlib import Path

from symsweep.groups.algebra import GroupSummary, frame_from_tag, refutations, summarise_group
from symsweep.groups.gspaces import escnn_gspace
from symsweep.schema.fields import Frame
from symsweep.tracking import tables
from symsweep.tracking.answers import best_answers
from symsweep.tracking.results import Row
from symsweep.tracking.runs import ENV, FRAME
from symsweep.verdicts.rule import UNDERPOWERED

log = logging.getLogger(__name__)

HEADER = ("env", "policy", "mode", "group", "order", "generators", "escnn", "symmetric", "broken",
          "undecided", "translations", "other_symmetric", "predicted_untested", "contradictions", "strains")


def frames_of(children: list) -> dict[str, Frame]:
    """Each env's frame, from the tag its cells recorded."""
    frames: dict[str, Frame] = {}
    for r in children:
        tag = r.data.tags.get(FRAME)
        if tag and r.data.tags.get(ENV) not in frames:
            frames[r.data.tags[ENV]] = frame_from_tag(tag)
    return frames


def _best(r: Row) -> float:
    """The larger of the two discriminators' accuracies: the stronger lower bound on a violation."""
    return max((a for a in (r.accuracy, r.trees_accuracy) if a == a), default=r.accuracy)


def _answers(rows: list[Row]) -> dict[tuple[str, str, str], dict[str, Row]]:
    """Per (env, policy, test mode), each base transform's row: a re-run replaces a confounded
    one, the interventional before the matched (the one choice every reader makes)."""
    return best_answers(rows)


def refute(rows: list[Row], frames: dict[str, Frame], margin: float = 0.05) -> None:
    """Turn each symmetric row that another row refutes (:func:`symsweep.groups.algebra.refutations`)
    into ``underpowered``, saying why in ``refuted_by``: never a "symmetric" the sweep's own
    cells disprove. Rows of an env with no recorded frame are left as they are."""
    for (env, _policy, _mode), answers in _answers(rows).items():
        if env not in frames:
            continue
        found = refutations(frames[env], [(r.transform, r.verdict, _best(r)) for r in answers.values()], margin)
        for r in answers.values():
            if r.transform in found:
                r.verdict, r.refuted_by = UNDERPOWERED, found[r.transform]
                log.warning("%s/%s/%s: symmetric refuted, now underpowered: %s", r.env, r.policy, r.transform,
                            found[r.transform])


def group_summaries(rows: list[Row], frames: dict[str, Frame], margin: float = 0.05) -> list[GroupSummary]:
    """One summary per (env, policy, test mode) whose env recorded its frame."""
    out = []
    for (env, policy, mode), answers in _answers(rows).items():
        tested = [(r.transform, r.verdict, _best(r)) for r in answers.values()]
        if env not in frames:
            log.warning("groups: %s has no recorded frame (cells from an older symsweep); rerun them to place "
                        "their transforms in a group", env)
            continue
        out.append(summarise_group(env, policy, mode, frames[env], tested, margin))
    return out


def _listed(elements, with_accuracy: bool = False) -> str:
    return "; ".join(f"{e.name} {100 * e.accuracy:.1f}" if with_accuracy else e.name for e in elements)


def write_groups(rows: list[Row], frames: dict[str, Frame], out: Path,
                 margin: float = 0.05) -> tuple[list[Path], list[str]]:
    """Write groups.md and groups.csv; return the paths, and one console line per summary
    (contradictions included, which are also logged as warnings)."""
    summaries = group_summaries(rows, frames, margin)
    body, lines, md = [], [], ["# Symmetry groups", "",
                                "The group each (env, policy, test mode)'s symmetric cells generate: the smallest "
                                "group the verdicts prove. Broken elements say what it is not; predicted elements "
                                "are those the group holds that no cell tested (run them with "
                                "`report.closure=true`). See docs/groups.md.", ""]
    for s in summaries:
        escnn = escnn_gspace(s.group, s.frame)
        order = "inf" if s.group.order == float("inf") else int(s.group.order)
        body.append((s.env, s.policy, s.mode, s.group.name, order, _listed(s.generators), escnn,
                     _listed(s.symmetric), _listed(s.broken, True), _listed(s.undecided, True),
                     _listed(s.translations), _listed(s.other_symmetric), "; ".join(s.predicted),
                     " | ".join(s.contradictions), " | ".join(s.strains)))
        md += [f"## {s.env} / {s.policy} ({s.mode})", "",
               f"**{s.description}**" + (f" · escnn: `gspaces.{escnn}`" if escnn else ""), ""]
        md += [f"- {label}: {text}" for label, text in (
            ("symmetric", _listed(s.symmetric)),
            ("broken (the better discriminator's accuracy, %)", _listed(s.broken, True)),
            ("undecided (underpowered, inconclusive or confounded)", _listed(s.undecided, True)),
            ("translations that are symmetries", _listed(s.translations)),
            ("also symmetric, outside the group about the rotation axis", _listed(s.other_symmetric)),
            ("predicted by the group, not tested", "; ".join(s.predicted)),
        ) if text]
        md += [f"- **contradiction**: {c}" for c in s.contradictions] or ["- contradictions: none"]
        md += [f"- strain: {c}" for c in s.strains]
        md.append("")
        line = f"group {s.env}/{s.policy} ({s.mode}): {s.description}" + (f"; escnn {escnn}" if escnn else "")
        if s.predicted:
            line += f"; predicted, not tested: {', '.join(s.predicted)}"
        lines.append(line)
        for c in s.contradictions:
            log.warning("group contradiction: %s", c)
            lines.append(f"[bold red]contradiction[/]: {c}")
        lines += [f"strain: {c}" for c in s.strains]
    if not summaries:  # still written, so the files a pipeline declares always exist
        md.append("No finished cell recorded its frame, so no transform could be placed in a group.")
    tables.write_files(out, {"groups.md": "\n".join(md), "groups.csv": tables.csv_text(HEADER, body)})
    return [out / "groups.md", out / "groups.csv"], lines


def closure_cells(rows: list[Row], frames: dict[str, Frame], margin: float = 0.05) -> list[tuple[str, str, str, str]]:
    """The (env, policy, test mode, transform) cells that the groups predict and no cell ran."""
    return [(s.env, s.policy, s.mode, name) for s in group_summaries(rows, frames, margin) for name in s.predicted]
