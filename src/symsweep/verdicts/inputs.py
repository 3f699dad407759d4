"""What the discriminator sees: the schema's fed fields, with raw angles as (cos, sin).

A raw angle jumps by 2*pi where it wraps, which a network would read as a huge, meaningless
change; its (cos, sin) pair is continuous and carries the same information. Everything else
is fed as stored. Columns the schema does not list never get here.
"""

from __future__ import annotations

import numpy as np

from symsweep.data.trajectories import Trajectories
from symsweep.schema.fields import ANGLE_KINDS, Schema


def feature_names(schema: Schema) -> list[str]:
    names = []
    for f in schema.fed_fields:
        if f.kind in ANGLE_KINDS and f.encoding == "scalar":
            names += [f"cos({f.columns[0]})", f"sin({f.columns[0]})"]
        else:
            names += list(f.columns)
    return names


def feature_groups(schema: Schema) -> list[tuple[str, list[int]]]:
    """Each fed field's feature indices, in :func:`feature_names` order."""
    groups, start = [], 0
    for f in schema.fed_fields:
        width = 2 if f.kind in ANGLE_KINDS and f.encoding == "scalar" else len(f.columns)
        groups.append((f.name, list(range(start, start + width))))
        start += width
    return groups


def feature_columns(trajs: Trajectories, schema: Schema) -> dict[str, np.ndarray]:
    cols = {}
    for f in schema.fed_fields:
        if f.kind in ANGLE_KINDS and f.encoding == "scalar":
            theta = trajs.columns[f.columns[0]]
            cols[f"cos({f.columns[0]})"] = np.cos(theta)
            cols[f"sin({f.columns[0]})"] = np.sin(theta)
        else:
            for c in f.columns:
                cols[c] = trajs.columns[c]
    return cols


def padded_features(trajs: Trajectories, schema: Schema) -> tuple[np.ndarray, np.ndarray]:
    """(n_traj, T_max, n_features) float32 and the per-trajectory lengths."""
    feats = Trajectories(traj_id=trajs.traj_id, t=trajs.t, columns=feature_columns(trajs, schema))
    return feats.padded(feature_names(schema))


def with_diffs(x: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """``x`` (n, T, F) with its per-step differences appended: (n, T, 2F).

    The new features at step t are x[t] - x[t-1], 0 at t = 0 and on padding (t >= length).
    """
    d = np.zeros_like(x)
    d[:, 1:] = x[:, 1:] - x[:, :-1]
    d[np.arange(x.shape[1])[None, :] >= lengths[:, None]] = 0.0
    return np.concatenate([x, d], axis=-1)


def static_features(x: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """(F,) bool: the features that never change within any trajectory (a per-episode constant
    such as the pusher's ball radius or target, which names a trajectory without any dynamics)."""
    mask = (np.arange(x.shape[1])[None, :] < lengths[:, None])[..., None]
    hi = np.where(mask, x, -np.inf).max(axis=1)
    lo = np.where(mask, x, np.inf).min(axis=1)
    return np.all(hi - lo <= 0.0, axis=0)


def gru_inputs(x: np.ndarray, lengths: np.ndarray, drop_static: bool = False, diffs: bool = False) -> np.ndarray:
    """The fed features as the discriminator's options ask: static ones dropped, differences appended."""
    if drop_static:
        x = x[..., ~static_features(x, lengths)]
    return with_diffs(x, lengths) if diffs else x
