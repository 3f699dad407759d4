"""Matched downsampling: inside the support, the two classes' starts must have one distribution.

The case that needs more than a support cut: starts uniform in a disc, translated along x and
wrapped. Every translated start that lands back in the disc is in the support, but their y
values keep the disc's marginal (crowded toward y = 0), so a support cut alone leaves the
classes apart. Coarsened exact matching must bring them together.
"""

from __future__ import annotations

import numpy as np

from symsweep.data.labelled import Labelled
from symsweep.data.trajectories import Trajectories
from symsweep.schema.parse import parse_schema
from symsweep.stages.matching import in_support, matched_subset

SCHEMA = parse_schema({
    "frame": {"dim": "2d", "axes": ["x", "y"], "bounds": {"x": [-1, 1], "y": [-1, 1]}, "anchor": "pos"},
    "fields": {"pos": {"kind": "point", "columns": ["x", "y"]}},
})
SUPPORT = [{"field": "pos", "disc": 0.5}]


def _translated_disc(n: int, rng: np.random.Generator) -> Labelled:
    r, phi = 0.5 * np.sqrt(rng.uniform(size=n)), rng.uniform(-np.pi, np.pi, size=n)
    x, y = r * np.cos(phi), r * np.sin(phi)
    label = (np.arange(n) % 2).astype(np.int8)
    x = np.where(label == 1, (x + rng.uniform(-2, 2, size=n) + 1) % 2 - 1, x)  # wrapped x translation
    trajs = Trajectories(traj_id=np.arange(n), t=np.zeros(n, dtype=np.float32),
                         columns={"x": x.astype(np.float32), "y": y.astype(np.float32)})
    return Labelled(trajs, label, rng.integers(0, 3, size=n).astype(np.int8))


def _abs_y_gap(data: Labelled) -> float:
    y = np.abs(data.trajs.columns["y"])
    return abs(float(y[data.label == 0].mean() - y[data.label == 1].mean()))


def test_support_cut_alone_leaves_the_translated_starts_crowded_toward_the_axis():
    data = _translated_disc(60_000, np.random.default_rng(0))
    cut = data.select(in_support(data, SCHEMA, SUPPORT))
    assert _abs_y_gap(cut) > 0.015  # E|y| is 0.212 for the disc, 0.189 for translated starts in it


def test_coarsened_exact_matching_gives_both_classes_one_start_distribution():
    data = _translated_disc(60_000, np.random.default_rng(0))
    matched = matched_subset(data, SCHEMA, SUPPORT, seed=0)
    assert _abs_y_gap(matched) < 0.005
    x = matched.trajs.columns["x"]
    assert abs(float(x[matched.label == 0].mean() - x[matched.label == 1].mean())) < 0.01
    for s in range(3):
        in_split = matched.split == s
        assert np.sum(in_split & (matched.label == 0)) == np.sum(in_split & (matched.label == 1))
    assert np.all(np.hypot(x, matched.trajs.columns["y"]) <= 0.5 + 1e-6)


def test_matching_is_reproducible_from_the_seed():
    data = _translated_disc(4_000, np.random.default_rng(1))
    a, b = matched_subset(data, SCHEMA, SUPPORT, seed=3), matched_subset(data, SCHEMA, SUPPORT, seed=3)
    np.testing.assert_array_equal(a.trajs.traj_id, b.trajs.traj_id)
