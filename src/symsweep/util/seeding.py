"""One seed, many independent streams, and content hashes that name cached outputs.

Every random draw in a cell (rollout, split, labels, transform elements, initialisation,
batch order) comes from a stream derived from the cell's single ``seed`` and the name of the
draw. Adding a new draw therefore never shifts an existing one, and two stages never share a
stream by accident.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

import numpy as np


def derive_seed(seed: int, *names: str) -> int:
    """A 63-bit seed for the stream ``names`` under ``seed``."""
    h = hashlib.sha256(json.dumps([int(seed), *map(str, names)]).encode()).digest()
    return int.from_bytes(h[:8], "little") >> 1


def rng_for(seed: int, *names: str) -> np.random.Generator:
    return np.random.default_rng(derive_seed(seed, *names))


def content_hash(obj: Any, length: int = 12) -> str:
    """A stable hash of a JSON-able object (dict keys sorted), used to name cached files."""
    blob = json.dumps(obj, sort_keys=True, default=str, separators=(",", ":")).encode()
    return hashlib.sha256(blob).hexdigest()[:length]


def arrays_hash(arrays: list[np.ndarray], obj: Any, length: int = 12) -> str:
    """A stable hash of arrays (their dtypes, shapes and bytes) and a JSON-able object, for
    results keyed by the data they read rather than by the config that made it."""
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    h.update(json.dumps(obj, sort_keys=True, default=str, separators=(",", ":")).encode())
    return h.hexdigest()[:length]


def file_hash(path, length: int = 12) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()[:length]
