"""The planted-violation control: show, on the cell's own data, what the test can detect.

"Symmetric" claims that no difference exists; a discriminator that could not have found one
makes the same claim. So before a cell may be called symmetric, the same pipeline (the same
splits, sizes, discriminators, statistics and level) is run on a dataset whose answer is
known: the source's **identity** labelling, in which a fraction rho of the transformed class
is made impossible. Each planted trajectory makes one excursion: for a quarter of its steps,
at a random place, one feature is moved up by that feature's whole range, so every one of
those steps lies beyond anything an original reaches. The total-variation distance between
the classes is then exactly rho, and accuracy can gain at most rho / 2 from it: only the
tail statistic, or a discriminator that learnt the excursion, finds it.

Rarities are tried smallest first until one is detected (p < alpha for asymmetry, exactly as
a cell is decided); the smallest detected is what the cell's "symmetric" rules out. The
result depends only on the dataset and the test's settings, so it is computed once per
source (and per matched subset size) and cached under ``data/sensitivity/``; the cells of a
sweep that share a source share it.
"""

from __future__ import annotations

import logging
import math
from dataclasses import asdict
from pathlib import Path

import numpy as np

from symsweep.data.cache import cached_json
from symsweep.data.labelled import TEST, TRAIN, VAL, Labelled
from symsweep.schema.fields import Schema
from symsweep.stages.discriminate import Sensitivity, score_cell
from symsweep.stages.spec import SensitivitySpec, TestSpec, with_folds
from symsweep.stages.transform import ensure_labelled, read_labelled
from symsweep.util.seeding import content_hash, rng_for
from symsweep.verdicts.discriminator import RUNTIME_ONLY
from symsweep.verdicts.inputs import feature_names, padded_features

log = logging.getLogger(__name__)

#: The fraction of a planted trajectory's steps that the excursion covers.
EXCURSION = 0.25


def plant(x: np.ndarray, lengths: np.ndarray, data: Labelled, rarity: float, feature: int,
          rng: np.random.Generator) -> np.ndarray:
    """A copy of ``x`` in which ``rarity`` of each split's transformed class makes an
    impossible excursion in ``feature`` (see the module docstring)."""
    out = x.copy()
    mask = np.arange(x.shape[1])[None, :] < lengths[:, None]
    values = x[:, :, feature][mask]
    span = float(values.max() - values.min()) or 1.0
    for s in (TRAIN, VAL, TEST):
        idx = np.flatnonzero((data.split == s) & (data.label == 1))
        chosen = rng.permutation(idx)[: int(round(rarity * len(idx)))]
        for i in chosen:
            steps = max(1, int(math.ceil(EXCURSION * lengths[i])))
            start = int(rng.integers(0, lengths[i] - steps + 1))
            out[i, start : start + steps, feature] += span
    return out


def planted_control(data: Labelled, schema: Schema, test: TestSpec, sens: SensitivitySpec) -> Sensitivity:
    """Run the cell's test on ``data`` (an identity labelling) with violations planted."""
    test = with_folds(test, len(data.label))
    x, lengths = padded_features(data.trajs, schema)
    names = feature_names(schema)
    mask = np.arange(x.shape[1])[None, :] < lengths[:, None]
    varied = [j for j in range(x.shape[-1]) if np.ptp(x[:, :, j][mask]) > 0] or [0]
    feature = int(rng_for(test.seed, "plant", "feature").choice(varied))
    tried: dict[float, float] = {}
    for rarity in sorted(sens.rarities):
        planted = plant(x, lengths, data, rarity, feature, rng_for(test.seed, "plant", str(rarity)))
        result = score_cell(planted, lengths, data, test)
        tried[rarity] = result.p_asymmetry
        log.info("planted control: rarity %.3g in %s, p=%.2g (%s)", rarity, names[feature], result.p_asymmetry,
                 "detected" if result.p_asymmetry < test.verdict.alpha else "missed")
        if result.p_asymmetry < test.verdict.alpha:
            break
    return Sensitivity(required=sens.required, alpha=test.verdict.alpha, tried=tried, feature=names[feature])


def matched_counts(data: Labelled) -> dict[str, int]:
    """How many trajectories each (split, label) holds: what a subsample must reproduce."""
    return {f"{s}/{y}": int(((data.split == s) & (data.label == y)).sum()) for s in (TRAIN, VAL, TEST) for y in (0, 1)}


def subsample(data: Labelled, counts: dict[str, int], rng: np.random.Generator) -> Labelled:
    """``data`` cut down to ``counts`` per (split, label), so a matched cell's control has the
    matched cell's sizes (its power depends on them)."""
    keep = np.zeros(data.trajs.n_traj, dtype=bool)
    for s in (TRAIN, VAL, TEST):
        for y in (0, 1):
            idx = np.flatnonzero((data.split == s) & (data.label == y))
            keep[rng.permutation(idx)[: counts[f"{s}/{y}"]]] = True
    return data.select(keep)


def sensitivity_key(sens: SensitivitySpec, test: TestSpec, counts: dict[str, int] | None) -> str:
    assert sens.labels is not None
    disc = {k: v for k, v in asdict(test.discriminator).items() if k not in RUNTIME_ONLY}
    trees = {k: v for k, v in asdict(test.trees).items() if k != "num_threads"}
    return content_hash({"labels": sens.labels.key, "discriminator": disc, "trees": trees,
                         "verdict": asdict(test.verdict), "seed": test.seed, "rarities": sorted(sens.rarities),
                         "excursion": EXCURSION, "counts": counts}
                        # folds=1 keeps the keys of single-split controls as they were
                        | ({"folds": test.folds, "crossfit": "chained"} if test.folds != 1 else {}))


def ensure_sensitivity(sens: SensitivitySpec, test: TestSpec, rollout_file: Path, rollout_key: str,
                       like: Labelled | None = None) -> Sensitivity | None:
    """The planted control for a cell's source, computed once and cached (None if disabled).

    ``like`` is a matched cell's data: the control is then run at its sizes."""
    if not sens.enabled or sens.labels is None:
        return None
    counts = matched_counts(like) if like is not None else None
    path = sens.directory / f"{sensitivity_key(sens, test, counts)}.json"

    def make() -> dict:
        labelled = ensure_labelled(sens.labels, rollout_file, rollout_key)
        data = read_labelled(labelled, sens.labels.schema)
        if counts is not None:
            data = subsample(data, counts, rng_for(test.seed, "plant", "subsample"))
        found = planted_control(data, sens.labels.schema, test, sens)
        return {"feature": found.feature, "tried": {str(r): p for r, p in found.tried.items()}}

    def read(saved: dict) -> Sensitivity:
        return Sensitivity(required=sens.required, alpha=test.verdict.alpha,
                           tried={float(r): float(p) for r, p in saved["tried"].items()}, feature=str(saved["feature"]))

    return cached_json(path, make, read, "planted-violation control")
