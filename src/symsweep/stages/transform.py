"""Stage 2: turn a rollout into a labelled dataset for one transform.

Each source trajectory is used exactly once: it is either kept (label 0) or transformed
(label 1), never both, so the discriminator cannot win by spotting a trajectory and its own
image. Trajectories are split into train, validation and test before labelling, and each
split is labelled half and half, so chance is exactly 50% everywhere.

The split depends only on the seed, so every cell of a sweep trains and tests on the same
trajectories. Which half is transformed is drawn afresh for each transform: with one shared
labelling, the chance fluctuations of symmetric cells would all be the same fluctuation, and a
whole table could sit a few points off 50% together. Only the fed columns are stored, so a
labelled file is never larger than the rollout it came from.

This is the observational test. The interventional modes (``test=interventional|replay``)
make their labelled files here too, with the same splits and labels, but class 1 is simulated
anew from transformed starts (:mod:`symsweep.stages.intervene`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from symsweep.data.cache import cached_output
from symsweep.data.labelled import Labelled, split_and_label
from symsweep.data.store import read_metadata, read_trajectories, write_trajectories
from symsweep.data.trajectories import Trajectories
from symsweep.schema.fields import Schema
from symsweep.schema.transforms import Transform
from symsweep.stages.intervene import intervene
from symsweep.stages.spec import OBSERVATIONAL, LabelSpec
from symsweep.util.errors import DataError
from symsweep.util.seeding import content_hash, rng_for


def label_and_transform(
    trajs: Trajectories, schema: Schema, transform: Transform, seed: int, fractions: dict[str, float]
) -> Labelled:
    """Split, label, and apply ``transform`` to the label-1 trajectories (fed columns only)."""
    if trajs.n_traj < 6:
        raise DataError(f"only {trajs.n_traj} trajectories; a two-sample test needs at least 6 (2 per split)")
    split, label = split_and_label(trajs.n_traj, fractions, seed, transform.spec)
    keep = schema.fed_columns
    anchor_cols = schema.anchor_columns
    cols = {c: trajs.columns[c].astype(np.float32, copy=True) for c in dict.fromkeys(keep + anchor_cols)}
    chosen = label == 1
    if not transform.is_identity and chosen.any():
        sub = Trajectories(trajs.traj_id, trajs.t, cols).select(chosen)
        anchor0 = sub.initial(anchor_cols) if anchor_cols else None
        R, b = transform.sample(sub.n_traj, rng_for(seed, "transform", transform.spec), anchor0)
        moved = transform.apply(sub.columns, R, b, sub.row_traj, schema.acted_fields)
        rows = chosen[trajs.row_traj]
        for c in keep:
            cols[c][rows] = moved[c]
    out = Trajectories(trajs.traj_id, trajs.t, {c: cols[c] for c in keep}, meta=dict(trajs.meta))
    return Labelled(out, label, split)


def labelled_key(rollout_key: str, schema: Schema, transform: Transform, seed: int, fractions: dict,
                 mode: str = OBSERVATIONAL) -> str:
    content = {"rollout": rollout_key, "schema": schema.to_dict(), "transform": transform.spec, "seed": seed,
               "splits": fractions}
    if mode != OBSERVATIONAL:  # the observational key is what it always was: cached files stay valid
        content["test"] = mode
    return content_hash(content)


def ensure_labelled(spec: LabelSpec, rollout_file: Path, rollout_key: str) -> Path:
    """The labelled file of ``spec``, made from ``rollout_file`` if missing."""
    schema = spec.schema

    def build(tmp: Path) -> None:
        starts: dict[str, float] = {}
        if spec.intervention is None:
            trajs = read_trajectories(rollout_file, columns=schema.columns)
            schema.check_values(trajs.columns, str(rollout_file))
            data = label_and_transform(trajs, schema, spec.transform, spec.seed, spec.splits)
        else:
            meta = read_metadata(rollout_file)  # every state and action column, to start from
            columns = list(meta.get("state_columns", [])) + list(meta.get("action_columns", []))
            if not columns:
                raise DataError(f"{rollout_file}: no state_columns in its metadata, so it cannot be re-simulated; "
                                "delete it to roll it out again")
            trajs = read_trajectories(rollout_file, columns=list(dict.fromkeys(columns + schema.columns)))
            schema.check_values(trajs.columns, str(rollout_file))
            data, report = intervene(trajs, schema, spec.transform, spec.seed, spec.splits, spec.intervention)
            starts = report.metrics()
        data.trajs.meta.update(
            {
                "test": spec.intervention.mode if spec.intervention else OBSERVATIONAL,
                "starts": starts,
                "kind": "labelled",
                "transform": spec.transform.spec,
                "source": str(rollout_file),
                "source_hash": rollout_key,
                "config_hash": spec.key,
                "schema": schema.to_dict(),
            }
        )
        rows = data.trajs.row_traj
        write_trajectories(tmp, data.trajs, extra={"label": data.label[rows], "split": data.split[rows]})

    cached_output(spec.path, build, "labelled dataset")
    return spec.path


def read_labelled(path: Path, schema: Schema) -> Labelled:
    trajs = read_trajectories(path, columns=schema.fed_columns, extra=("label", "split"))
    first = trajs.offsets[:-1]
    label = trajs.columns.pop("label")
    split = trajs.columns.pop("split")
    for name, arr in (("label", label), ("split", split)):
        if np.any(arr != arr[first][trajs.row_traj]):
            raise DataError(f"{path}: column {name!r} changes within a trajectory; it must be constant per traj_id")
    return Labelled(trajs, label[first].astype(np.int8), split[first].astype(np.int8))
