"""The edge for ``env=minari``: a Minari dataset's config resolved into typed inputs and checked.

:mod:`symsweep.sweep.systems` resolves every cell; this module holds what only a Minari source
needs, so the checks a dataset can fail (docs/bring-your-own.md#minari-datasets) all run when
the sweep is validated, before any work:

* the dataset exists, a supported Minari version wrote it, it has episodes, and its spaces are
  ones a schema can take (:mod:`symsweep.data.minari_store`);
* the schema names only columns the dataset has;
* the policy fits the test: the observational test reads recorded episodes, so a policy that
  acts would never run (``policy=recorded``, as for ``env=parquet``); the interventional test
  closes the loop with a policy, which the user names (``policy=random``, ``policy=sb3``);
  replay needs none;
* ``test=interventional|replay`` need the recovered env and a reset hook for it.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from symsweep.data.minari_store import dataset_dir, dataset_files, open_dataset, spaces
from symsweep.envs.minari_sim import MinariSim
from symsweep.envs.reset_hooks import resolve_hook
from symsweep.schema.fields import Schema
from symsweep.stages.rollout import check_columns
from symsweep.stages.spec import OBSERVATIONAL, MinariSpec
from symsweep.util.errors import ConfigError, SchemaError
from symsweep.util.seeding import content_hash


def is_minari(env_cfg: Mapping[str, Any]) -> bool:
    """Whether the env config reads a Minari dataset (``env=minari`` or a config built on it)."""
    return "dataset_id" in list(env_cfg.keys())


def dataset_id(env_cfg: Mapping[str, Any]) -> str:
    value = env_cfg.get("dataset_id")
    if not value:
        raise ConfigError("env=minari needs env.dataset_id=<namespace/name-vN>, a dataset under Minari's root "
                          "(~/.minari/datasets, or $MINARI_DATASETS_PATH)")
    return str(value)


def check_minari(cfg: DictConfig, schema: Schema, mode: str) -> None:
    """Everything about the dataset, the schema and the policy that can be checked before any work."""
    did = dataset_id(cfg.env)
    obs, act = spaces(did, open_dataset(did))
    check_columns(schema, obs.columns("obs") + act.columns("action"), f"Minari dataset {did!r}")
    acts = cfg.policy.get("agent") is not None
    if mode == OBSERVATIONAL and acts:
        raise SchemaError(f"env {cfg.env.name} replays recorded trajectories (a Minari dataset), so policy "
                          f"{cfg.policy.name!r} would never run in the observational test; use policy=recorded")
    if mode == OBSERVATIONAL:
        return
    if mode == "interventional" and not acts:
        raise SchemaError(f"test=interventional re-runs the dataset's transformed starts with a policy in the loop, and "
                          f"Minari dataset {did!r} has none: name one, e.g. policy=random or policy=sb3 "
                          "policy.agent.path=model.zip (test=replay needs none)")
    sim = MinariSim(did, cfg.env.get("max_steps"), cfg.env.get("reset_to"))  # the env must be recoverable
    resolve_hook(sim.env_id, cfg.env.get("reset_to"))


def minari_files(env_cfg: Mapping[str, Any]) -> list[Path]:
    return dataset_files(dataset_id(env_cfg))


def resolve_minari(cfg: DictConfig, inputs: dict[str, str], schema: Schema, path: Any) -> MinariSpec:
    """The cell's Minari source; ``path(key)`` is where its imported file goes."""
    did = dataset_id(cfg.env)
    where = dataset_dir(did)
    # By content and name within the dataset, not by where Minari's root happens to be.
    files = {Path(f).relative_to(where).as_posix(): h for f, h in inputs.items() if Path(f).is_relative_to(where)}
    key = content_hash({"minari": did, "files": files, "columns": schema.columns, "scheme": 1})
    return MinariSpec(env_name=str(cfg.env.name), policy_name=str(cfg.policy.name), dataset_id=did, schema=schema,
                      seed=int(cfg.seed), key=key, path=path(key), digest=content_hash(files))
