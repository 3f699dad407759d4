"""The Parquet trajectory store: round trips, validation errors, atomic writes."""

from __future__ import annotations

import json
import os

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from symsweep.data.store import (
    META_KEY,
    atomic_path,
    read_metadata,
    read_trajectories,
    write_trajectories,
)
from symsweep.data.trajectories import Trajectories
from symsweep.util.errors import DataError

COLS = ["x0", "y0", "vx0"]


def make_trajs(lengths, seed=0, meta=None):
    rng = np.random.default_rng(seed)
    n = int(sum(lengths))
    traj_id = np.repeat(np.arange(len(lengths)), lengths).astype(np.int64)
    steps = np.concatenate([np.arange(k) for k in lengths])
    return Trajectories(
        traj_id=traj_id,
        t=(steps * 0.05).astype(np.float32),
        columns={c: rng.normal(size=n).astype(np.float32) for c in COLS},
        meta=dict(meta or {}),
    )


def good_table(n_traj=3, T=4):
    traj_id = np.repeat(np.arange(n_traj), T).astype(np.int64)
    t = np.tile(np.arange(T, dtype=np.float32) * 0.1, n_traj)
    rng = np.random.default_rng(1)
    cols = {"traj_id": traj_id, "t": t}
    for c in COLS:
        cols[c] = rng.normal(size=n_traj * T).astype(np.float32)
    return cols


def write_plain(path, cols):
    pq.write_table(pa.table({k: pa.array(v) for k, v in cols.items()}), path)
    return path


# ----------------------------------------------------------------------------- round trip


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(lengths=st.lists(st.integers(1, 20), min_size=1, max_size=8), seed=st.integers(0, 10_000))
def test_round_trip_variable_lengths(tmp_path, lengths, seed):
    meta = {"env": "billiard", "seed": seed, "schema": {"frame": {"dim": 2}}, "nested": [1, 2.5, "a"]}
    trajs = make_trajs(lengths, seed, meta)
    path = tmp_path / f"r{seed}-{len(lengths)}.parquet"
    assert write_trajectories(path, trajs) == path
    back = read_trajectories(path, columns=COLS)
    np.testing.assert_array_equal(back.traj_id, trajs.traj_id)
    np.testing.assert_array_equal(back.t, trajs.t)
    np.testing.assert_array_equal(back.lengths, lengths)
    assert back.n_traj == len(lengths)
    for c in COLS:
        assert back.columns[c].dtype == np.float32
        np.testing.assert_array_equal(back.columns[c], trajs.columns[c])
    assert back.meta == {**meta, "n_traj": len(lengths)}


def test_file_format(tmp_path):
    trajs = make_trajs([5, 3, 7], meta={"kind": "rollout", "config_hash": "abc"})
    path = write_trajectories(tmp_path / "sub" / "dir" / "f.parquet", trajs, extra={"label": np.ones(15), "split": np.zeros(15)})
    pf = pq.ParquetFile(path)
    schema = pf.schema_arrow
    assert schema.field("traj_id").type == pa.int64()
    assert schema.field("t").type == pa.float32()
    for c in COLS:
        assert schema.field(c).type == pa.float32()
    assert schema.field("label").type == pa.int8()
    assert schema.field("split").type == pa.int8()
    md = pf.metadata
    for rg in range(md.num_row_groups):
        for i in range(md.num_columns):
            assert md.row_group(rg).column(i).compression == "ZSTD"
    stored = json.loads(schema.metadata[META_KEY])
    assert stored == {"kind": "rollout", "config_hash": "abc", "n_traj": 3}
    assert read_metadata(path) == stored
    back = read_trajectories(path, columns=COLS, extra=("label", "split"))
    assert back.columns["label"].dtype == np.int8
    np.testing.assert_array_equal(back.columns["label"], 1)
    # writing does not mutate the in-memory metadata
    assert "n_traj" not in trajs.meta
    # no temp files left beside the target
    assert sorted(p.name for p in path.parent.iterdir()) == ["f.parquet"]


def test_only_requested_columns_are_loaded(tmp_path):
    path = write_trajectories(tmp_path / "f.parquet", make_trajs([4, 4]))
    back = read_trajectories(path, columns=["y0"])
    assert list(back.columns) == ["y0"]


