"""Stage 3: train the discriminator on a labelled dataset and turn its test score into a verdict.

Two tests run on the same splits:

* the **trajectory test**: the GRU on whole trajectories, which is the symmetry test;
* the **initial-state control**: the same test on the first step alone. The method is only a
  test of the dynamics when the transform leaves the initial distribution unchanged; if the
  control can tell the starts apart, the verdict is ``confounded``. It runs on all fed fields
  together and on each field alone, Bonferroni-corrected: a shift confined to one field (the
  start position under a translation) is easily lost among many unrelated features.

When the control fires and the environment declares the support of its initial states
(``init_support``), the cell is re-run on a *matched* subset: only trajectories whose start
lies in that support, balanced per split. For starts uniform in a disc and a wrapped
translation, transformed starts are uniform over the box, so keeping those inside the disc
leaves both classes uniform in the disc, and the test becomes one of the dynamics again.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from symsweep.discriminator import (
    DiscriminatorConfig,
    History,
    Split,
    Standardiser,
    count_correct,
    train,
)
from symsweep.errors import DataError, SchemaError
from symsweep.features import feature_groups, padded_features
from symsweep.schema import Schema
from symsweep.seeding import derive_seed, rng_for
from symsweep.stages.transform import TEST, TRAIN, VAL, Labelled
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


def disc_config(cfg: DictConfig) -> DiscriminatorConfig:
    return DiscriminatorConfig(**OmegaConf.to_container(cfg, resolve=True))


def classifier_test(
    x: np.ndarray,
    lengths: np.ndarray,
    data: Labelled,
    disc: DiscriminatorConfig,
    verdict_cfg: DictConfig,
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
    result = decide(
        correct,
        len(test_split),
        margin=float(verdict_cfg.margin),
        alpha=float(verdict_cfg.alpha),
        confidence=float(verdict_cfg.confidence),
    )
    return result, hist


def run_tests(
    data: Labelled,
    schema: Schema,
    cfg: DictConfig,
    seed: int,
    on_epoch: EpochCallback | None = None,
) -> CellResult:
    """The trajectory test and (if enabled) the initial-state control on one labelled dataset."""
    x, lengths = padded_features(data.trajs, schema)
    disc = disc_config(cfg.discriminator)
    test, hist = classifier_test(x, lengths, data, disc, cfg.verdict, derive_seed(seed, "train"), on_epoch)
    init, init_field = None, ""
    if cfg.control.initial_state:
        init, init_field = initial_state_control(x, lengths, data, schema, disc, cfg.verdict, seed)
    return CellResult(
        test=test,
        history=hist,
        init=init,
        n_train=int((data.split == TRAIN).sum()),
        n_val=int((data.split == VAL).sum()),
        init_field=init_field,
    )


def initial_state_control(
    x: np.ndarray,
    lengths: np.ndarray,
    data: Labelled,
    schema: Schema,
    disc: DiscriminatorConfig,
    verdict_cfg: DictConfig,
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
        res, _ = classifier_test(first[:, :, idx], ones, data, disc, verdict_cfg, derive_seed(seed, "init-control", name))
        results.append((name, res))
    name, best = min(results, key=lambda r: r[1].p_value)
    p = min(1.0, best.p_value * len(results))
    margin, alpha = float(verdict_cfg.margin), float(verdict_cfg.alpha)
    if p < alpha and not inside_margin(best.ci_low, best.ci_high, margin):
        verdict = ASYMMETRIC
    elif all(inside_margin(r.ci_low, r.ci_high, margin) for _, r in results):
        verdict = SYMMETRIC
    else:
        verdict = INCONCLUSIVE
    return replace(best, p_value=p, verdict=verdict), name


def in_support(data: Labelled, schema: Schema, support: Sequence[Any]) -> np.ndarray:
    """Per trajectory: does its start satisfy every ``init_support`` condition?

    A condition is ``{field, disc: r}`` (radius about the origin in the ``axes`` plane, by
    default the first two axes) or ``{field, box: {axis: [low, high]}}``.
    """
    return _support(data, schema, support)[0]


def _support(data: Labelled, schema: Schema, support: Sequence[Any]) -> tuple[np.ndarray, np.ndarray]:
    """``in_support``'s mask, and the start coordinates the conditions constrain: (n_traj, d)."""
    keep = np.ones(data.trajs.n_traj, dtype=bool)
    coords: list[np.ndarray] = []
    for i, cond in enumerate(support):
        where = f"env.init_support[{i}]"
        if "field" not in cond:
            raise SchemaError(f"{where} needs a 'field' (a point field) and a 'disc' radius or a 'box'")
        f = schema.field(cond["field"])
        start = data.trajs.initial(list(f.columns))
        if "disc" in cond:
            axes = [schema.frame.axis_index(a) for a in cond.get("axes", schema.frame.axes[:2])]
            keep &= np.linalg.norm(start[:, axes], axis=1) <= float(cond["disc"])
            coords += [start[:, j] for j in axes]
        elif "box" in cond:
            for axis, (lo, hi) in cond["box"].items():
                j = schema.frame.axis_index(axis)
                keep &= (start[:, j] >= lo) & (start[:, j] <= hi)
                coords.append(start[:, j])
        else:
            raise SchemaError(f"{where} needs a 'disc' radius or a 'box' of per-axis [low, high]")
    return keep, np.stack(coords, axis=1) if coords else np.zeros((data.trajs.n_traj, 0))


def matched_subset(data: Labelled, schema: Schema, support: Sequence[Any], seed: int,
                   per_cell: int = 20) -> Labelled:
    """Trajectories starting inside the declared support, with the two classes' starts matched.

    Keeping the starts that lie inside the support is not enough. A translation along x spreads
    a disc's starts uniformly in x but leaves their y marginal shaped by the disc, so inside the
    disc the translated starts crowd toward y = 0 while the originals do not. So within each
    split this is coarsened exact matching: a grid over the coordinates the support constrains,
    and in every grid cell the two classes keep equally many trajectories (the surplus dropped
    at random). The start distributions then agree up to the grid's resolution, which is as
    fine as about ``per_cell`` trajectories per class and cell allow.
    """
    keep, coords = _support(data, schema, support)
    rng = rng_for(seed, "matched")
    d = coords.shape[1]
    for s in (TRAIN, VAL, TEST):
        in_split = keep & (data.split == s)
        counts = [int(np.sum(in_split & (data.label == lab))) for lab in (0, 1)]
        cells = np.zeros(data.trajs.n_traj, dtype=np.int64)
        if d and min(counts) > 0:
            bins = max(1, int((min(counts) / per_cell) ** (1.0 / d)))
            lo, hi = coords[in_split].min(axis=0), coords[in_split].max(axis=0)
            width = np.where(hi > lo, hi - lo, 1.0)
            idx = np.clip(((coords - lo) / width * bins).astype(np.int64), 0, bins - 1)
            cells = np.ravel_multi_index(idx.T, (bins,) * d)
        kept = 0
        for cell in np.unique(cells[in_split]):
            group = [np.flatnonzero(in_split & (cells == cell) & (data.label == lab)) for lab in (0, 1)]
            n = min(len(group[0]), len(group[1]))
            kept += n
            for g in group:
                if len(g) > n:
                    keep[rng.choice(g, size=len(g) - n, replace=False)] = False
        if kept < 2:
            raise DataError(
                f"matched initial states leave {kept} trajectories per class in the {('train', 'validation', 'test')[s]} "
                f"split: the original and transformed starts barely overlap inside init_support. "
                "Use more trajectories (data.n_traj) or a wider init_support."
            )
    return data.select(keep)
