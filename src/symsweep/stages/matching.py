"""The matched re-run: a confounded cell tested again on starts the two classes share.

When the initial-state control fires and the environment declares the support of its initial
states (``init_support``), the cell is re-run on a *matched* subset: only trajectories whose
start lies in that support, balanced per split. For starts uniform in a disc and a wrapped
translation, transformed starts are uniform over the box, so keeping those inside the disc
leaves both classes uniform in the disc, and the test becomes one of the dynamics again.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from symsweep.data.labelled import SPLIT_NAMES, TEST, TRAIN, VAL, Labelled
from symsweep.schema.fields import Schema
from symsweep.util.errors import DataError, SchemaError
from symsweep.util.seeding import rng_for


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
                f"matched initial states leave {kept} trajectories per class in the {SPLIT_NAMES[s]} "
                f"split: the original and transformed starts barely overlap inside init_support. "
                "Use more trajectories (data.n_traj) or a wider init_support."
            )
    return data.select(keep)
