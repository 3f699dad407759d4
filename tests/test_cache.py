"""cached_output: one build however many jobs ask at once, reuse after, nothing half-written,
and one temporary per output, which the next writer removes if its writer was killed."""

from __future__ import annotations

import multiprocessing
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from symsweep.data.cache import cached_output


def _build_slowly(path: str, log: str) -> bool:
    def build(tmp: Path) -> None:
        with open(log, "a") as fh:
            fh.write("built\n")
        time.sleep(0.5)  # long enough that the other process is waiting on the lock
        tmp.write_text("content")

    return cached_output(Path(path), build, "test output")


def test_two_processes_asking_at_once_build_once(tmp_path):
    out, log = tmp_path / "out.txt", tmp_path / "log.txt"
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(2) as pool:
        made = pool.starmap(_build_slowly, [(str(out), str(log))] * 2)
    assert sorted(made) == [False, True]  # one built it, the other found it
    assert log.read_text() == "built\n" and out.read_text() == "content"


def test_an_existing_output_is_reused_unless_it_is_stale(tmp_path):
    out, calls = tmp_path / "out.txt", []

    def build(tmp: Path) -> None:
        calls.append(1)
        tmp.write_text(f"v{len(calls)}")

    assert cached_output(out, build) is True
    assert cached_output(out, build) is False and out.read_text() == "v1"
    assert cached_output(out, build, is_current=lambda p: p.read_text() == "v2") is True
    assert out.read_text() == "v2" and len(calls) == 2


def test_a_failed_build_leaves_nothing_behind(tmp_path):
    out = tmp_path / "out.txt"

    def build(tmp: Path) -> None:
        tmp.write_text("half")
        raise RuntimeError("the writer died")

    with pytest.raises(RuntimeError):
        cached_output(out, build)
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt.lock"]  # no temporary left


WRITER = """
import sys, time
from pathlib import Path
from symsweep.data.cache import cached_output
from symsweep.data.store import atomic_path

def build(tmp):
    with atomic_path(tmp) as inner:  # what write_trajectories does inside a cached build
        inner.write_text("half")
        print(inner.name, flush=True)
        time.sleep(120)

cached_output(Path(sys.argv[1]), build)
"""


def test_a_writer_killed_mid_build_leaves_one_temporary_and_the_rerun_removes_it(tmp_path):
    out = tmp_path / "data" / "out.parquet"
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(out)], stdout=subprocess.PIPE, text=True)
    try:
        inner = proc.stdout.readline().strip()  # the build is writing, inside both atomic paths
    finally:
        proc.kill()  # SIGKILL: no finally block, no cleanup
        proc.wait()
    left = sorted(p.name for p in out.parent.glob("*.tmp*"))
    assert left == [inner] == [f".out.parquet.{proc.pid}.tmp"]  # one temporary per output

    def build(tmp: Path) -> None:
        tmp.write_text("whole")

    assert cached_output(out, build) is True
    assert out.read_text() == "whole"
    assert not list(tmp_path.rglob("*.tmp*"))


def test_a_reused_output_has_its_dead_writers_temporaries_removed(tmp_path):
    out = tmp_path / "out.parquet"
    out.write_text("whole")
    dead = 999999999  # no such pid
    orphans = [tmp_path / f".out.parquet.{dead}.tmp", tmp_path / f"..out.parquet.{dead}.tmp.{dead}.tmp"]
    live = [tmp_path / f".out.parquet.{os.getppid()}.tmp",  # a live writer, mid-write
            tmp_path / f"..out.parquet.{os.getppid()}.tmp.{os.getppid()}.tmp"]
    other = tmp_path / f".other.parquet.{dead}.tmp"  # another output's: swept when that one is written
    for p in (*orphans, *live, other):
        p.write_text("half")
    assert cached_output(out, lambda tmp: tmp.write_text("rebuilt")) is False
    assert out.read_text() == "whole"
    assert not any(p.exists() for p in orphans)
    assert all(p.exists() for p in live) and other.exists()
