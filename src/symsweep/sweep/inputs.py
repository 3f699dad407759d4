"""The files whose contents decide a cell's data, and their content hashes.

A changed Parquet dataset, Minari dataset or policy file must mean new rollouts and new
cells, never a reused one, so these hashes go into the rollout and cell keys
(:mod:`symsweep.sweep.systems`).
"""

from __future__ import annotations

import glob
from pathlib import Path

from omegaconf import DictConfig

from symsweep.policies.sb3 import canonical_path, normalizer_path
from symsweep.sweep.minari_source import is_minari, minari_files
from symsweep.util.errors import DataError
from symsweep.util.seeding import file_hash


def input_files(cfg: DictConfig) -> list[Path]:
    """Files whose contents decide the data: a Parquet dataset, a policy's weights."""
    files: list[Path] = []
    if cfg.env.get("path"):
        files += dataset_files(cfg.env)
    if is_minari(cfg.env):
        files += minari_files(cfg.env)
    agent = cfg.policy.get("agent")
    if agent is not None and agent.get("path"):
        files += [Path(agent.path), normalizer_path(agent.path), canonical_path(agent.path)]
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
