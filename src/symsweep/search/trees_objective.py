"""The search's stronger objective: a fixed-budget discriminator's held-out AUC between τ and g·τ.

The kernel distance (:class:`symsweep.search.objective.SummaryMMD`) sees a change in the bulk of
the summaries' law. Some systems break a symmetry only in a tail: the pusher's square pen
matters only to the episodes whose ball reaches a wall, and a pen turned by 10° differs from the
pen only near its corners. There the MMD reads every mirror and every rotation as the identity
(docs/search.md#the-pusher), while the trees, one split on "the ball went past x = 0.5", see it
at once. So this objective trains the trees themselves, at a fixed budget, for each candidate g:

- the summaries are the kernel's (the trees' own, and the support function in
  ``DIRECTIONS`` directions, so a turned wall is seen too) of half A and of g·B;
- each half is cut, once, into two folds. The trees (scikit-learn's histogram gradient
  boosting, ``max_iter`` rounds, no early stopping, one fixed ``random_state``) fit on one
  fold of A against the same fold of g·B and score the other, and the other way round;
- the value is the mean of the two folds' held-out AUCs, less ½: 0 at a symmetry, ½ where
  the trees tell every trajectory apart.

It is a fixed, deterministic function of g (the halves, folds and every draw g makes are fixed,
and the trees have no random part), so the profile and the minimiser see one surface.

Its own test needs no permutations: within a fold, the held-out scores come from trees that
never saw that fold, so under "g is a symmetry" its AUC is a Mann-Whitney statistic between
exchangeable samples, whatever the trees learned. So each fold's one-sided rank p-value is valid
(scipy's normal form, corrected for ties: n is in the thousands); the two are combined by Bonferroni (twice the
smaller), which needs no independence between them. The acceptance line is the mean AUC's
normal quantile with the two folds taken as independent, which they nearly are.

Cost: g·B's summaries, which the MMD pays too, and two fits: 3.8 times the MMD's evaluation on
the pusher's 6,000 search trajectories (``benchmarks/search_objectives.py``). Use it where the MMD
reads a family whole that the certificate breaks (the search then says so: ``run.blind_spots``).
"""

from __future__ import annotations

import numpy as np
from scipy.stats import mannwhitneyu, norm, rankdata
from sklearn.ensemble import HistGradientBoostingClassifier
from threadpoolctl import threadpool_limits

from symsweep.data.trajectories import Trajectories
from symsweep.schema.fields import Schema
from symsweep.schema.transforms import Transform
from symsweep.search.objective import Halves
from symsweep.util.seeding import rng_for


class TreesAUC(Halves):
    """Held-out AUC (less ½) of gradient-boosted trees telling A from g·B, cross-fitted on two folds."""

    name, unit = "trees", "held-out AUC - 1/2"

    def __init__(self, trajs: Trajectories, schema: Schema, seed: int, max_iter: int = 100,
                 max_leaf_nodes: int = 15, learning_rate: float = 0.1, num_threads: int = 1) -> None:
        super().__init__(trajs, schema, seed)
        # OpenMP's threads spin at every barrier: on a shared machine (the certificate's jobs, a
        # test run) two threads were 4 to 8 times slower than one (docs/search.md#objective).
        # A fixed count also keeps the histograms' float sums, so the surface, the same on any
        # machine.
        self.num_threads = int(num_threads)
        self.params = {"max_iter": int(max_iter), "max_leaf_nodes": int(max_leaf_nodes),
                       "learning_rate": float(learning_rate), "early_stopping": False, "random_state": 0}
        rng = rng_for(seed, "search", "folds")
        self.fold_a = rng.permutation(self.a.n_traj) % 2
        self.fold_b = rng.permutation(self.b.n_traj) % 2

    def scores(self, spec: str | Transform) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per fold, the held-out scores of A's and of g·B's trajectories (trees fit on the other fold)."""
        zb = self.transformed(spec)
        out = []
        with threadpool_limits(self.num_threads):
            for k in (0, 1):
                fit_x = np.concatenate([self.sa[self.fold_a != k], zb[self.fold_b != k]])
                fit_y = np.r_[np.zeros(np.sum(self.fold_a != k)), np.ones(np.sum(self.fold_b != k))]
                trees = HistGradientBoostingClassifier(**self.params).fit(fit_x, fit_y)
                out.append((trees.predict_proba(self.sa[self.fold_a == k])[:, 1],
                            trees.predict_proba(zb[self.fold_b == k])[:, 1]))
        return out

    def __call__(self, spec: str | Transform) -> float:
        """The mean held-out AUC less ½: about 0 when g is a symmetry."""
        self.evaluations += 1
        return float(np.mean([_auc(sa, sb) for sa, sb in self.scores(spec)])) - 0.5

    def p_value(self, spec: str | Transform, n_perm: int = 200) -> float:
        """One-sided Mann-Whitney per fold (g·B scored above A), Bonferroni over the two folds."""
        del n_perm  # a rank test, valid under exchangeability: no permutations needed
        ps = [mannwhitneyu(sb, sa, alternative="greater", method="asymptotic").pvalue for sa, sb in self.scores(spec)]
        return float(min(1.0, 2.0 * min(ps)))

    def reference(self, alpha: float, n_perm: int) -> tuple[float, float]:
        """The identity's value and the mean AUC's ``1 - alpha`` quantile under exchangeability,
        less ½ (each fold's AUC has variance (n0 + n1 + 1) / (12 n0 n1))."""
        del n_perm
        var = []
        for k in (0, 1):
            n0, n1 = np.sum(self.fold_a == k), np.sum(self.fold_b == k)
            var.append((n0 + n1 + 1) / (12.0 * n0 * n1))
        return self("identity"), float(norm.ppf(1.0 - alpha) * np.sqrt(np.sum(var)) / 2.0)


def _auc(neg: np.ndarray, pos: np.ndarray) -> float:
    """P(a positive scores above a negative), ties counted half: the Mann-Whitney U over n0 n1."""
    ranks = rankdata(np.concatenate([neg, pos]))
    n0, n1 = len(neg), len(pos)
    return float((ranks[n0:].sum() - n1 * (n1 + 1) / 2.0) / (n0 * n1))

