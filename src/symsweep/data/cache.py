"""One way to make a cached output: lock, reuse it if present, else build it and write it atomically.

Every expensive output of the pipeline (a rollout, an imported dataset, a labelled dataset, a
trained policy) is named by a content hash of what made it, so "the file exists" means "the
work is done". Several jobs of one sweep may want the same file at the same moment; the lock
lets exactly one build it while the others wait and then reuse it. The build writes to a
temporary sibling that is renamed into place only on success, so a reader never sees half a
file however the writer died, and a crashed writer's temporaries are cleaned up by the next.
"""

from __future__ import annotations

import contextlib
import json
import logging
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, TypeVar

from filelock import FileLock

from symsweep.data.store import atomic_path, remove_orphans

log = logging.getLogger(__name__)

T = TypeVar("T")


@contextlib.contextmanager
def file_lock(path: Path) -> Iterator[None]:
    """An exclusive lock beside ``path`` (``<name>.lock``), so concurrent jobs make a file once.

    ``filelock`` uses ``flock`` on POSIX, so a lock dies with its process: a job killed with
    -9 never leaves a stale lock behind.
    """
    lock = Path(path).with_name(Path(path).name + ".lock")
    lock.parent.mkdir(parents=True, exist_ok=True)
    with FileLock(str(lock)):
        yield


def cached_output(
    path: Path,
    build: Callable[[Path], None],
    what: str = "output",
    is_current: Callable[[Path], bool] | None = None,
) -> bool:
    """Make ``path`` with ``build(tmp)`` unless it already exists; returns True if it was built.

    ``build`` writes the output to the temporary path it is given (a sibling of ``path``); it is
    renamed over ``path`` only if ``build`` returns. A writer that ``build`` calls on that path
    (``write_trajectories``, ``atomic_path``) writes it directly, so there is one temporary per
    output. ``is_current`` decides whether an existing file may be reused (default: any
    existing file may); a stale one is rebuilt. A dead writer's temporaries are removed either
    way, under the lock, so a reused output leaves none beside it.
    """
    path = Path(path)
    with file_lock(path):
        remove_orphans(path)
        if path.exists() and (is_current is None or is_current(path)):
            log.info("%s cached: %s", what, path)
            return False
        with atomic_path(path) as tmp:
            build(tmp)
        log.info("%s written: %s", what, path)
        return True


def cached_json(path: Path, make: Callable[[], Any], read: Callable[[Any], T], what: str = "output") -> T:
    """:func:`cached_output` for a small JSON result: ``make()`` gives the JSON-able value,
    ``read`` turns a saved one into the result. A file ``read`` cannot take (damaged, or from
    an older format: it raises KeyError, TypeError, ValueError...) is rebuilt, not trusted."""
    def load(p: Path) -> T | None:
        try:
            return read(json.loads(Path(p).read_text()))
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            return None

    def build(tmp: Path) -> None:
        tmp.write_text(json.dumps(make()))

    cached_output(path, build, what, is_current=lambda p: load(p) is not None)
    result = load(path)
    assert result is not None, f"{path}: just written, yet unreadable"
    return result
