"""Arrays handed between processes through named POSIX shared memory instead of pickles.

A rollout worker's batch is tens of megabytes of float32 rows. Pickled, it would be copied
into a pipe and out again; in a named shared-memory block it is written once by the worker and
copied out once by the parent, which then unlinks the block. Blocks of batches that will never
be assembled (a sibling failed, the rollout was interrupted) are unlinked by :func:`discard`.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from multiprocessing import shared_memory
from typing import Any

import numpy as np


@dataclass
class SharedArray:
    """An array in a named shared-memory block: what a worker hands back instead of pickling
    (and piping) tens of megabytes. The receiver copies it out once and unlinks it."""

    name: str
    shape: tuple[int, ...]
    dtype: str

    @staticmethod
    def fits(nbytes: int) -> bool:
        """Whether a block fits (with room to spare) where POSIX shared memory lives, if known."""
        try:
            st = os.statvfs("/dev/shm")
        except OSError:
            return sys.platform != "linux"
        return st.f_bavail * st.f_frsize > 4 * nbytes + (64 << 20)

    @classmethod
    def empty(cls, shape: tuple[int, ...], dtype) -> tuple[SharedArray, np.ndarray, Any]:
        dtype = np.dtype(dtype)
        shm = shared_memory.SharedMemory(
            create=True, size=max(1, int(np.prod(shape)) * dtype.itemsize)
        )
        return cls(shm.name, tuple(shape), dtype.str), np.ndarray(shape, dtype, buffer=shm.buf), shm

    @contextlib.contextmanager
    def opened(self, unlink: bool = True) -> Iterator[np.ndarray]:
        """The array, valid inside the block only (then the memory is unmapped, and unlinked)."""
        shm = shared_memory.SharedMemory(name=self.name)
        try:
            yield np.ndarray(self.shape, np.dtype(self.dtype), buffer=shm.buf)
        finally:
            shm.close()
            if unlink:
                shm.unlink()


def discard(blocks: list[Any]) -> None:
    """Unlink the shared blocks among ``blocks`` (anything else is left alone)."""
    for block in blocks:
        if isinstance(block, SharedArray):
            with contextlib.suppress(FileNotFoundError), block.opened():
                pass
