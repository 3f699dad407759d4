"""cached_output: one build however many jobs ask at once, reuse after, nothing half-written."""

from __future__ import annotations

import multiprocessing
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
