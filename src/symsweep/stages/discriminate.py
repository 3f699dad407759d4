"""Stage 3: train the discriminators on a labelled dataset and turn their test scores into a verdict.

Two tests run on the same splits:

* the **trajectory test**: the GRU on whole trajectories (the paper's test, whose accuracy is
  the paper's number) and gradient-boosted trees on per-trajectory summaries, each scored by
  accuracy, AUC and a tail count on the held-out split (:mod:`symsweep.verdicts.two_sample`); the cell
  is decided on all six together (:func:`symsweep.verdicts.rule.cell_verdict`);
* the **initial-state control**: the GRU on the first step alone. The method is only a
  test of the dynamics when the transform leaves the initial distribution unchanged; if the
  control can tell the starts apart, the verdict is ``confounded``. It runs on all fed fields
  together and on each field alone, Bonferroni-corrected: a shift confined to one field (the
  start position under a translation) is easily lost among many unrelated features.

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
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import torch

from symsweep.data.cache import cached_json
from symsweep.data.labelled import TEST, TRAIN, VAL, Labelled
from symsweep.schema.fields import Schema
from symsweep.stages.spec import OBSERVATIONAL, TestSpec, VerdictSpec
from symsweep.util.seeding import arrays_hash, derive_seed, rng_for
from symsweep.verdicts.devices import resolve_device
from symsweep.verdicts.discriminator import (
    RUNTIME_ONLY,
    DiscriminatorConfig,
    History,
    Split,
    Standardiser,
    predict_logits,
    train,
)
from symsweep.verdicts.inputs import feature_groups, gru_inputs, padded_features
from symsweep.verdicts.rule import (
    ASYMMETRIC,
    CONFOUNDED,
    INCONCLUSIVE,
    SYMMETRIC,
    TestResult,
    cell_verdict,
    decide,
    equivalence_alpha,
    inside_margin,
)
from symsweep.verdicts.summary_discriminator import TreesConfig, fit_scores, summarise
from symsweep.verdicts.two_sample import ScoreTests, bonferroni_min, equivalence_p, score_tests

log = logging.getLogger(__name__)

EpochCallback = Callable[[int, float, float, float], None]


@dataclass(frozen=True)
class Discriminated:
    """One discriminator's held-out outcome: accuracy (with its binomial test) and the
    permutation statistics of its scores."""

    name: str  # gru | trees
    result: TestResult
    scores: ScoreTests
    p_equivalence: float  # accuracy shown below 0.5 + margin (two_sample.equivalence_p)

    @property
    def p_values(self) -> dict[str, float]:
        return {f"{self.name}_accuracy": self.result.p_value, f"{self.name}_auc": self.scores.auc_p,
                f"{self.name}_tail": self.scores.tail_p}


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

    @property
    def p_values(self) -> dict[str, float]:
        return {k: v for d in self.discriminators for k, v in d.p_values.items()}

    @property
    def p_asymmetry(self) -> float:
        """Some statistic of some discriminator beat chance (Bonferroni over all of them)."""
        return bonferroni_min(list(self.p_values.values()))

    @property
    def p_equivalence(self) -> float:
        """Every discriminator's accuracy lies inside the margin (an intersection-union test:
        the largest of their equivalence p-values, with no correction needed)."""
        return max(d.p_equivalence for d in self.discriminators)

    @property
    def verdict(self) -> str:
        if self.mode == OBSERVATIONAL and self.init is not None and self.init.verdict == ASYMMETRIC:
            return CONFOUNDED
        sensitive = self.sensitivity is not None and self.sensitivity.shown
        return cell_verdict(self.p_asymmetry, self.p_equivalence, self.history.learned, sensitive,
                            self.rule.alpha, equivalence_alpha(self.rule.confidence))


def _splits(x: np.ndarray, lengths: np.ndarray, data: Labelled,
            device: torch.device | str = "cpu") -> tuple[Split, Split, Split]:
    """Train, validation and test as tensors on ``device``, standardised on the train split's real steps."""
    tr, va, te = (data.split == s for s in (TRAIN, VAL, TEST))
    norm = Standardiser(x[tr], lengths[tr])
    return tuple(Split.from_numpy(norm(x[m]), lengths[m], data.label[m], device) for m in (tr, va, te))


def gru_scores(x: np.ndarray, lengths: np.ndarray, data: Labelled, disc: DiscriminatorConfig, seed: int,
               on_epoch: EpochCallback | None = None) -> tuple[np.ndarray, History]:
    """Train on the train split, stop on validation; the test split's logits.

    The three splits go to ``disc.device`` once. Training never sees the test split: it is
    scored exactly once, by the model training returned, so its statistics stay valid
    whatever the stopping rule looked at.
    """
    x = gru_inputs(x, lengths, disc.drop_static, disc.diffs)
    train_split, val_split, test_split = _splits(x, lengths, data, resolve_device(disc.device))
    model, hist = train(train_split, val_split, disc, seed, on_epoch)
    return predict_logits(model, test_split).cpu().numpy().astype(np.float64), hist


def trees_scores(x: np.ndarray, lengths: np.ndarray, data: Labelled, cfg: TreesConfig, seed: int) -> np.ndarray:
    summary = summarise(x, lengths)
    tr, va, te = (data.split == s for s in (TRAIN, VAL, TEST))
    return fit_scores(summary[tr], data.label[tr], summary[va], data.label[va], summary[te], cfg, seed)