def test_non_contiguous_rows_are_grouped_stably(tmp_path):
    cols = {
        "traj_id": np.array([1, 0, 1, 0, 2], np.int64),
        "t": np.array([0.0, 0.0, 0.1, 0.1, 0.0], np.float32),
        "x0": np.array([10, 0, 11, 1, 20], np.float32),
    }
    path = write_plain(tmp_path / "nc.parquet", cols)
    back = read_trajectories(path, columns=["x0"])
    np.testing.assert_array_equal(back.traj_id, [0, 0, 1, 1, 2])
    np.testing.assert_array_equal(back.columns["x0"], [0, 1, 10, 11, 20])
    np.testing.assert_array_equal(back.t, np.array([0, 0.1, 0, 0.1, 0], np.float32))
    assert back.meta == {}


def test_no_t_column_uses_step_index(tmp_path):
    cols = good_table(2, 3)
    del cols["t"]
    path = write_plain(tmp_path / "not.parquet", cols)
    back = read_trajectories(path, columns=COLS, t_column=None)
    np.testing.assert_array_equal(back.t, [0, 1, 2, 0, 1, 2])
    with pytest.raises(DataError, match="t"):
        read_trajectories(path, columns=COLS)


# ----------------------------------------------------------------------------- bad inputs


def expect_error(path, *needles, columns=COLS, **kw):
    with pytest.raises(DataError) as ei:
        read_trajectories(path, columns=columns, **kw)
    msg = str(ei.value)
    assert str(path) in msg, msg
    for n in needles:
        assert n in msg, (n, msg)
    return msg


def test_missing_file(tmp_path):
    path = tmp_path / "nope.parquet"
    expect_error(path, "no such file")
    with pytest.raises(DataError, match="nope.parquet"):
        read_metadata(path)


def test_directory_is_not_a_file(tmp_path):
    expect_error(tmp_path, "no such file")


@pytest.mark.parametrize("payload", [b"this is not parquet at all" * 10, b"PAR1" + b"\x00" * 64 + b"PAR1", b""])
def test_corrupt_file(tmp_path, payload):
    path = tmp_path / "bad.parquet"
    path.write_bytes(payload)
    expect_error(path, "not a readable Parquet file")
    with pytest.raises(DataError, match="bad.parquet"):
        read_metadata(path)


def test_truncated_file(tmp_path):
    path = write_trajectories(tmp_path / "t.parquet", make_trajs([50, 50]))
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    expect_error(path, "not a readable Parquet file")


@pytest.mark.parametrize("drop", ["vx0", "traj_id", "t"])
def test_missing_column(tmp_path, drop):
    cols = good_table()
    del cols[drop]
    path = write_plain(tmp_path / "m.parquet", cols)
    msg = expect_error(path, "missing column", drop)
    assert msg.index(drop) < msg.index("the file has")


def test_missing_extra_column(tmp_path):
    path = write_plain(tmp_path / "e.parquet", good_table())
    expect_error(path, "missing column", "label", extra=("label",))


@pytest.mark.parametrize("bad,what", [(np.nan, "NaN"), (np.inf, "Inf"), (-np.inf, "Inf")])
def test_non_finite_values(tmp_path, bad, what):
    cols = good_table(3, 4)
    cols["y0"][6] = bad  # traj_id 1
    path = write_plain(tmp_path / "nf.parquet", cols)
    expect_error(path, "'y0'", what, "traj_id 1")


def test_nan_in_t(tmp_path):
    cols = good_table()
    cols["t"][2] = np.nan
    path = write_plain(tmp_path / "nt.parquet", cols)
    expect_error(path, "'t'")


def test_null_values(tmp_path):
    cols = good_table()
    table = pa.table({k: pa.array(v) for k, v in cols.items()})
    x = table.column("x0").to_pylist()
    x[3] = None
    table = table.set_column(table.schema.get_field_index("x0"), "x0", pa.array(x, pa.float32()))
    path = tmp_path / "null.parquet"
    pq.write_table(table, path)
    expect_error(path, "'x0'", "null")


