"""The second discriminator: gradient-boosted trees on per-trajectory summaries.

The GRU must learn, from a few thousand trajectories, that "the ball was once beyond the
wall" matters; a tree on the trajectory's largest ``ball_x`` needs one split for it. Many
symmetry breaks are of that kind (an extremum, a start value, a mean drift), and on them the
trees win outright where the GRU can sit at chance (issue 12: pusher rotate 73% against 50%).
The GRU keeps what trees cannot see (order and timing), so a cell is decided on both.

Each fed feature (angles already as cos, sin) is summarised by its min, max, mean, std and
first value over the trajectory's real steps, plus the trajectory's length: all are defined
for any length, so variable-length episodes need no padding. The trees fit on the train split
and stop on the validation split, exactly the splits the GRU uses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

SUMMARIES = ("min", "max", "mean", "std", "first")


@dataclass(frozen=True)
class TreesConfig:
    """scikit-learn's HistGradientBoostingClassifier settings (see ``conf/config.yaml: trees``)."""

    enabled: bool = True
    max_iter: int = 300
    learning_rate: float = 0.1
    max_leaf_nodes: int = 15
    min_samples_leaf: int = 5
    l2_regularization: float = 0.0
    n_iter_no_change: int = 20
    num_threads: int = 1


def summary_names(feature_names: list[str]) -> list[str]:
    return [f"{s}({f})" for f in feature_names for s in SUMMARIES] + ["length"]


def summarise(x: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """(n, T, F) padded features -> (n, 5F + 1) summaries over each trajectory's real steps."""
    n, T, F = x.shape
    mask = (np.arange(T)[None, :] < lengths[:, None])[:, :, None]
    count = np.maximum(lengths, 1)[:, None].astype(np.float64)
    xd = x.astype(np.float64)
    mean = np.where(mask, xd, 0.0).sum(axis=1) / count
    var = np.where(mask, (xd - mean[:, None, :]) ** 2, 0.0).sum(axis=1) / count
    lo = np.where(mask, xd, np.inf).min(axis=1)
    hi = np.where(mask, xd, -np.inf).max(axis=1)
    first = xd[:, 0, :]
    stacked = np.stack([lo, hi, mean, np.sqrt(var), first], axis=-1).reshape(n, F * len(SUMMARIES))
    out = np.concatenate([stacked, lengths[:, None].astype(np.float64)], axis=1)
    return np.where(np.isfinite(out), out, 0.0).astype(np.float32)


def fit_scores(train_x: np.ndarray, train_y: np.ndarray, val_x: np.ndarray, val_y: np.ndarray,
               test_x: np.ndarray, cfg: TreesConfig, seed: int) -> np.ndarray:
    """Fit on train, stop early on validation, and return the test split's decision scores
    (log-odds: positive means "transformed")."""
    # Lazy: sklearn.ensemble takes ~1-3 s to import, which every CLI start would pay.
    from sklearn.ensemble import HistGradientBoostingClassifier

    model = HistGradientBoostingClassifier(
        max_iter=cfg.max_iter,
        learning_rate=cfg.learning_rate,
        max_leaf_nodes=cfg.max_leaf_nodes,
        min_samples_leaf=cfg.min_samples_leaf,
        l2_regularization=cfg.l2_regularization,
        early_stopping=True,
        n_iter_no_change=cfg.n_iter_no_change,
        random_state=seed % (2**32),
    )
    # The validation split is passed in (X_val), not carved from train: the trees fit and stop
    # on exactly the data the GRU fits and stops on, and the test split stays untouched.
    with threadpool_limits(limits=max(1, int(cfg.num_threads))):
        model.fit(train_x, train_y, X_val=val_x, y_val=val_y)
        return model.decision_function(test_x)
