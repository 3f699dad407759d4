"""Stage 3: train the discriminator on a labelled dataset and turn its test score into a verdict.

Two tests run on the same splits:

* the **trajectory test**: the GRU on whole trajectories, which is the symmetry test;
* the **initial-state control**: the same test on the first step alone. The method is only a
  test of the dynamics when the transform leaves the initial distribution unchanged; if the
  control can tell the starts apart, the verdict is ``confounded``. It runs on all fed fields
  together and on each field alone, Bonferroni-corrected: a shift confined to one field (the
  start position under a translation) is easily lost among many unrelated features.

When the control fires, :mod:`symsweep.stages.matching` gives the cell a matched re-run.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from symsweep.discriminator import (
    DiscriminatorConfig,
    History,
    Split,
    Standardiser,
    count_correct,
    train,
)
from symsweep.discriminator_inputs import feature_groups, padded_features
from symsweep.labelled import TEST, TRAIN, VAL, Labelled
from symsweep.schema import Schema
from symsweep.seeding import derive_seed
from symsweep.spec import TestSpec, VerdictSpec
from symsweep.verdict import (
    ASYMMETRIC,
    CONFOUNDED,
    INCONCLUSIVE,
    SYMMETRIC,
    TestResult,
    decide,
    inside_margin,
)

log = logging.getLogger(__name__)

EpochCallback = Callable[[int, float, float, float], None]


@dataclass
class CellResult:
    test: TestResult
    history: History
    init: TestResult | None
    n_train: int
    n_val: int
    init_field: str = ""  # which start test was most telling ("all" or a field name)

    @property
    def verdict(self) -> str:
        if self.init is not None and self.init.verdict == ASYMMETRIC:
            return CONFOUNDED
        return self.test.verdict


def classifier_test(
    x: np.ndarray,
    lengths: np.ndarray,
    data: Labelled,
    disc: DiscriminatorConfig,
    verdict: VerdictSpec,
    seed: int,
    on_epoch: EpochCallback | None = None,
) -> tuple[TestResult, History]:
    """Train on the train split, early-stop on validation, score the held-out test split."""
    tr, va, te = (data.split == s for s in (TRAIN, VAL, TEST))
    norm = Standardiser(x[tr], lengths[tr])

    def split(mask: np.ndarray) -> Split:
        return Split.from_numpy(norm(x[mask]), lengths[mask], data.label[mask])

    train_split, val_split, test_split = split(tr), split(va), split(te)
    model, hist = train(train_split, val_split, disc, seed, on_epoch)
    correct = count_correct(model, test_split)
    result = decide(correct, len(test_split), verdict.margin, verdict.alpha, verdict.confidence)
    return result, hist


def run_tests(
    data: Labelled,
    schema: Schema,
    spec: TestSpec,
    on_epoch: EpochCallback | None = None,
) -> CellResult:
    """The trajectory test and (if enabled) the initial-state control on one labelled dataset."""
    x, lengths = padded_features(data.trajs, schema)
    test, hist = classifier_test(x, lengths, data, spec.discriminator, spec.verdict,
                                 derive_seed(spec.seed, "train"), on_epoch)
    init, init_field = None, ""
    if spec.initial_state:
        init, init_field = initial_state_control(x, lengths, data, schema, spec.discriminator, spec.verdict, spec.seed)
    return CellResult(
        test=test,
        history=hist,
        init=init,
        n_train=data.count(TRAIN),
        n_val=data.count(VAL),
        init_field=init_field,
    )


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
