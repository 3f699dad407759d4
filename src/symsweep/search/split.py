"""A recorded dataset split by trajectory into the search's part and the certificate's part.

Why: the search proposes elements by minimising an objective over trajectories, so on the
trajectories it read, what it proposes looks better than it is. Its certificate is only a
test if it runs on trajectories the search never saw. A simulated system gets that from two
independent rollouts (run.py's ``search_seed``); a recorded dataset (``env=parquet``, or
``env=minari``) has one set of trajectories, so it is split here into two disjoint parts:

* the search part, a fraction ``search.parquet_fraction`` of the trajectories, which the
  search reads (``search.n_traj`` does not apply: the data is what was recorded);
* the certificate part, every other trajectory, on which each proposed element's cell runs
  (:func:`certificate_config` points the cells' ``env.path`` at it).

Which trajectory goes where is one seeded draw (the stream "search", "split" under ``seed``),
made on the dataset as imported (symsweep's own layout, stage 1), so one seed fixes it. Both
parts are real Parquet files under ``paths.data``/search/split/<key>/, named by the dataset's
own cache key, the seed and the fraction, so a rerun (or the certificate's cells, which
import their part like any Parquet dataset) reuses them. Each is written as every stored
output is: under a lock, to a temporary sibling renamed into place.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

from symsweep.data.cache import cached_output
from symsweep.data.store import read_trajectories, write_trajectories
from symsweep.data.trajectories import Trajectories
from symsweep.stages.rollout import ensure_trajectories
from symsweep.stages.spec import OBSERVATIONAL, DatasetSpec, MinariSpec
from symsweep.sweep.minari_source import is_minari
from symsweep.sweep.systems import make_schema, mode_of, resolve_source
from symsweep.util.containers import plain
from symsweep.util.errors import ConfigError, DataError
from symsweep.util.seeding import content_hash, rng_for

#: Bump when the same dataset, seed and fraction would be split differently.
SPLIT_SCHEME = 1
#: The fewest trajectories either part may have (the search's objective needs 20; a cell's
#: train, validation and test splits need some of each).
MIN_PART = 20
PARTS = ("search", "certificate")


@dataclass(frozen=True)
class Split:
    """Where the two parts are, and the key (dataset, seed, fraction) that names them."""

    key: str
    search: Path
    certificate: Path


def is_recorded(cfg: DictConfig) -> bool:
    """Whether the config's trajectories are recorded (a Parquet or Minari dataset), not simulated."""
    return bool(cfg.env.get("path")) or is_minari(cfg.env)


def _where(cfg: DictConfig) -> str:
    return f"env.dataset_id {cfg.env.dataset_id!r}" if is_minari(cfg.env) else f"env.path {cfg.env.path!r}"


def fraction_of(cfg: DictConfig) -> float:
    f = cfg.search.get("parquet_fraction", 0.4)
    if isinstance(f, bool) or not isinstance(f, int | float) or not 0 < float(f) < 1:
        raise ConfigError(f"search.parquet_fraction must be a fraction in (0, 1) (the search's share of the "
                          f"recorded trajectories), got {f!r}")
    return float(f)


def split_key(source_key: str, seed: int, fraction: float) -> str:
    return content_hash({"source": source_key, "seed": int(seed), "fraction": float(fraction),
                         "scheme": SPLIT_SCHEME})


def draw(n_traj: int, fraction: float, seed: int) -> np.ndarray:
    """Which of ``n_traj`` trajectories the search gets (a bool per trajectory): a seeded draw of
    ``round(fraction * n_traj)`` of them, without replacement."""
    n_search = int(round(fraction * n_traj))
    mask = np.zeros(n_traj, dtype=bool)
    mask[rng_for(int(seed), "search", "split").permutation(n_traj)[:n_search]] = True
    return mask


def check_sizes(n_traj: int, fraction: float, where: str) -> None:
    n_search = int(round(fraction * n_traj))
    n_cert = n_traj - n_search
    if min(n_search, n_cert) < MIN_PART:
        raise DataError(
            f"{where} has {n_traj} trajectories: search.parquet_fraction={fraction:g} leaves {n_search} for the "
            f"search and {n_cert} for the certificate, and each part needs at least {MIN_PART}. Record more "
            f"trajectories (at least {int(np.ceil(MIN_PART / min(fraction, 1 - fraction)))} at this fraction), "
            "or move search.parquet_fraction toward 0.5")


def split_recorded(cfg: DictConfig) -> Split:
    """The dataset's two parts, made if missing (the dataset is imported first, if it is not yet)."""
    fraction = fraction_of(cfg)
    mode = mode_of(cfg)
    if mode != OBSERVATIONAL:
        raise ConfigError(f"the search certifies a recorded dataset ({_where(cfg)}) on a part of its trajectories, "
                          f"read as a Parquet dataset, which has no simulator to re-run: test={mode} cannot run "
                          "there; search with the observational test (drop the test override)")
    source = resolve_source(cfg)
    assert isinstance(source, DatasetSpec | MinariSpec), "is_recorded() said the data is recorded"
    seed = int(cfg.seed)
    key = split_key(source.key, seed, fraction)
    where = Path(cfg.paths.data) / "search" / "split" / key
    split = Split(key, where / "search.parquet", where / "certificate.parquet")
    if split.search.exists() and split.certificate.exists():
        return split
    schema = make_schema(cfg.env)
    trajs = read_trajectories(ensure_trajectories(source), columns=schema.columns)
    check_sizes(trajs.n_traj, fraction, _where(cfg))
    mask = draw(trajs.n_traj, fraction, seed)
    meta = {"source": source.key, "seed": seed, "fraction": fraction, "scheme": SPLIT_SCHEME,
            "n_traj_dataset": trajs.n_traj}
    for part, keep in zip(PARTS, (mask, ~mask), strict=True):
        cached_output(getattr(split, part), lambda tmp, keep=keep, part=part: write_trajectories(
            tmp, _part(trajs, keep, meta | {"part": part})), f"search split ({part})")
    return split


def _part(trajs: Trajectories, keep: np.ndarray, split_meta: dict) -> Trajectories:
    out = trajs.select(keep)  # trajectory ids as imported: the two parts' ids are disjoint
    out.meta = dict(trajs.meta) | {"search_split": split_meta}
    return out


def certificate_config(cfg: DictConfig) -> DictConfig:
    """``cfg`` as its certificate's cells run it: for recorded data, a Parquet dataset whose
    ``env.path`` is the certificate part (in symsweep's layout: ``traj_id`` and ``t``); for a
    simulated system, ``cfg`` itself (the cells roll out at ``seed``, the search at its own)."""
    if not is_recorded(cfg):
        return cfg
    split = split_recorded(cfg)
    columns = {"path": str(split.certificate), "traj_id_column": "traj_id", "t_column": "t"}
    if is_minari(cfg.env):  # its imported episodes are a Parquet dataset like any other
        env = {"name": str(cfg.env.name), "schema": plain(cfg.env.schema), **columns}
        if cfg.env.get("init_support") is not None:
            env["init_support"] = plain(cfg.env.init_support)
    else:
        env = OmegaConf.merge(cfg.env, columns)
    out = OmegaConf.create(OmegaConf.to_container(cfg, resolve=False))
    out.env = env
    return out
