"""Plain Python containers from OmegaConf nodes, for the few places that take either.

Hashing, pickling to worker processes and schema parsing all want ordinary dicts and lists
with interpolations resolved; configs arrive as ``DictConfig``. One converter, used everywhere.
"""

from __future__ import annotations

from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf


def plain(obj: Any) -> Any:
    """``obj`` as plain dicts and lists (interpolations resolved); anything else as it is."""
    if isinstance(obj, DictConfig | ListConfig):
        return OmegaConf.to_container(obj, resolve=True)
    return obj
