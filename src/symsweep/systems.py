"""Turn an env/policy config into live objects: the one place that calls ``instantiate``."""

from __future__ import annotations

from typing import Any

from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from symsweep.envs.base import BatchedSim
from symsweep.errors import SchemaError
from symsweep.policies.base import Policy
from symsweep.schema import Schema, parse_schema


def make_sim(env_cfg: DictConfig) -> BatchedSim:
    return instantiate(env_cfg.sim)


def make_policy(policy_cfg: DictConfig, sim: BatchedSim) -> Policy:
    return instantiate(policy_cfg.agent, sim=sim)


def make_schema(env_cfg: DictConfig) -> Schema:
    return parse_schema(env_cfg.schema, where=f"env {env_cfg.name}: schema")


def check_columns(schema: Schema, available: tuple[str, ...], where: str) -> None:
    """Every schema column must be something the simulator records."""
    missing = [c for c in schema.columns if c not in available]
    if missing:
        raise SchemaError(
            f"{where}: schema names column(s) {', '.join(missing)}, which the simulator does not produce; "
            f"it produces {', '.join(available)}"
        )


def plain(cfg: Any) -> Any:
    return OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig) else cfg
