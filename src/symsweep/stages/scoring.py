"""How one discriminator's held-out scores are made and read: the pieces both tests share.

The trajectory test (:mod:`symsweep.stages.discriminate`), its initial-state control and the
planted control all train the same two discriminators on some split of a labelled dataset
and read the same statistics off the held-out scores; cross-fitting (``data.folds``) repeats
that once per fold. Keeping these pieces here leaves the stage module to say what is tested.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from symsweep.data.labelled import TEST, TRAIN, VAL, Labelled, assign_folds, fold_split
from symsweep.stages.spec import VerdictSpec
from symsweep.util.seeding import rng_for
from symsweep.verdicts.devices import resolve_device
from symsweep.verdicts.discriminator import (
    DiscriminatorConfig,
    History,
    Split,
    Standardiser,
    predict_logits,
    train,
)
from symsweep.verdicts.inputs import gru_inputs
from symsweep.verdicts.rule import (
    ASYMMETRIC,
    INCONCLUSIVE,
    SYMMETRIC,
    TestResult,
    decide,
    inside_margin,
    wilson_interval,
)
from symsweep.verdicts.summary_discriminator import TreesConfig, fit_scores, summarise
from symsweep.verdicts.two_sample import ScoreTests, equivalence_p, pooled_accuracy_p, score_tests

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


def pooled_accuracy_test(scores: np.ndarray, labels: np.ndarray, folds: np.ndarray, rule: VerdictSpec) -> TestResult:
    """Accuracy of cross-fitted scores, its p-value from the folds' exact conditional laws
    (:func:`symsweep.verdicts.two_sample.pooled_accuracy_p`); otherwise as :func:`accuracy_test`."""
    if len(np.unique(folds)) < 2:
        return accuracy_test(scores, labels, rule)
    n = len(labels)
    correct = int(((scores > 0) == labels.astype(bool)).sum())
    lo, hi = wilson_interval(correct, n, rule.confidence)
    p = pooled_accuracy_p(scores, labels, folds)
    verdict = SYMMETRIC if inside_margin(lo, hi, rule.margin) else ASYMMETRIC if p < rule.alpha else INCONCLUSIVE
    return TestResult(n=n, correct=correct, accuracy=correct / n if n else math.nan, ci_low=lo, ci_high=hi,
                      p_value=p, verdict=verdict)


def outcome(name: str, scores: np.ndarray, labels: np.ndarray, rule: VerdictSpec, seed: int,
            folds: np.ndarray | None = None) -> Discriminated:
    """What a discriminator's test scores show: accuracy (threshold at zero) and the rest;
    ``folds`` names each score's fold when the scores are cross-fitted."""
    if folds is None:
        result = accuracy_test(scores, labels, rule)
    else:
        result = pooled_accuracy_test(scores, labels, folds, rule)
    stats = score_tests(scores, labels, rule.tail_fraction, rng_for(seed, "ties", name), folds)
    return Discriminated(name, result, stats, equivalence_p(result.correct, result.n, rule.margin))


def fold_parts(data: Labelled, folds: int, fold_val: float, seed: int) -> tuple[np.ndarray, list[tuple[int, Labelled]]]:
    """Each trajectory's fold, and for each scored fold k = 1..K-1 the labelled data split to
    score it: fold k as the test split, folds 0..k-1 as train and validation, the rest unused
    (:func:`symsweep.data.labelled.fold_split`). Fold 0 only trains. The folds depend only on
    the seed and the labels, so the trajectory test, its controls and every cell agree on them."""
    fold = assign_folds(data.label, folds, rng_for(seed, "folds"))
    parts = [(k, Labelled(data.trajs, data.label, fold_split(fold, data.label, k, fold_val,
                                                            rng_for(seed, "folds", str(k)))))
             for k in range(1, folds)]
    return fold, parts
