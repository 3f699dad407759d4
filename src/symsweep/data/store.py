"""The Parquet trajectory format: written atomically, read back with validation.

Layout (one file per environment, policy and dataset seed)::

    traj_id  int64    which trajectory the row belongs to; a trajectory's rows are contiguous
    t        float32  time in seconds, strictly increasing within a trajectory
    <col>    float32  one column per state (and action) variable, named as in the schema
    label    int8     labelled datasets only: 0 original, 1 transformed
    split    int8     labelled datasets only: 0 train, 1 validation, 2 test

Trajectories may have different lengths. Columns are compressed with zstd. The file's
key-value metadata holds a JSON document under ``symsweep``: environment, policy, seed,
number of trajectories, the field schema, and the content hash of the configuration that
generated it, so a file can always say where it came from.

Every write goes to a temporary file in the same directory and is renamed into place, so a
reader never sees a half-written file, however the writer died.
"""

from __future__ import annotations

import contextlib
import glob
import json
import os
import re
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from symsweep.data.trajectories import Trajectories
from symsweep.util.errors import DataError

META_KEY = b"symsweep"
RESERVED = ("traj_id", "t", "label", "split")
INT8_COLUMNS = ("label", "split")


def write_trajectories(path: Path, trajs: Trajectories, extra: dict[str, np.ndarray] | None = None) -> Path:
    """Write ``trajs`` (plus int8 per-row ``extra`` columns) to ``path`` atomically."""
    path = Path(path)
    arrays: dict[str, pa.Array] = {
        "traj_id": pa.array(trajs.traj_id.astype(np.int64)),
        "t": pa.array(trajs.t.astype(np.float32)),
    }
    for name, col in (extra or {}).items():
        arrays[name] = pa.array(np.asarray(col, dtype=np.int8))
    for name, col in trajs.columns.items():
        arrays[name] = pa.array(np.asarray(col, dtype=np.float32))
    table = pa.table(arrays)
    meta = dict(trajs.meta)
    meta["n_traj"] = trajs.n_traj
    table = table.replace_schema_metadata({META_KEY: json.dumps(meta, sort_keys=True).encode()})
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd")
    return path


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """Yield a temporary sibling of ``path``; rename it over ``path`` only if the block succeeds.

    A ``path`` that is already this process's temporary (a writer such as
    :func:`write_trajectories` called on the temporary :func:`symsweep.data.cache.cached_output`
    handed to a build) is yielded as it is: the outer block renames it, so each output has one
    temporary, whose name the orphan sweep knows.
    """
    path = Path(path)
    if _is_own_temporary(path):
        yield path
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_orphans(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def _is_own_temporary(path: Path) -> bool:
    return path.name.startswith(".") and path.name.endswith(f".{os.getpid()}.tmp")


def remove_orphans(path: Path) -> None:
    """Delete temporaries of ``path`` left by writers that died (kill -9 runs no cleanup).

    A temporary is ``.<name>.<pid>.tmp``; versions before one temporary per output also left
    ``..<name>.<pid>.tmp.<pid>.tmp`` (a writer's temporary of the cache's temporary). Either is
    removed only when every pid in its name is dead, so a live writer's file is never touched.
    """
    n = re.escape(path.name)
    pattern = re.compile(rf"\.{n}\.(\d+)\.tmp|\.\.{n}\.(\d+)\.tmp\.(\d+)\.tmp")
    for tmp in path.parent.glob(f".*{glob.escape(path.name)}.*.tmp"):
        m = pattern.fullmatch(tmp.name)
        if m and not any(_alive(int(pid)) for pid in m.groups() if pid):
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def read_metadata(path: Path) -> dict[str, Any]:
    """The ``symsweep`` metadata of a file (empty for files written elsewhere)."""
    path = _existing(path)
    try:
        md = pq.read_schema(path).metadata or {}
    except (pa.ArrowInvalid, OSError) as e:
        raise _unreadable(path, e) from None
    raw = md.get(META_KEY)
    return json.loads(raw) if raw else {}


def read_trajectories(
    path: Path,
    columns: Sequence[str],
    extra: Sequence[str] = (),
    t_column: str | None = "t",
    traj_id_column: str = "traj_id",
) -> Trajectories:
    """Read and validate a trajectory file; every error names the file and the column.

    Only ``columns`` (and the ``extra`` int columns) are loaded. Checks: the file exists and
    is Parquet; the columns are present and numeric; the file is not empty; no NaN or Inf;
    ``t`` strictly increasing within each trajectory. Variable lengths are supported, and rows
    of a trajectory that are not contiguous are grouped (stably, keeping their order). Files
    written elsewhere may name their id and time columns differently, or have no time column
    (``t_column=None``: steps are numbered in row order).
    """
    path = _existing(path)
    try:
        schema = pq.read_schema(path)
    except (pa.ArrowInvalid, OSError) as e:
        raise _unreadable(path, e) from None
    wanted = [traj_id_column] + ([t_column] if t_column else []) + list(extra) + list(columns)
    missing = [c for c in wanted if c not in schema.names]
    if missing:
        raise DataError(
            f"{path}: missing column(s) {', '.join(missing)}; the file has {', '.join(schema.names)}. "
            "Fix the schema's column names or regenerate the file."
        )
    for c in wanted:
        typ = schema.field(c).type
        if not (pa.types.is_integer(typ) or pa.types.is_floating(typ)):
            raise DataError(f"{path}: column {c!r} has type {typ}, but symsweep needs a numeric column")
    try:
        table = pq.read_table(path, columns=wanted)
    except (pa.ArrowInvalid, OSError) as e:
        raise _unreadable(path, e) from None
    if table.num_rows == 0:
        raise DataError(f"{path}: the file has no rows; there are no trajectories to test")
    for c in wanted:
        if table.column(c).null_count:
            raise DataError(f"{path}: column {c!r} has {table.column(c).null_count} null value(s)")
    traj_id = table.column(traj_id_column).to_numpy().astype(np.int64)
    order = None
    if np.any(np.diff(traj_id) < 0) or _has_split_runs(traj_id):
        order = np.argsort(traj_id, kind="stable")
        traj_id = traj_id[order]

    def col(name: str, dtype) -> np.ndarray:
        arr = table.column(name).to_numpy().astype(dtype, copy=False)
        return arr[order] if order is not None else arr

    cols = {}
    for c in columns:
        arr = col(c, np.float32)
        bad = ~np.isfinite(arr)
        if bad.any():
            first = int(np.argmax(bad))
            what = "NaN" if np.isnan(arr[first]) else "Inf"
            raise DataError(
                f"{path}: column {c!r} has {int(bad.sum())} non-finite value(s) (first: {what} in traj_id "
                f"{int(traj_id[first])}); drop or repair those trajectories"
            )
        cols[c] = arr
    if t_column:
        t = col(t_column, np.float32)
        if not np.all(np.isfinite(t)):
            raise DataError(f"{path}: column {t_column!r} has NaN or Inf values")
        same = np.diff(traj_id) == 0
        bad = same & (np.diff(t) <= 0)
        if bad.any():
            first = int(np.argmax(bad))
            raise DataError(
                f"{path}: column {t_column!r} is not strictly increasing within {traj_id_column} {int(traj_id[first])} "
                f"(row {first + 1}: {t[first]} then {t[first + 1]})"
            )
    else:
        t = _step_index(traj_id)
    meta = read_metadata(path)
    trajs = Trajectories(traj_id=traj_id, t=t, columns=cols, meta=meta)
    for c in extra:
        trajs.columns[c] = col(c, np.int8)
    return trajs


def _has_split_runs(traj_id: np.ndarray) -> bool:
    """True if some trajectory's rows appear in more than one run."""
    starts = np.concatenate([[True], np.diff(traj_id) != 0])
    return len(np.unique(traj_id)) != int(starts.sum())


def _step_index(traj_id: np.ndarray) -> np.ndarray:
    starts = np.flatnonzero(np.concatenate([[True], np.diff(traj_id) != 0]))
    lengths = np.diff(np.concatenate([starts, [len(traj_id)]]))
    return (np.arange(len(traj_id)) - np.repeat(starts, lengths)).astype(np.float32)


def _existing(path: Path) -> Path:
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: no such file. Run the stage that makes it, or check the path in the config.")
    return path


def _unreadable(path: Path, e: Exception) -> DataError:
    return DataError(
        f"{path}: not a readable Parquet file ({e}). Delete it and rerun the stage that wrote it."
    )
