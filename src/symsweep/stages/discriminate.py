"""Stage 3: train the discriminators on a labelled dataset and turn their test scores into a verdict.

Two tests run on the same splits:

* the **trajectory test**: the GRU on whole trajectories (the paper's test, whose accuracy is
  the paper's number) and gradient-boosted trees on per-trajectory summaries, each scored by
  accuracy, AUC and a tail count on the held-out split (:mod:`symsweep.verdicts.two_sample`); the cell
  is decided on all six together (:func:`symsweep.verdicts.rule.cell_verdict`);
* the **initial-state control**: the same two discriminators and statistics on the first
  step alone. The method is only a test of the dynamics when the transform leaves the initial
  distribution unchanged; if the control can tell the starts apart (at the level the
  trajectory test uses, however small the difference: :func:`start_verdict`), the verdict is
  ``confounded``. It runs on all fed fields
  together and on each field alone, Bonferroni-corrected: a shift confined to one field (the
  start position under a translation) is easily lost among many unrelated features.

With ``data.folds`` = K > 1 both tests cross-fit, chained: the trajectories are dealt into K
folds (each label's count balanced per fold), fold k (k >= 1) is scored by models trained on
folds 0..k-1 alone (early stopping on a validation share carved from them), and every
statistic is taken on the (K - 1) N / K scored trajectories, within folds and pooled
(:mod:`symsweep.verdicts.two_sample`). Only a model that never saw a later fold keeps the
pooled laws exact (:func:`symsweep.data.labelled.fold_split` says why).

When the control fires, the sweep re-runs the cell (:mod:`symsweep.sweep.cell`): interventionally
where the env restarts from states (:mod:`symsweep.stages.intervene`), else on matched starts
(:mod:`symsweep.stages.matching`);
:mod:`symsweep.stages.sensitivity` shows, on planted violations, what the test can detect.

The control is cached by the content of what it reads (the first steps, labels and splits,
and the settings), not by the cell: cells whose starts are the same bytes share one result.
That is common: for a fixed element g, the interventional and replay cells both start class 0
from g s0 and class 1 from g s0', and the identity cell's starts are the same in every mode.
"""

from __future__ import annotations

import logging
import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from symsweep.data.cache import cached_json
from symsweep.data.labelled import TEST, TRAIN, VAL, Labelled
from symsweep.schema.fields import Schema
from symsweep.stages.scoring import (
    Discriminated,
    EpochCallback,
    fold_parts,
    gru_scores,
    outcome,
    trees_scores,
)
from symsweep.stages.spec import OBSERVATIONAL, TestSpec, VerdictSpec, with_folds
from symsweep.util.seeding import arrays_hash, derive_seed
from symsweep.verdicts.discriminator import RUNTIME_ONLY, DiscriminatorConfig, History
from symsweep.verdicts.inputs import feature_groups, padded_features
from symsweep.verdicts.rule import (
    ASYMMETRIC,
    CONFOUNDED,
    INCONCLUSIVE,
    SYMMETRIC,
    UNDERPOWERED,
    TestResult,
    cell_verdict,
    equivalence_alpha,
    inside_margin,
)
from symsweep.verdicts.summary_discriminator import TreesConfig
from symsweep.verdicts.two_sample import bonferroni_min

log = logging.getLogger(__name__)

#: Cross-fitted with decisive stopping on, the share of alpha the looks after each scored fold
#: but the last may spend (Bonferroni over those K - 2 looks); the final test keeps the rest.
#: A cell decided on the folds scored so far stops there and skips the remaining trainings.
FOLD_LOOK_SHARE = 0.1

#: How the initial-state control calls the starts apart. 3: the GRU and the trees on the starts,
#: every statistic, by the corrected p alone (:func:`initial_state_control`, :func:`start_verdict`),
#: as the trajectory test calls a cell asymmetric; 2 had the GRU's accuracy alone; 1 also asked
#: that its interval leave the margin. In the control's cache key and in every cell key that
#: runs the control (sweep/systems), so nothing decided by another rule is reused.
CONFOUND_RULE = 3


@dataclass(frozen=True)
class Sensitivity:
    """The planted-violation control of a cell's dataset (``stages/sensitivity``)."""

    required: float  # the rarity that must be detected for "symmetric"
    alpha: float
    tried: dict[float, float]  # rarity -> the planted cell's p-value for asymmetry
    feature: str  # the feature the plant made impossible

    @property
    def detected(self) -> float:
        """The smallest rarity detected (NaN: none was)."""
        hits = [r for r, p in self.tried.items() if p < self.alpha]
        return min(hits) if hits else math.nan

    @property
    def shown(self) -> bool:
        return self.detected <= self.required


