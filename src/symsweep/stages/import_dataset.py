"""Stage 1 for recorded data: validate trajectories logged elsewhere and store them in
symsweep's own layout, so every later stage reads one format whatever the data's origin.

Every file is checked by the same reader as symsweep's own rollouts (missing columns, types,
NaN, empty files), and several files are joined with fresh trajectory ids.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from symsweep.data.cache import cached_output
from symsweep.data.store import read_trajectories, write_trajectories
from symsweep.data.trajectories import Trajectories
from symsweep.stages.spec import DatasetSpec, MinariSpec


def imported_meta(spec: DatasetSpec | MinariSpec) -> dict:
    """What an imported file records of where it came from: the same keys for every dataset
    input, so the stages after it read a Parquet import and a Minari import alike."""
    return {"kind": "imported", "env": spec.env_name, "policy": spec.policy_name, "seed": spec.seed,
            "config_hash": spec.key, "schema": spec.schema.to_dict()}


def import_dataset(spec: DatasetSpec) -> Path:
    """The imported file of ``spec``, made if missing."""
    schema = spec.schema

    def build(tmp: Path) -> None:
        parts = [
            read_trajectories(f, schema.columns, t_column=spec.t_column, traj_id_column=spec.id_column)
            for f in spec.files
        ]
        for f, part in zip(spec.files, parts, strict=True):
            schema.check_values(part.columns, str(f))
        offsets = np.cumsum([0] + [p.n_traj for p in parts[:-1]])
        trajs = Trajectories(
            traj_id=np.concatenate([p.row_traj + o for p, o in zip(parts, offsets, strict=True)]).astype(np.int64),
            t=np.concatenate([p.t for p in parts]),
            columns={c: np.concatenate([p.columns[c] for p in parts]) for c in schema.columns},
            meta=imported_meta(spec) | {"sources": [str(f) for f in spec.files]},
        )
        write_trajectories(tmp, trajs)

    cached_output(spec.path, build, f"dataset ({len(spec.files)} file(s))")
    return spec.path
