"""A gymnasium space as flat columns: the one layout that simulators, datasets and the schema share.

symsweep's trajectories are flat float columns (``obs_0, obs_1, ...``), and a schema names them
by index. A live gymnasium env (:class:`~symsweep.envs.gymnasium_sim.GymnasiumSim`), a Minari
dataset recorded from it (:mod:`symsweep.data.minari_store`) and the schema helper must all
number the same entries the same way, or an interventional test would start the env from
the wrong entries. This module is that numbering, in one place:

* a ``Box`` is its entries in C order; a ``Discrete`` is one column holding the action or
  observation index;
* a ``Dict`` is its sub-spaces' columns one after another, in the space's own key order
  (gymnasium sorts the keys of a plain dict when it builds the space, and a Minari dataset
  stores that order with its spaces), each flattened as above; nested ``Dict`` spaces recurse.

Spaces a schema cannot take fail here with a message that says why: images (a ``Box`` of
``uint8`` with two or more axes, or any ``Box`` with three), and every other space kind
(``Text``, ``Graph``, ``Tuple``, ...).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from symsweep.util.errors import SchemaError


@dataclass(frozen=True)
class Leaf:
    """One ``Box`` or ``Discrete`` inside a space: its key path and its flat size."""

    path: tuple[str, ...]  # the Dict keys leading to it; () for a space that is not a Dict
    space: gym.Space
    size: int

    def label(self, i: int) -> str:
        """What flat entry ``i`` of this leaf is, e.g. ``position[0]`` (``[0]`` for a plain space)."""
        return f"{'.'.join(self.path)}[{i}]"


@dataclass(frozen=True)
class Layout:
    """How a space's values become one flat row (see the module docstring)."""

    space: gym.Space
    leaves: tuple[Leaf, ...]

    @property
    def size(self) -> int:
        return sum(leaf.size for leaf in self.leaves)

    def columns(self, prefix: str) -> tuple[str, ...]:
        """``<prefix>_0 ... <prefix>_<size-1>``, the names a schema's ``obs: [i]`` refers to."""
        return tuple(f"{prefix}_{i}" for i in range(self.size))

    def labels(self) -> list[str]:
        """Per flat entry, where it comes from (``velocity[0]``), for the schema helper."""
        return [leaf.label(i) for leaf in self.leaves for i in range(leaf.size)]

    def bounds(self) -> list[str]:
        """Per flat entry, its range as text: ``[low, high]`` or ``Discrete(n)``."""
        out = []
        for leaf in self.leaves:
            if isinstance(leaf.space, gym.spaces.Discrete):
                out.append(f"Discrete({leaf.space.n})")
                continue
            low, high = np.ravel(leaf.space.low), np.ravel(leaf.space.high)
            out += [f"[{low[i]:.4g}, {high[i]:.4g}]" for i in range(leaf.size)]
        return out

    def flatten(self, value: Any, n: int | None = None) -> np.ndarray:
        """``value`` (one observation, or a stack of ``n`` along a leading axis) as float64
        rows: (size,) for one, (n, size) for a stack. A Dict value is a mapping of its keys."""
        parts = []
        for leaf in self.leaves:
            v = value
            for key in leaf.path:
                v = v[key]
            v = np.asarray(v, dtype=np.float64)
            parts.append(v.reshape(-1) if n is None else v.reshape(n, -1))
        return np.concatenate(parts, axis=-1)


def _is_image(space: gym.spaces.Box) -> bool:
    return len(space.shape) >= 3 or (len(space.shape) >= 2 and space.dtype == np.uint8)


def _leaves(space: gym.Space, path: tuple[str, ...], where: str) -> list[Leaf]:
    if isinstance(space, gym.spaces.Dict):
        return [leaf for key, sub in space.spaces.items() for leaf in _leaves(sub, (*path, str(key)), where)]
    name = ".".join(path) or "the space"
    if isinstance(space, gym.spaces.Discrete):
        return [Leaf(path, space, 1)]
    if isinstance(space, gym.spaces.Box):
        if _is_image(space):
            raise SchemaError(f"{where}: {name} is {space}, an image; a schema takes vectors of named "
                              "entries, so record features (positions, velocities) instead of pixels")
        return [Leaf(path, space, int(np.prod(space.shape)))]
    raise SchemaError(f"{where}: {name} is {space}; symsweep takes Box and Discrete spaces, and Dict spaces "
                      "of them (flattened by key)")


def layout(space: gym.Space, where: str = "space") -> Layout:
    """The flat layout of ``space``; ``where`` names it in errors (an env ID, a dataset)."""
    return Layout(space, tuple(_leaves(space, (), where)))


def flat_size(space: gym.Space, where: str = "space") -> int:
    return layout(space, where).size
