"""Stage 1 for a Minari dataset: its episodes, read through Minari's API, as symsweep's trajectories.

**How the rows line up.** A Minari episode of T steps holds T + 1 observations (the first
one, after ``reset``, through the one after the last action) and T actions. symsweep's own
rollouts record, at each step t, the observation the policy saw and the action it took, and
no row for the final observation (:func:`symsweep.stages.simulate.run_batch`). So row t of a
trajectory is ``observations[t]`` with ``actions[t]``, for t = 0 .. T-1, and the final
observation is dropped: the imported trajectory has T rows, exactly as a symsweep rollout of
the same episode would. The time column counts steps (0, 1, 2, ...), as ``env=parquet`` does
with ``env.t_column=null``. An episode with no steps has no rows, and is left out.

Every observation column is kept (a Dict observation flattened by key,
:mod:`symsweep.envs.spaces`), not just the schema's, together with every action column, so
that ``test=interventional|replay`` can start the recovered env from any recorded state.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from symsweep.data.cache import cached_output
from symsweep.data.minari_store import open_dataset, spaces
from symsweep.data.store import write_trajectories
from symsweep.data.trajectories import Trajectories
from symsweep.stages.import_dataset import imported_meta
from symsweep.stages.spec import MinariSpec
from symsweep.util.errors import DataError
from symsweep.util.progress import progress_bar

log = logging.getLogger(__name__)


def read_minari(dataset_id: str) -> Trajectories:
    """Every episode of the dataset, aligned as the module docstring says."""
    dataset = open_dataset(dataset_id)
    obs_layout, act_layout = spaces(dataset_id, dataset)
    names = obs_layout.columns("obs") + act_layout.columns("action")
    blocks: list[np.ndarray] = []
    empty = 0
    with progress_bar() as bar:
        task = bar.add_task(f"read {dataset_id}", total=dataset.total_episodes)
        for episode in dataset.iterate_episodes():
            T = len(episode)  # its steps: one reward each
            bar.advance(task)
            if T == 0:
                empty += 1
                continue
            if _rows(episode.observations) != T + 1 or _rows(episode.actions) != T:
                raise DataError(f"Minari dataset {dataset_id!r}, episode {episode.id}: {_rows(episode.observations)} "
                                f"observations and {_rows(episode.actions)} actions for {T} steps; an episode holds "
                                "T + 1 observations and T actions")
            obs = obs_layout.flatten(episode.observations, T + 1)
            block = np.concatenate([obs[:T], act_layout.flatten(episode.actions, T)], axis=1)
            if not np.isfinite(block).all():
                bad = names[int(np.flatnonzero(~np.isfinite(block).all(axis=0))[0])]
                raise DataError(f"Minari dataset {dataset_id!r}, episode {episode.id}: column {bad} has NaN or Inf "
                                "values; drop or repair that episode")
            blocks.append(block)
    if empty:
        log.warning("Minari dataset %s: %d episode(s) with no steps left out", dataset_id, empty)
    if not blocks:
        raise DataError(f"env.dataset_id {dataset_id!r} has no episodes with steps; add episodes to it, "
                        "or pick another dataset")
    lengths = np.array([len(b) for b in blocks], dtype=np.int64)
    rows = np.concatenate(blocks).astype(np.float32)
    offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    return Trajectories(
        traj_id=np.repeat(np.arange(len(blocks), dtype=np.int64), lengths),
        t=(np.arange(int(lengths.sum())) - np.repeat(offsets, lengths)).astype(np.float32),
        columns={c: np.ascontiguousarray(rows[:, j]) for j, c in enumerate(names)},
        meta={"state_columns": list(obs_layout.columns("obs")), "action_columns": list(act_layout.columns("action")),
              "minari_id": dataset_id, "obs_labels": obs_layout.labels()},
    )


def _rows(value: object) -> int:
    """How many rows a Box array or a Dict of them holds."""
    while isinstance(value, dict):
        value = next(iter(value.values()))
    return len(value)


def import_minari(spec: MinariSpec) -> Path:
    """The imported file of ``spec``, made if missing."""
    schema = spec.schema

    def build(tmp: Path) -> None:
        trajs = read_minari(spec.dataset_id)  # its columns were checked against the schema by the edge
        schema.check_values(trajs.columns, f"Minari dataset {spec.dataset_id!r}")
        trajs.meta.update(imported_meta(spec))
        write_trajectories(tmp, trajs)

    cached_output(spec.path, build, f"Minari dataset {spec.dataset_id}")
    return spec.path