@dataclass
class CellResult:
    test: TestResult  # the GRU's: the paper's number
    history: History
    init: TestResult | None
    n_train: int
    n_val: int
    discriminators: tuple[Discriminated, ...] = ()
    rule: VerdictSpec = field(default_factory=VerdictSpec)
    init_field: str = ""  # which start test was most telling ("all" or a field name)
    sensitivity: Sensitivity | None = None  # None: no planted control shown for this cell
    #: the test mode; only an observational cell can be confounded. In the interventional
    #: modes both classes start from g applied to the starts, so a start that differs is the
    #: simulator refusing to take ``g s0`` as given: a property of the dynamics, not a confound
    mode: str = OBSERVATIONAL
    #: cross-fitted: every scored fold's GRU history (``history`` is the last), and how many
    #: folds were scored (at most ``folds`` - 1, fewer when a look decided the cell)
    fold_histories: tuple[History, ...] = ()
    folds: int = 1
    folds_scored: int = 1
    #: the Bonferroni factor of the look the statistics come from (cross-fitted looks, above)
    look_factor: float = 1.0
    #: the share of the level spent at this size of a cell planned at several (``data.max_traj``)
    look_share: float = 1.0
    n_traj: int = 0  # trajectories in the dataset the cell was decided on (train, validation and test)

    @property
    def p_values(self) -> dict[str, float]:
        return {k: v for d in self.discriminators for k, v in d.p_values.items()}

    @property
    def p_asymmetry(self) -> float:
        """Some statistic of some discriminator beat chance (Bonferroni over all of them, and
        over the cross-fitted looks)."""
        return min(1.0, bonferroni_min(list(self.p_values.values())) * self.look_factor / self.look_share)

    @property
    def learned(self) -> bool:
        """The GRU fitted its train split: cross-fitted, in more than half of the folds trained
        (one fold's guard misfiring on noise must not cost a symmetric cell its verdict)."""
        if not self.fold_histories:
            return self.history.learned
        return 2 * sum(h.learned for h in self.fold_histories) > len(self.fold_histories)

    @property
    def p_equivalence(self) -> float:
        """Every discriminator's accuracy lies inside the margin (an intersection-union test:
        the largest of their equivalence p-values, with no correction needed), times the
        share of the level its size may spend."""
        return min(1.0, max(d.p_equivalence for d in self.discriminators) / self.look_share)

    @property
    def verdict(self) -> str:
        return self.verdict_among(1)

    def verdict_among(self, cells: int) -> str:
        """The verdict with both p-values times ``cells``: Bonferroni over a sweep of that many,
        never less strict than the Holm the report applies, so what a job can say before the
        sweep ends (``data.max_traj`` rolls out more until the cell decides at this level)."""
        if self.mode == OBSERVATIONAL and self.init is not None and self.init.verdict == ASYMMETRIC:
            return CONFOUNDED
        sensitive = self.sensitivity is not None and self.sensitivity.shown
        return cell_verdict(min(1.0, cells * self.p_asymmetry), min(1.0, cells * self.p_equivalence), self.learned,
                            sensitive, self.rule.alpha, equivalence_alpha(self.rule.confidence))

    def undecided_among(self, cells: int) -> bool:
        """Whether more trajectories could still decide the cell among ``cells`` (data.max_traj)."""
        return self.verdict_among(cells) in (INCONCLUSIVE, UNDERPOWERED)


def score_cell(x: np.ndarray, lengths: np.ndarray, data: Labelled, spec: TestSpec,
               on_epoch: EpochCallback | None = None) -> CellResult:
    """The trajectory test on features already built: both discriminators, every statistic
    (cross-fitted when ``spec.folds`` > 1)."""
    if spec.folds > 1:
        return crossfit_cell(x, lengths, data, spec, on_epoch)
    labels = data.label[data.split == TEST]
    logits, hist = gru_scores(x, lengths, data, spec.discriminator, derive_seed(spec.seed, "train"), on_epoch)
    found = [outcome("gru", logits, labels, spec.verdict, spec.seed)]
    if spec.trees.enabled:
        scores = trees_scores(x, lengths, data, spec.trees, derive_seed(spec.seed, "trees"))
        found.append(outcome("trees", scores, labels, spec.verdict, spec.seed))
    return CellResult(test=found[0].result, history=hist, init=None, n_train=data.count(TRAIN),
                      n_val=data.count(VAL), discriminators=tuple(found), rule=spec.verdict, n_traj=len(data.label))


