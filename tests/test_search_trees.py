"""The search's trees objective (search.objective=trees): a fixed-budget discriminator's held-out AUC.

Checked on two systems whose symmetries are known by construction: the stretched Gaussian of
test_search.py (mirrors across 30 and 120 degrees, the half turn), and random walks in a square
pen that stop at its walls (D4: mirrors at 0 + k*45 degrees and the quarter turns). The pen is
the pusher's case in small: the walls are its only asymmetry, and a kernel distance on the
summaries reads a pen turned by 10 degrees as the pen itself, where the trees do not.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from omegaconf import OmegaConf

from symsweep.data.trajectories import Trajectories
from symsweep.search.families import families
from symsweep.search.objective import SummaryMMD
from symsweep.search.optimise import FamilyResult, search_family
from symsweep.search.run import SearchOutcome, blind_spots, check_objective, refine_bound
from symsweep.search.trees_objective import TreesAUC, _auc
from symsweep.util.errors import ConfigError
from tests.test_search import PLANE, stretched


def penned(n_traj: int = 1600, steps: int = 10, seed: int = 0, half: float = 0.45) -> Trajectories:
    """Isotropic random walks from near the origin, held inside the square |x|, |y| <= ``half``
    (a step past a wall ends on it): the pen's D4 and nothing more."""
    rng = np.random.default_rng(seed)
    xy = rng.normal(size=(n_traj, 2)) * 0.2
    path = [xy.copy()]
    for _ in range(steps - 1):
        xy = np.clip(xy + rng.normal(size=(n_traj, 2)) * 0.12 * rng.exponential(size=(n_traj, 1)), -half, half)
        path.append(xy.copy())
    a = np.stack(path, axis=1).reshape(-1, 2)
    ids = np.repeat(np.arange(n_traj), steps)
    t = np.tile(np.arange(steps), n_traj).astype(np.float32)
    return Trajectories(ids, t, {"x": a[:, 0].astype(np.float32), "y": a[:, 1].astype(np.float32)})


@pytest.fixture(scope="module")
def pen() -> TreesAUC:
    return TreesAUC(penned(), PLANE, seed=1, max_iter=30)


def test_auc_is_the_mann_whitney_statistic():
    assert _auc(np.array([0.1, 0.2]), np.array([0.3, 0.4])) == 1.0
    assert _auc(np.array([0.3, 0.4]), np.array([0.1, 0.2])) == 0.0
    assert _auc(np.array([0.5, 0.5]), np.array([0.5, 0.5])) == 0.5  # ties count half


def test_trees_read_the_stretched_symmetries():
    objective = TreesAUC(stretched(n_traj=1200), PLANE, seed=1, max_iter=30)
    stat, threshold = objective.reference(0.01, 0)
    assert stat < threshold and 0.0 < threshold < 0.1
    for spec in ("mirror30", "mirror120", "rot180"):
        assert objective.p_value(spec) > 0.01, spec
    for spec in ("mirror0", "mirror90", "rot90", "rotate"):
        assert objective.p_value(spec) < 1e-4, spec
    assert objective("mirror30") < threshold < objective("mirror45")


def test_trees_are_a_fixed_function(pen):
    """No random part: the same candidate always scores the same (random angles too)."""
    assert pen("rotate") == pen("rotate") and pen("mirror31") == pen("mirror31")


def test_trees_see_the_walls_the_kernel_does_not(pen):
    """The pen turned by 10 degrees: the MMD's permutation test cannot tell it from the pen,
    the trees tell nearly every trajectory apart; the pen's own elements read as the null."""
    mmd = SummaryMMD(penned(), PLANE, seed=1)
    for spec in ("mirror10", "rot10"):
        assert mmd.p_value(spec, 100) > 0.05, spec
        assert pen(spec) > 0.3 and pen.p_value(spec) < 1e-12, spec
    for spec in ("mirror0", "mirror45", "rot90"):
        assert pen.p_value(spec) > 0.01, spec


@pytest.mark.slow
def test_the_trees_search_finds_the_pen():
    """search_family under the trees: the four mirror lines of D4 within 1 degree, read as the
    lattice at 0 + k*45 and proposed as such."""
    objective = TreesAUC(penned(n_traj=600), PLANE, seed=1, max_iter=20)
    _, threshold = objective.reference(0.01, 0)
    mirrors = families(PLANE, ["mirror"])[0]
    result = search_family(objective, objective.p_value, mirrors, 5.0, 0, np.random.default_rng(0),
                           threshold, 0.01, 0.5, profile_starts=4)
    kept = sorted(m.deg for m in result.kept)
    assert len(kept) == 4 and all(min(mirrors.distance(d, k) for d in kept) < 1.0 for k in (0, 45, 90, 135))
    assert result.lattice.startswith("4 lines at 0 + k*45 (named") and not result.whole
    assert result.proposals == ["mirror0", "mirror45", "mirror90", "mirror135"]


def test_an_unknown_objective_is_refused_by_name():
    with pytest.raises(ConfigError, match="search.objective: unknown objective 'gan'"):
        check_objective(OmegaConf.create({"objective": "gan"}))
    assert check_objective(OmegaConf.create({})) == "mmd"


def test_a_whole_family_the_certificate_breaks_is_called_a_blind_spot():
    mirrors, rots = families(PLANE, ["mirror", "rot"])
    whole = FamilyResult(rots, np.zeros(1), np.zeros(1), 1.0, [], 0.01, whole=True)
    found = FamilyResult(mirrors, np.zeros(1), np.zeros(1), 1.0, [], 0.01, proposals=["mirror0"])
    rows = [SimpleNamespace(transform="rotate", verdict="asymmetric", best_answer=True),
            SimpleNamespace(transform="mirror0", verdict="symmetric", best_answer=True)]
    outcome = SearchOutcome([whole, found], (0.0, 1.0), ["identity", "rotate", "mirror0"], [], rows=rows)
    (line,) = blind_spots(outcome)
    assert "'rot' whole" in line and "rotate asymmetric" in line and "search.objective=trees" in line
    rows[0].verdict = "symmetric"
    assert blind_spots(outcome) == []


@pytest.mark.parametrize("bad", [0, -1, "abc", None])
def test_a_refinement_bound_that_refines_nothing_is_refused_by_name(bad):
    with pytest.raises(ConfigError, match="search.refine_within"):
        refine_bound(OmegaConf.create({"refine_within": bad}))
    assert refine_bound(OmegaConf.create({"refine_within": "inf"})) == float("inf")
    assert refine_bound(OmegaConf.create({})) == 10.0
