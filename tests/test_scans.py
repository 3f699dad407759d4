"""Scan reports: a sweep's fixed elements as curves, with the set found symmetric."""

from __future__ import annotations

import csv
import math

from symsweep.stages.scans import scan_families, write_scans
from symsweep.tracking.results import Row


def row(transform: str, accuracy: float, verdict: str, policy: str = "random") -> Row:
    return Row("billiard", policy, transform, accuracy, accuracy - 0.02, accuracy + 0.02, 0.5, verdict, 2000,
               0.0, 1, 0.5, "")


ROWS = [row("identity", 0.51, "symmetric"), row("c4", 0.50, "symmetric"),
        row("rot90_z", 0.50, "symmetric"), row("rot0_z", 0.51, "symmetric"), row("rot45_z", 0.93, "asymmetric"),
        row("rot180_z", 0.49, "symmetric"), row("rot45_z", 0.55, "inconclusive", policy="rl"),
        row("rot0_z", 0.50, "symmetric", policy="rl"), row("shift0.5_x", 0.8, "asymmetric")]


def test_a_family_needs_two_points_and_keeps_env_policy_and_order():
    families = scan_families(ROWS)
    assert set(families) == {"rot_z"}  # one shift is not a scan; identity and c4 are not scanned
    assert [(p.policy, p.value) for p in families["rot_z"]] == [("random", 0.0), ("random", 45.0), ("random", 90.0),
                                                                ("random", 180.0), ("rl", 0.0), ("rl", 45.0)]


def test_the_scan_files_hold_every_point_and_the_symmetric_set(tmp_path):
    written, found = write_scans(ROWS, tmp_path, margin=0.05)
    assert sorted(p.name for p in written) == ["scan_rot_z.csv", "scan_rot_z.md", "scan_rot_z.png"]
    assert found == ["scan rot_z, billiard/random: symmetric at 0, 90, 180 (of 4 scanned)",
                     "scan rot_z, billiard/rl: symmetric at 0 (of 2 scanned)"]
    with open(tmp_path / "scan_rot_z.csv") as fh:
        points = list(csv.DictReader(fh))
    assert [(r["policy"], float(r["value"]), r["verdict"]) for r in points][:4] == [
        ("random", 0.0, "symmetric"), ("random", 45.0, "asymmetric"), ("random", 90.0, "symmetric"),
        ("random", 180.0, "symmetric")]
    assert math.isclose(float(points[1]["ci_high"]), 0.95)
    md = (tmp_path / "scan_rot_z.md").read_text()
    assert "**billiard/random**: symmetric at 0, 90, 180 (of 4 scanned)" in md
    assert "**billiard/rl**: symmetric at 0 (of 2 scanned)" in md
    assert (tmp_path / "scan_rot_z.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_scan_shows_the_trees_beside_the_gru(tmp_path):
    """A point the GRU puts inside the band can be asymmetric by the trees: both are shown."""
    from dataclasses import replace

    rows = [replace(r, trees_accuracy=t) for r, t in zip(ROWS[2:6], (0.51, 0.50, 0.78, 0.49), strict=True)]
    write_scans(rows, tmp_path, margin=0.05)
    with open(tmp_path / "scan_rot_z.csv") as fh:
        assert [float(r["trees_accuracy"]) for r in csv.DictReader(fh)] == [0.50, 0.78, 0.51, 0.49]
    assert "| billiard | random | 45 | 93.0 | [91.0, 95.0] | 78.0 | asymmetric |" in (tmp_path / "scan_rot_z.md").read_text()
    assert (tmp_path / "scan_rot_z.png").stat().st_size > 0
