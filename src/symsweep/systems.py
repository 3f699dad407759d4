"""Turn an env/policy config into live objects: the one place that calls ``instantiate``."""

from __future__ import annotations

import glob
from dataclasses import replace
from pathlib import Path
from typing import Any

from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from symsweep.envs.base import BatchedSim
from symsweep.errors import DataError, SchemaError, SymsweepError
from symsweep.policies.base import Policy
from symsweep.schema import Schema, parse_schema
from symsweep.seeding import file_hash


def _instantiate(cfg: DictConfig, **kwargs: Any) -> Any:
    """``instantiate``, but a SymsweepError raised inside keeps its own clear message."""
    try:
        return instantiate(cfg, **kwargs)
    except InstantiationException as e:
        if isinstance(e.__cause__, SymsweepError):
            raise e.__cause__ from None
        raise


def make_sim(env_cfg: DictConfig) -> BatchedSim:
    return _instantiate(env_cfg.sim)


def make_policy(policy_cfg: DictConfig, sim: BatchedSim) -> Policy:
    if policy_cfg.get("agent") is None:
        raise SchemaError(
            f"policy {policy_cfg.name!r} runs no policy, so it only goes with recorded data (env=parquet); "
            "pick a policy that acts, such as policy=random or policy=sb3"
        )
    return _instantiate(policy_cfg.agent, sim=sim)


def make_schema(env_cfg: DictConfig, policy_cfg: DictConfig | None = None) -> Schema:
    """The env's schema (inline in the config, or the path of a YAML file holding it), as fed
    for ``policy_cfg``.

    A policy may list fields it never observes (``policy.unobserved``): the UAV's targets mean
    nothing to a random policy, so they are not part of its behaviour and are not fed to the
    discriminator for it. Feeding them would test only how the targets were drawn.
    """
    schema = _env_schema(env_cfg)
    hidden = list(policy_cfg.get("unobserved") or []) if policy_cfg is not None else []
    if not hidden:
        return schema
    names = [f.name for f in schema.fields]
    for name in hidden:
        if name not in names:
            raise SchemaError(f"policy {policy_cfg.name}: unobserved field {name!r} is not in env {env_cfg.name}'s "
                              f"schema; its fields are {', '.join(names)}")
    return replace(schema, fields=tuple(replace(f, feed=False) if f.name in hidden else f for f in schema.fields))


def _env_schema(env_cfg: DictConfig) -> Schema:
    spec = env_cfg.schema
    where = f"env {env_cfg.name}: schema"
    if isinstance(spec, str):
        path = Path(spec)
        if not path.is_file():
            raise SchemaError(f"{where}: no such schema file {spec!r}")
        spec = OmegaConf.load(path)
        spec = spec.get("schema", spec)
        where = f"{path}"
    return parse_schema(spec, where=where)


def input_files(cfg: DictConfig) -> list[Path]:
    """Files whose contents decide the data: a Parquet dataset, a policy's weights."""
    files: list[Path] = []
    if cfg.env.get("path"):
        files += dataset_files(cfg.env)
    agent = cfg.policy.get("agent")
    if agent is not None and agent.get("path"):
        from symsweep.policies.sb3 import normalizer_path

        files += [Path(agent.path), normalizer_path(agent.path)]
    return files


def input_fingerprint(cfg: DictConfig) -> dict[str, str]:
    """Content hashes of :func:`input_files`, so a changed file means new rollouts and cells."""
    return {str(f): file_hash(f) for f in input_files(cfg) if f.is_file()}


def dataset_files(env_cfg: DictConfig) -> list[Path]:
    pattern = str(env_cfg.path)
    files = sorted(Path(p) for p in glob.glob(pattern))
    if not files:
        raise DataError(f"env.path {pattern!r} matches no files; check the path or glob")
    return files


def check_columns(schema: Schema, available: tuple[str, ...], where: str) -> None:
    """Every schema column must be something the simulator records."""
    missing = [c for c in schema.columns if c not in available]
    for c in missing:
        kind, _, idx = c.partition("_")
        if kind in ("obs", "action") and idx.isdigit():
            size = sum(a.startswith(kind + "_") for a in available)
            field = next(f.name for f in schema.fields if c in f.columns)
            raise SchemaError(
                f"{where}: field {field!r} uses {kind} index {idx}, which is out of range: "
                f"the {'observation' if kind == 'obs' else 'action'} has {size} entries (indices 0..{size - 1})"
            )
    if missing:
        raise SchemaError(
            f"{where}: schema names column(s) {', '.join(missing)}, which the simulator does not produce; "
            f"it produces {', '.join(available)}"
        )


def plain(cfg: Any) -> Any:
    return OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig) else cfg
