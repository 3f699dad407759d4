"""`symsweep.compare`: the cells that changed between two sweeps, and an exit code to alert on."""

from __future__ import annotations

import csv
import math

import pytest

from symsweep.compare import diff
from symsweep.tracking.results import Row
from tests.helpers.cli import ONE_SPLIT


def _row(transform: str, acc: float, verdict: str, half: float = 0.02, policy: str = "random") -> Row:
    return Row("billiard", policy, transform, acc, acc - half, acc + half, 0.5, verdict, 2000, 0.0, 1, math.nan, "")


def test_diff_reports_verdict_changes_big_shifts_and_missing_cells():
    base = [_row("identity", 0.50, "symmetric"), _row("c4", 0.51, "symmetric"), _row("c3", 0.90, "asymmetric"),
            _row("c8", 0.80, "asymmetric"), _row("reflect_x", 0.50, "symmetric")]
    cand = [_row("identity", 0.52, "symmetric"),   # moved 2 pp, inside 2+2: not reported
            _row("c4", 0.70, "asymmetric"),        # verdict changed
            _row("c3", 0.95, "asymmetric"),        # moved 5 pp > 4: accuracy shift
            _row("c8", 0.80, "asymmetric"),        # unchanged
            _row("rotate", 0.85, "asymmetric")]    # only in the candidate; reflect_x only in the baseline
    changes = {c.transform: c for c in diff(base, cand)}
    assert set(changes) == {"c4", "c3", "rotate", "reflect_x"}
    assert changes["c4"].change == "verdict" and changes["c4"].candidate_verdict == "asymmetric"
    assert changes["c3"].change == "accuracy"
    assert changes["c3"].delta == pytest.approx(0.05) and changes["c3"].threshold == pytest.approx(0.04)
    assert changes["rotate"].change == "added" and changes["reflect_x"].change == "removed"


def test_diff_keys_cells_by_policy_too():
    changes = diff([_row("c4", 0.5, "symmetric", policy="rl")], [_row("c4", 0.5, "symmetric", policy="random")])
    assert sorted(c.change for c in changes) == ["added", "removed"]


@pytest.mark.slow
def test_compare_two_real_sweeps_flags_the_verdict_that_gravity_breaks(workdir):
    from tests.helpers.cli import run_cli

    # Small on purpose: without gravity the reflection is at chance but its interval too wide
    # to call symmetric (inconclusive); gravity makes it plainly asymmetric.
    # In-process (the basic launcher): this is about compare, and the joblib launcher the
    # experiment picks is tested end to end by tests/test_sweep_verdicts.py.
    sweep = ["-m", "symsweep", "+experiment=quick", "transform=identity,reflect_y", "data.n_traj=600",
             "discriminator.max_steps=30", "hydra/launcher=basic", *ONE_SPLIT]
    assert run_cli([*sweep, "-m"], workdir).returncode == 0
    r = run_cli(["-m", "symsweep.compare", "quick"], workdir)
    assert r.returncode == 2 and "only one sweep" in r.stderr
    # The same cells again, now with gravity along -y, which breaks the y reflection.
    assert run_cli([*sweep, "env.sim.gravity=3.0", "-m"], workdir).returncode == 0
    r = run_cli(["-m", "symsweep.compare", "quick"], workdir)
    assert r.returncode == 1, r.stdout + r.stderr
    with open(workdir / "outputs/quick/compare.csv") as fh:
        rows = {row["transform"]: row for row in csv.DictReader(fh)}
    assert rows["reflect_y"]["change"] == "verdict"
    assert rows["reflect_y"]["baseline_verdict"] != "asymmetric"
    assert rows["reflect_y"]["candidate_verdict"] == "asymmetric"
    assert "reflect_y" in (workdir / "outputs/quick/compare.md").read_text()