def crossfit_cell(x: np.ndarray, lengths: np.ndarray, data: Labelled, spec: TestSpec,
                  on_epoch: EpochCallback | None = None) -> CellResult:
    """:func:`score_cell` cross-fitted, chained, over ``spec.folds`` folds.

    With decisive stopping on, each scored fold but the last ends one look: the statistics of
    every fold scored so far, at level ``FOLD_LOOK_SHARE * alpha / (K - 2)``. A look that
    decides stops the cell there; otherwise the test of all scored folds decides, its p-value
    divided by the share left to it. Every look's law is exact (each fold's labels are uniform
    given all that was scored before it), so the chance that any look fires under the null
    stays at alpha.
    """
    K = spec.folds
    fold, parts = fold_parts(data, K, spec.fold_val, spec.seed)
    n = len(data.label)
    gru, trees, scored, hists = np.zeros(n), np.zeros(n), np.zeros(n, dtype=bool), []
    looks = bool(spec.discriminator.decisive) and K > 2

    def outcomes(mask: np.ndarray) -> tuple[Discriminated, ...]:
        found = [outcome("gru", gru[mask], data.label[mask], spec.verdict, spec.seed, fold[mask])]
        if spec.trees.enabled:
            found.append(outcome("trees", trees[mask], data.label[mask], spec.verdict, spec.seed, fold[mask]))
        return tuple(found)

    def result(found: tuple[Discriminated, ...], factor: float, part: Labelled) -> CellResult:
        return CellResult(test=found[0].result, history=hists[-1], init=None, n_train=part.count(TRAIN),
                          n_val=part.count(VAL), discriminators=found, rule=spec.verdict, fold_histories=tuple(hists),
                          folds=K, folds_scored=len(hists), look_factor=factor, n_traj=n)

    for k, part in parts:
        test = fold == k
        logits, hist = gru_scores(x, lengths, part, spec.discriminator, derive_seed(spec.seed, "train", str(k)),
                                  on_epoch)
        gru[test], scored = logits, scored | test
        hists.append(hist)
        if spec.trees.enabled:
            trees[test] = trees_scores(x, lengths, part, spec.trees, derive_seed(spec.seed, "trees", str(k)))
        if looks and k < K - 1:
            decided = result(outcomes(scored), (K - 2) / FOLD_LOOK_SHARE, part)
            if decided.p_asymmetry < spec.verdict.alpha:
                log.info("cross-fit: fold %d of %d decided the cell (p=%.2g); the rest are not trained",
                         k, K - 1, decided.p_asymmetry)
                return decided
    return result(outcomes(scored), 1.0 / (1.0 - FOLD_LOOK_SHARE) if looks else 1.0, parts[-1][1])


def run_tests(
    data: Labelled,
    schema: Schema,
    spec: TestSpec,
    on_epoch: EpochCallback | None = None,
) -> CellResult:
    """The trajectory test and (if enabled) the initial-state control on one labelled dataset."""
    spec = with_folds(spec, len(data.label))
    x, lengths = padded_features(data.trajs, schema)
    result = score_cell(x, lengths, data, spec, on_epoch)
    result.mode, result.look_share = spec.mode, spec.look_share
    if spec.initial_state:
        result.init, result.init_field = cached_initial_state_control(x, lengths, data, schema, spec)
    return result


def control_key(x: np.ndarray, lengths: np.ndarray, data: Labelled, schema: Schema, spec: TestSpec) -> str:
    """A hash of everything :func:`initial_state_control` reads: the first steps' bytes, which
    trajectories have one, the labels and splits, the fed fields and the settings (less those
    that change only where and how fast it trains)."""
    disc = {k: v for k, v in asdict(spec.discriminator).items() if k not in RUNTIME_ONLY}
    folds = {"folds": spec.folds, "fold_val": spec.fold_val, "crossfit": "chained"} if spec.folds > 1 else {}  # folds=1: keys as before
    return arrays_hash([x[:, :1], np.minimum(lengths, 1), data.label, data.split],
                       {"groups": feature_groups(schema), "discriminator": disc, "verdict": asdict(spec.verdict),
                        "seed": spec.seed, "confound_rule": CONFOUND_RULE,
                        "trees": {k: v for k, v in asdict(spec.trees).items() if k != "num_threads"}, **folds}, length=16)


def cached_initial_state_control(x: np.ndarray, lengths: np.ndarray, data: Labelled, schema: Schema,
                                 spec: TestSpec) -> tuple[TestResult, str]:
    """:func:`initial_state_control`, computed once per content (:func:`control_key`) under
    ``spec.control_cache`` (no cache when that is None). The result is a deterministic function
    of what the key covers, so a hit returns exactly what a new run would."""
    def run() -> tuple[TestResult, str]:
        return initial_state_control(x, lengths, data, schema, spec.discriminator, spec.verdict, spec.seed,
                                     spec.folds, spec.fold_val, spec.trees)

    if spec.control_cache is None:
        return run()
    path = Path(spec.control_cache) / f"{control_key(x, lengths, data, schema, spec)}.json"

    def make() -> dict:
        result, name = run()
        return {"field": name, "result": result.to_dict()}

    return cached_json(path, make, lambda saved: (TestResult(**saved["result"]), str(saved["field"])),
                       "initial-state control")


