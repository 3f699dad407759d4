"""Which row answers a transform (symsweep.tracking.answers), and which re-runs a confounded cell
gets (symsweep.sweep.cell.reruns): the interventional re-run before the matched one, and matching
only where the env cannot restart from given states."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from symsweep.compare import diff
from symsweep.sweep.cell import reruns
from symsweep.sweep.systems import cell_key, intervenes, resolve_cell, validate
from symsweep.tracking.answers import INTERVENED, MATCHED, answer_rank, best_answers, mark_best
from symsweep.tracking.results import Row
from symsweep.util.errors import SchemaError
from tests.helpers.config import compose_config

A, S, C, F, INC = "asymmetric", "symmetric", "confounded", "failed", "inconclusive"


def _row(transform: str, verdict: str, acc: float = 0.5, policy: str = "random", test: str = "observational") -> Row:
    return Row("billiard", policy, transform, acc, acc - 0.02, acc + 0.02, 0.5, verdict, 2000, 0.0, 1, math.nan, "",
               test=test)


def _answer(rows: list[Row], base: str, policy: str = "random", test: str = "observational") -> str:
    return best_answers(rows)[("billiard", policy, test)][base].transform


# ---------------------------------------------------------------------- the answering row


def test_a_cell_that_is_not_confounded_answers_for_itself_whatever_re_runs_exist():
    rows = [_row("c4@matched", A, .8), _row("c4@intervened", A, .8), _row("c4", S)]
    assert _answer(rows, "c4") == "c4"


def test_a_confounded_cell_is_answered_by_its_interventional_re_run_before_its_matched_one():
    for order in ([0, 1, 2], [2, 1, 0], [1, 2, 0]):
        rows = [[_row("translate_x", C, .9), _row("translate_x@matched", INC, .52),
                 _row("translate_x@intervened", A, .97)][i] for i in order]
        assert _answer(rows, "translate_x") == "translate_x@intervened", order
    # even when the matched re-run reads decided and the interventional one does not
    rows = [_row("translate_x", C, .9), _row("translate_x@intervened", INC, .52), _row("translate_x@matched", A, .7)]
    assert _answer(rows, "translate_x") == "translate_x@intervened"


def test_matching_answers_where_nothing_intervened_and_a_failed_re_run_answers_nothing():
    assert _answer([_row("translate_x", C, .9), _row("translate_x@matched", A, .7)], "translate_x") == \
        "translate_x@matched"
    rows = [_row("translate_x", C, .9), _row("translate_x@intervened", F, math.nan)]
    assert _answer(rows, "translate_x") == "translate_x"  # the confounded cell stays what is known
    assert "c4" not in best_answers([_row("c4", F, math.nan)])[("billiard", "random", "observational")]
    # a reader that reports failures sees a transform that has nothing else
    assert best_answers([_row("c4", F, math.nan)], failed=True)[("billiard", "random", "observational")]["c4"].verdict == F


def test_each_policy_and_test_mode_has_answers_of_its_own():
    rows = [_row("translate_x", C, .9), _row("translate_x@intervened", A, .97),
            _row("translate_x", A, .97, test="interventional"), _row("translate_x", C, .9, policy="rl")]
    assert _answer(rows, "translate_x") == "translate_x@intervened"
    assert _answer(rows, "translate_x", test="interventional") == "translate_x"
    assert _answer(rows, "translate_x", policy="rl") == "translate_x"


def test_ranks_put_an_unknown_variant_last():
    ranks = [answer_rank(_row(t, v)) for t, v in (("c4", S), ("c4@intervened", A), ("c4@matched", A), ("c4", C),
                                                   ("c4@other", A))]
    assert ranks == sorted(ranks) and len(set(ranks)) == 5


def test_table_csv_marks_one_answer_per_transform():
    rows = [_row("identity", S), _row("translate_x", C, .9), _row("translate_x@intervened", A, .97)]
    mark_best(rows)
    assert [r.best_answer for r in rows] == [True, False, True]


# ---------------------------------------------------------------------- compare reads answers


def test_compare_reads_a_matched_answer_replaced_by_an_interventional_one_as_one_change():
    base = [_row("translate_x", C, .9), _row("translate_x@matched", INC, .52), _row("c4", S)]
    cand = [_row("translate_x", C, .9), _row("translate_x@intervened", A, .97), _row("c4", S)]
    (change,) = diff(base, cand)
    assert change.transform == "translate_x@matched → translate_x@intervened"
    assert (change.change, change.baseline_verdict, change.candidate_verdict) == ("verdict", INC, A)
    same = [_row("translate_x", C, .9), _row("translate_x@intervened", INC, .52), _row("c4", S)]
    (change,) = diff(base, same)
    assert change.change == "answer"  # same verdict and accuracy, another re-run answers it
    assert diff(cand, cand) == []
    # the confounded cell itself moved, but its answer did not: nothing to report
    assert diff(cand, [replace(cand[0], accuracy=.8, ci_low=.78, ci_high=.82), *cand[1:]]) == []


def test_compare_still_reports_a_cell_that_failed():
    (change,) = diff([_row("c4", S)], [_row("c4", F, math.nan)])
    assert (change.change, change.candidate_verdict) == ("verdict", F)


# ---------------------------------------------------------------------- which re-runs run


@pytest.fixture(scope="module")
def cell(tmp_path_factory):
    data = tmp_path_factory.mktemp("data")
    return resolve_cell(compose_config("transform=translate_x", f"paths.data={data}"))


def test_a_confounded_simulator_cell_is_intervened_and_not_matched(cell):
    assert cell.intervened is not None and cell.intervened.intervention.mode == "interventional"
    # the test=interventional cell's labelling (same key), outside data/labelled (DVC's transform stage's)
    inter = resolve_cell(compose_config("transform=translate_x", "test=interventional",
                                        f"paths.data={cell.intervened.path.parents[5]}"))
    assert cell.intervened.key == inter.labels.key and cell.intervened.path.parts[-6] == "reruns"
    assert reruns(cell, C) == (INTERVENED,)
    assert reruns(cell, A) == reruns(cell, S) == ()
    assert reruns(replace(cell, matching="on"), C) == (INTERVENED, MATCHED)  # asked for: both
    assert reruns(replace(cell, matching="off"), C) == (INTERVENED,)


def test_matching_is_the_fallback_where_nothing_can_be_re_simulated(cell):
    no_sim = replace(cell, intervened=None)  # what recorded data or control.intervene=off resolve to
    assert reruns(no_sim, C) == (MATCHED,)
    assert reruns(no_sim, S) == ()
    assert reruns(replace(no_sim, matching="off"), C) == ()
    off = resolve_cell(compose_config("transform=translate_x", "control.intervene=off"))
    assert off.intervened is None and off.intervened_key == "" and reruns(off, C) == (MATCHED,)
    assert off.key == cell_key(compose_config("transform=translate_x"))  # the raw cell is the same cell


@pytest.mark.parametrize(("overrides", "expected"), [
    (["env=billiard"], True),
    (["env=uav_wind", "policy=random_uav"], True),
    (["env=pusher", "policy=random_pusher"], True),
    (["env=cartpole"], True),
    (["env=mountain_car"], True),
    (["env=parquet", "policy=recorded", "env.path=logs/*.parquet"], False),  # recorded data: no simulator
    (["env=gymnasium", "env.id=Blackjack-v1"], False),  # no reset hook
    (["env=billiard", "test=interventional"], False),  # nothing to re-run: it cannot be confounded
    (["env=billiard", "control.intervene=off"], False),
])
def test_which_cells_intervene(overrides, expected):
    assert intervenes(compose_config(*overrides)) is expected


def test_a_bad_intervene_setting_or_reset_hook_fails_before_any_work():
    with pytest.raises(SchemaError, match="control.intervene 'always' is not a choice"):
        validate(compose_config("transform=translate_x", "control.intervene=always"))
    bad_hook = compose_config("env=gymnasium", "env.id=CartPole-v1", "env.reset_to=nowhere:hook",
                              "env.schema={frame: {dim: 1d, axes: [x]}, fields: {x: {kind: scalar, obs: [0]}}}",
                              "transform=identity")
    with pytest.raises(SchemaError, match="env.reset_to 'nowhere:hook' does not import"):
        validate(bad_hook)