def accuracy_test(scores: np.ndarray, labels: np.ndarray, rule: VerdictSpec) -> TestResult:
    """The paper's statistic: accuracy of the scores thresholded at zero, as a binomial test."""
    correct = int(((scores > 0) == labels.astype(bool)).sum())
    return decide(correct, len(labels), rule.margin, rule.alpha, rule.confidence)


def outcome(name: str, scores: np.ndarray, labels: np.ndarray, rule: VerdictSpec, seed: int) -> Discriminated:
    """What a discriminator's test scores show: accuracy (threshold at zero) and the rest."""
    result = accuracy_test(scores, labels, rule)
    stats = score_tests(scores, labels, rule.tail_fraction, rng_for(seed, "ties", name))
    return Discriminated(name, result, stats, equivalence_p(result.correct, result.n, rule.margin))


def classifier_test(x: np.ndarray, lengths: np.ndarray, data: Labelled, disc: DiscriminatorConfig,
                    verdict: VerdictSpec, seed: int, on_epoch: EpochCallback | None = None) -> tuple[TestResult, History]:
    """The GRU's accuracy test alone (what the initial-state control runs)."""
    logits, hist = gru_scores(x, lengths, data, disc, seed, on_epoch)
    return accuracy_test(logits, data.label[data.split == TEST], verdict), hist


def score_cell(x: np.ndarray, lengths: np.ndarray, data: Labelled, spec: TestSpec,
               on_epoch: EpochCallback | None = None) -> CellResult:
    """The trajectory test on features already built: both discriminators, every statistic."""
    labels = data.label[data.split == TEST]
    logits, hist = gru_scores(x, lengths, data, spec.discriminator, derive_seed(spec.seed, "train"), on_epoch)
    found = [outcome("gru", logits, labels, spec.verdict, spec.seed)]
    if spec.trees.enabled:
        scores = trees_scores(x, lengths, data, spec.trees, derive_seed(spec.seed, "trees"))
        found.append(outcome("trees", scores, labels, spec.verdict, spec.seed))
    return CellResult(test=found[0].result, history=hist, init=None, n_train=data.count(TRAIN),
                      n_val=data.count(VAL), discriminators=tuple(found), rule=spec.verdict)


def run_tests(
    data: Labelled,
    schema: Schema,
    spec: TestSpec,
    on_epoch: EpochCallback | None = None,
) -> CellResult:
    """The trajectory test and (if enabled) the initial-state control on one labelled dataset."""
    x, lengths = padded_features(data.trajs, schema)
    result = score_cell(x, lengths, data, spec, on_epoch)
    result.mode = spec.mode
    if spec.initial_state:
        result.init, result.init_field = cached_initial_state_control(x, lengths, data, schema, spec)
    return result


def control_key(x: np.ndarray, lengths: np.ndarray, data: Labelled, schema: Schema, spec: TestSpec) -> str:
    """A hash of everything :func:`initial_state_control` reads: the first steps' bytes, which
    trajectories have one, the labels and splits, the fed fields and the settings (less those
    that change only where and how fast it trains)."""
    disc = {k: v for k, v in asdict(spec.discriminator).items() if k not in RUNTIME_ONLY}
    return arrays_hash([x[:, :1], np.minimum(lengths, 1), data.label, data.split],
                       {"groups": feature_groups(schema), "discriminator": disc, "verdict": asdict(spec.verdict),
                        "seed": spec.seed}, length=16)


def cached_initial_state_control(x: np.ndarray, lengths: np.ndarray, data: Labelled, schema: Schema,
                                 spec: TestSpec) -> tuple[TestResult, str]:
    """:func:`initial_state_control`, computed once per content (:func:`control_key`) under
    ``spec.control_cache`` (no cache when that is None). The result is a deterministic function
    of what the key covers, so a hit returns exactly what a new run would."""
    def run() -> tuple[TestResult, str]:
        return initial_state_control(x, lengths, data, schema, spec.discriminator, spec.verdict, spec.seed)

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
) -> tuple[TestResult, str]:
    """The two-sample test on first steps: all fed fields, then each alone; Bonferroni over them.

    Returns the most telling test, with its p-value multiplied by the number of tests, and
    the verdict that implies: asymmetric (so the cell is confounded) only if the corrected
    p is below alpha; symmetric only if every test's interval lies inside the margin.
    """
    first, ones = x[:, :1], np.minimum(lengths, 1)
    groups = feature_groups(schema)
    tests = [("all", list(range(x.shape[-1])))] + (groups if len(groups) > 1 else [])
    results = []
    for name, idx in tests:
        res, _ = classifier_test(first[:, :, idx], ones, data, disc, verdict, derive_seed(seed, "init-control", name))
        results.append((name, res))
    name, best = min(results, key=lambda r: r[1].p_value)
    p = min(1.0, best.p_value * len(results))
    margin, alpha = verdict.margin, verdict.alpha
    if p < alpha and not inside_margin(best.ci_low, best.ci_high, margin):
        verdict = ASYMMETRIC
    elif all(inside_margin(r.ci_low, r.ci_high, margin) for _, r in results):
        verdict = SYMMETRIC
    else:
        verdict = INCONCLUSIVE
    return replace(best, p_value=p, verdict=verdict), name