def initial_state_control(
    x: np.ndarray,
    lengths: np.ndarray,
    data: Labelled,
    schema: Schema,
    disc: DiscriminatorConfig,
    verdict: VerdictSpec,
    seed: int,
    folds: int = 1,
    fold_val: float = 1 / 6,
    trees: TreesConfig | None = None,
) -> tuple[TestResult, str]:
    """The two-sample test on first steps: all fed fields, then each alone; Bonferroni over them.

    Each is tested as the trajectory test is, restricted to the first step: the GRU and (if
    enabled) the trees, each by accuracy, AUC and tail, Bonferroni within the test. The trees
    matter: they see each trajectory's start among its summaries (``first``), so a start
    difference the GRU on one step misses is one the trajectory test still finds, and the cell
    would read asymmetric where it is confounded (the UAV search's translate_x, seed 5).

    Returns the most telling test's GRU accuracy, with its p-value the smallest over every
    test and statistic times their count, and the verdict that implies (:func:`start_verdict`).
    Cross-fitted (``folds`` > 1) on the same folds as the trajectory test.
    """
    trees = TreesConfig() if trees is None else trees
    first, ones = x[:, :1], np.minimum(lengths, 1)
    groups = feature_groups(schema)
    tests = [("all", list(range(x.shape[-1])))] + (groups if len(groups) > 1 else [])
    found = {name: _start_outcomes(first[:, :, idx], ones, data, disc, trees, verdict,
                                   derive_seed(seed, "init-control", name), folds, fold_val, seed)
             for name, idx in tests}
    p_of = {name: bonferroni_min([p for d in ds for p in d.p_values.values()]) for name, ds in found.items()}
    name = min(p_of, key=p_of.get)
    p = min(1.0, p_of[name] * len(tests))
    results = [d.result for ds in found.values() for d in ds]
    return replace(found[name][0].result, p_value=p, verdict=start_verdict(p, results, verdict)), name


def _start_outcomes(first: np.ndarray, ones: np.ndarray, data: Labelled, disc: DiscriminatorConfig,
                    trees: TreesConfig, verdict: VerdictSpec, seed: int, folds: int, fold_val: float,
                    fold_seed: int) -> tuple[Discriminated, ...]:
    """The GRU's and the trees' outcomes on the starts alone, cross-fitted (chained, on the folds
    of ``fold_seed``) when ``folds`` > 1, as the trajectory test is."""
    if folds <= 1:
        labels = data.label[data.split == TEST]
        logits, _ = gru_scores(first, ones, data, disc, seed)
        found = [outcome("gru", logits, labels, verdict, seed)]
        if trees.enabled:
            found.append(outcome("trees", trees_scores(first, ones, data, trees, derive_seed(seed, "trees")), labels,
                                 verdict, seed))
        return tuple(found)
    fold, parts = fold_parts(data, folds, fold_val, fold_seed)
    gru, tree = np.zeros(len(data.label)), np.zeros(len(data.label))
    for k, part in parts:
        gru[fold == k], _ = gru_scores(first, ones, part, disc, derive_seed(seed, "fold", str(k)))
        if trees.enabled:
            tree[fold == k] = trees_scores(first, ones, part, trees, derive_seed(seed, "trees", str(k)))
    scored = fold > 0
    found = [outcome("gru", gru[scored], data.label[scored], verdict, seed, fold[scored])]
    if trees.enabled:
        found.append(outcome("trees", tree[scored], data.label[scored], verdict, seed, fold[scored]))
    return tuple(found)


def start_verdict(p: float, tests: list[TestResult], verdict: VerdictSpec) -> str:
    """The initial-state control's verdict, from its Bonferroni-corrected p and its tests.

    Asymmetric (so the cell is confounded) whenever ``p`` is below alpha, as the trajectory
    test calls a cell asymmetric on its p-values alone. A start difference too small for its
    interval to leave the margin is still one the trajectory test can see, since every
    trajectory begins with its start; confounding asked for more (the interval outside the
    margin, rule 1), and on the UAV search a translation, a symmetry of the physics whose starts
    it shifts a little, read asymmetric so, where it should have been re-run. Symmetric only
    if every test's interval lies inside the margin; else inconclusive."""
    if p < verdict.alpha:
        return ASYMMETRIC
    if all(inside_margin(t.ci_low, t.ci_high, verdict.margin) for t in tests):
        return SYMMETRIC
    return INCONCLUSIVE
