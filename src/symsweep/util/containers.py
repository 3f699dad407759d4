"""Plain Python containers from OmegaConf nodes, for the few places that take either.

Hashing, pickling to worker processes and schema parsing all want ordinary dicts and lists
with interpolations resolved; configs arrive as ``DictConfig``. One converter, used everywhere;
and one flattener, for MLflow, whose params are flat key-value pairs.
"""

from __future__ import annotations

from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf


def plain(obj: Any) -> Any:
    """``obj`` as plain dicts and lists (interpolations resolved); anything else as it is."""
    if isinstance(obj, DictConfig | ListConfig):
        return OmegaConf.to_container(obj, resolve=True)
    return obj


def flatten(tree: Any, prefix: str) -> dict[str, Any]:
    """Every leaf of a nested mapping as ``prefix.a.b: value`` (lists stay whole values)."""
    tree = plain(tree)
    if not isinstance(tree, dict):
        return {prefix: tree}
    out: dict[str, Any] = {}
    for key, value in tree.items():
        out.update(flatten(value, f"{prefix}.{key}"))
    return out