@pytest.mark.parametrize("row,value", [(2, 0.1), (2, 0.05), (1, 0.0), (3, -1.0)])
def test_t_not_increasing(tmp_path, row, value):
    cols = good_table(2, 4)  # t = 0, .1, .2, .3 per trajectory
    cols["t"][4 + row] = np.float32(value)  # in traj_id 1
    path = write_plain(tmp_path / "t.parquet", cols)
    expect_error(path, "'t'", "strictly increasing", "traj_id 1")


def test_t_may_restart_between_trajectories(tmp_path):
    path = write_plain(tmp_path / "ok.parquet", good_table(3, 4))
    assert read_trajectories(path, columns=COLS).n_traj == 3


def test_empty_table(tmp_path):
    cols = {
        "traj_id": np.zeros(0, np.int64),
        "t": np.zeros(0, np.float32),
        **{c: np.zeros(0, np.float32) for c in COLS},
    }
    path = write_plain(tmp_path / "empty.parquet", cols)
    expect_error(path, "no rows")


def test_string_column(tmp_path):
    cols = good_table(2, 2)
    table = pa.table({**{k: pa.array(v) for k, v in cols.items()}, "vx0": pa.array(["a", "b", "c", "d"])})
    path = tmp_path / "s.parquet"
    pq.write_table(table, path)
    expect_error(path, "'vx0'", "numeric")


def test_integer_columns_are_accepted(tmp_path):
    cols = good_table(2, 2)
    cols["x0"] = np.array([1, 2, 3, 4], np.int32)
    path = write_plain(tmp_path / "i.parquet", cols)
    back = read_trajectories(path, columns=COLS)
    assert back.columns["x0"].dtype == np.float32
    np.testing.assert_array_equal(back.columns["x0"], [1, 2, 3, 4])


# ----------------------------------------------------------------------------- atomic writes


def test_atomic_path_failure_leaves_nothing(tmp_path):
    target = tmp_path / "d" / "out.parquet"
    with pytest.raises(RuntimeError, match="boom"), atomic_path(target) as tmp:
        assert tmp.parent == target.parent and tmp != target
        tmp.write_bytes(b"partial")
        assert tmp.exists()
        raise RuntimeError("boom")
    assert not target.exists()
    assert list(target.parent.iterdir()) == []


def test_atomic_path_failure_keeps_old_target(tmp_path):
    target = tmp_path / "out.parquet"
    target.write_bytes(b"old")
    with pytest.raises(ValueError), atomic_path(target) as tmp:
        tmp.write_bytes(b"new")
        raise ValueError
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.parquet"]


def test_atomic_path_failure_before_writing(tmp_path):
    target = tmp_path / "out.parquet"
    with pytest.raises(KeyError), atomic_path(target):
        raise KeyError("x")
    assert list(tmp_path.iterdir()) == []


def test_atomic_path_success_replaces(tmp_path):
    target = tmp_path / "out.bin"
    target.write_bytes(b"old")
    with atomic_path(target) as tmp:
        tmp.write_bytes(b"new")
        assert target.read_bytes() == b"old"  # not visible until the block ends
    assert target.read_bytes() == b"new"
    assert [p.name for p in tmp_path.iterdir()] == ["out.bin"]


def test_failed_write_trajectories_leaves_no_file(tmp_path):
    trajs = make_trajs([3, 3])
    bad = Trajectories(trajs.traj_id, trajs.t, trajs.columns, meta={"obj": object()})  # not JSON-able
    with pytest.raises(TypeError):
        write_trajectories(tmp_path / "x.parquet", bad)
    assert list(tmp_path.iterdir()) == []


def test_atomic_path_removes_temporaries_of_dead_writers(tmp_path):
    from symsweep.data.store import atomic_path

    target = tmp_path / "x.parquet"
    orphan = tmp_path / ".x.parquet.999999999.tmp"  # no such pid
    live = tmp_path / f".x.parquet.{os.getppid()}.tmp"  # a live process's write in progress
    orphan.write_text("half")
    live.write_text("busy")
    with atomic_path(target) as tmp:
        tmp.write_text("whole")
    assert target.read_text() == "whole"
    assert not orphan.exists()
    assert live.exists()
