"""`symsweep.evaluate`: each policy's task measures, reproducible and with intervals."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from symsweep.evaluate import _summary
from tests.helpers.cli import run_cli


def test_summary_uses_wilson_for_rates_and_a_normal_interval_otherwise():
    mean, lo, hi = _summary(np.array([1.0] * 30 + [0.0] * 70))
    assert mean == pytest.approx(0.3) and 0.2 < lo < 0.3 < hi < 0.4
    mean, lo, hi = _summary(np.array([1.0, 2.0, 3.0, 4.0]))
    assert mean == 2.5 and lo < 2.5 < hi


@pytest.mark.slow
def test_evaluate_reports_the_uav_random_policy_and_is_reproducible(workdir):
    args = ["-m", "symsweep.evaluate", "env=uav_wind", "policy=random_uav", "experiment_name=ev",
            "evaluate.n_episodes=40"]
    runs = []
    for _ in range(2):
        r = run_cli(args, workdir)
        assert r.returncode == 0, r.stderr[-2000:]
        with open(workdir / "outputs/ev/policies.csv") as fh:
            runs.append(list(csv.DictReader(fh)))
    assert runs[0] == runs[1]
    metrics = {row["metric"]: row for row in runs[0]}
    assert set(metrics) == {"reached_any", "reached_both", "crashed", "final_distance_to_next"}
    assert all(row["policy"] == "random" and row["n_episodes"] == "40" for row in runs[0])
    assert 0.0 <= float(metrics["reached_any"]["mean"]) <= 1.0


def test_evaluate_says_so_when_a_system_has_no_task(workdir):
    r = run_cli(["-m", "symsweep.evaluate", "env=billiard", "evaluate.n_episodes=10"], workdir)
    assert r.returncode == 0 and "no task measures" in r.stdout
