"""The edge between config and code: a cell's ``DictConfig`` resolved, once, into typed specs.

This is the one module below the entry points that reads a cell's config, and the one place
that calls ``instantiate``. :func:`validate` checks what can be checked without data (the
callback runs it on every cell before a sweep starts); :func:`resolve_cell` turns one cell's
config into the :class:`~symsweep.stages.spec.CellSpec` every stage takes its inputs from. The cache
keys are computed here too, from the same config, so a key always covers everything that
decides the output it names.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Any

from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from symsweep.envs.base import BatchedSim
from symsweep.policies.base import Policy
from symsweep.schema.fields import Schema
from symsweep.schema.parse import parse_schema
from symsweep.schema.transforms import Transform, parse_transform
from symsweep.stages.discriminate import CONFOUND_RULE
from symsweep.stages.rollout import ROLLOUT_SCHEME
from symsweep.stages.spec import (
    AUTO_FOLDS,
    INTERVENTIONAL,
    MODES,
    OBSERVATIONAL,
    CellSpec,
    DatasetSpec,
    InterventionSpec,
    LabelSpec,
    MinariSpec,
    RolloutSpec,
    SensitivitySpec,
    Source,
    System,
    TestSpec,
    VerdictSpec,
)
from symsweep.stages.transform import labelled_key
from symsweep.sweep.inputs import dataset_files, input_fingerprint
from symsweep.sweep.looks import with_looks
from symsweep.sweep.minari_source import check_minari, is_minari, resolve_minari
from symsweep.sweep.restartable import can_restart, check_restartable
from symsweep.tracking.answers import INTERVENED_KEY, MATCHED_KEY
from symsweep.tracking.runs import run_name
from symsweep.util.containers import flatten, plain
from symsweep.util.errors import ConfigError, SchemaError, SymsweepError
from symsweep.util.seeding import content_hash
from symsweep.verdicts.devices import resolve_device
from symsweep.verdicts.discriminator import RUNTIME_ONLY, DiscriminatorConfig
from symsweep.verdicts.summary_discriminator import TreesConfig

#: ``control.intervene``: re-run a confounded cell interventionally where the env can restart
#: from given states (auto), or never (off; matching then answers it where it can).
INTERVENE_CHOICES = ("auto", "off")


# ---------------------------------------------------------------------- live objects


def _instantiate(cfg: Any, **kwargs: Any) -> Any:
    """``instantiate``, but a SymsweepError raised inside keeps its own clear message."""
    try:
        return instantiate(cfg, **kwargs)
    except InstantiationException as e:
        if isinstance(e.__cause__, SymsweepError):
            raise e.__cause__ from None
        raise


def build_sim(sim_cfg: Mapping[str, Any]) -> BatchedSim:
    """A simulator from its ``_target_`` config (an env config's ``sim``)."""
    return _instantiate(sim_cfg)


def build_policy(agent_cfg: Mapping[str, Any], sim: BatchedSim) -> Policy:
    """A policy from its ``_target_`` config (a policy config's ``agent``), acting in ``sim``."""
    return _instantiate(agent_cfg, sim=sim)


def make_sim(env_cfg: DictConfig) -> BatchedSim:
    return build_sim(env_cfg.sim)


def make_policy(policy_cfg: DictConfig, sim: BatchedSim) -> Policy:
    return build_policy(_agent(policy_cfg), sim)


def _agent(policy_cfg: Mapping[str, Any]) -> Mapping[str, Any]:
    if policy_cfg.get("agent") is None:
        raise SchemaError(
            f"policy {policy_cfg['name']!r} runs no policy, so it only goes with recorded data (env=parquet); "
            "pick a policy that acts, such as policy=random or policy=sb3"
        )
    return policy_cfg["agent"]


def _no_policy(name: str, sim: BatchedSim) -> Policy:
    raise SchemaError(f"policy {name!r} runs no policy; test=interventional needs one, e.g. policy=random")


def recorded_system(env_cfg: Mapping[str, Any], policy_cfg: Mapping[str, Any]) -> System:
    """A dataset's recovered env and the named policy (none for replay), as factories."""
    sim, agent = plain(env_cfg["sim"]), plain(policy_cfg.get("agent"))
    make_policy = partial(build_policy, agent) if agent is not None else partial(_no_policy, str(policy_cfg["name"]))
    return System(env_name=str(env_cfg["name"]), policy_name=str(policy_cfg["name"]), make_sim=partial(build_sim, sim),
                  make_policy=make_policy, key=content_hash([sim, agent]))


def system(env_cfg: Mapping[str, Any], policy_cfg: Mapping[str, Any]) -> System:
    """The env and policy (configs or plain dicts) as factories that pickle by reference, so
    each worker process builds its own."""
    sim, agent = plain(env_cfg["sim"]), plain(_agent(policy_cfg))
    return System(
        env_name=str(env_cfg["name"]),
        policy_name=str(policy_cfg["name"]),
        make_sim=partial(build_sim, sim),
        make_policy=partial(build_policy, agent),
        key=content_hash([sim, agent]),
    )


# ---------------------------------------------------------------------- schema and validation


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


def validate(cfg: DictConfig) -> tuple[Schema, Transform]:
    """Everything that can be checked without data; raises SymsweepError with the reason."""
    resolve_device(cfg.discriminator.get("device", "auto"))  # cuda on a machine without one
    resolve_folds(cfg)
    schema = make_schema(cfg.env, cfg.policy)
    transform = parse_transform(cfg.transform.spec, schema)
    if is_minari(cfg.env):
        check_minari(cfg, schema, mode_of(cfg))  # the dataset, its columns, the policy, its recovered env
    elif mode_of(cfg) != OBSERVATIONAL:
        check_restartable(cfg.env, mode_of(cfg))
    else:
        intervenes(cfg)  # a bad control.intervene, or an env.reset_to that does not import
    return schema, transform


def intervenes(cfg: DictConfig) -> bool:
    """Whether a confounded cell of ``cfg`` gets its ``@intervened`` re-run: an observational
    cell, ``control.intervene=auto``, and an env that can start from given states. A Minari
    dataset falls back to matching, as Parquet does: it records no policy to close the loop."""
    choice = str(cfg.control.get("intervene", "auto"))
    if choice not in INTERVENE_CHOICES:
        raise SchemaError(f"control.intervene {choice!r} is not a choice; use control.intervene=auto or "
                          "control.intervene=off")
    return (choice == "auto" and mode_of(cfg) == OBSERVATIONAL and not is_minari(cfg.env)
            and can_restart(cfg.env))


def mode_of(cfg: DictConfig) -> str:
    """The cell's test mode (config group ``test``); observational when the group is absent."""
    mode = str((cfg.get("test") or {}).get("mode", OBSERVATIONAL))
    if mode not in MODES:
        raise SchemaError(f"test.mode {mode!r} is not a test mode; pick test={', test='.join(MODES)}")
    return mode


# ---------------------------------------------------------------------- keys and names


#: Content hashes of a cell's input files, when the caller has them already: hashing a large
#: dataset once per key would read it several times over at every job's start.
Fingerprint = dict[str, str] | None


def rollout_key(cfg: DictConfig, inputs: Fingerprint = None) -> str:
    return content_hash(
        {
            "env": plain(cfg.env.sim),
            "policy": plain(cfg.policy.agent),
            "inputs": input_fingerprint(cfg) if inputs is None else inputs,
            "n_traj": int(cfg.data.n_traj),
            "stride": int(cfg.data.get("stride", 1)),
            "seed": int(cfg.seed),
            # The batches (one random stream each) decide the content; the workers do not.
            "batch": int(cfg.data.rollout_batch),
            "scheme": ROLLOUT_SCHEME,
        }
    )


def _rollout_path(cfg: DictConfig, key: str) -> Path:
    return Path(cfg.paths.data) / "rollouts" / cfg.env.name / cfg.policy.name / f"seed{cfg.seed}-{key}.parquet"


def cell_key(cfg: DictConfig, variant: str = "", inputs: Fingerprint = None) -> str:
    """A hash of everything that decides the cell's result (not where it is logged)."""
    return content_hash(_cell_content(cfg, variant, inputs))


def pool_key(cfg: DictConfig, inputs: Fingerprint = None) -> str:
    """The cell key without the seed: cells that share it are repeats the report may pool."""
    content = _cell_content(cfg, "", inputs)
    del content["seed"]
    return content_hash(content)


def _cell_content(cfg: DictConfig, variant: str, inputs: Fingerprint) -> dict:
    return {
        "env": plain(cfg.env),
        "policy": plain(cfg.policy),
        "transform": cfg.transform.spec,
        "discriminator": {k: v for k, v in plain(cfg.discriminator).items() if k not in RUNTIME_ONLY},
        # Same data for any rollout_workers; folds=1 leaves the keys of single-split cells as they
        # were, and any other setting names the chained scheme (cells cross-fitted the old way differ).
        "data": {k: v for k, v in plain(cfg.data).items()
                 if k != "rollout_workers" and not (k == "folds" and v == 1) and not (k == "max_traj" and v is None)}
        | ({"crossfit": "chained"} if cfg.data.get("folds", 1) != 1 else {}),
        "verdict": plain(cfg.verdict),
        "trees": {k: v for k, v in plain(cfg.trees).items() if k != "num_threads"},
        "sensitivity": plain(cfg.sensitivity),
        # Whether a re-run follows decides nothing of the cell (re-runs have keys of their own); the confound rule does.
        "control": {k: v for k, v in plain(cfg.control).items() if k != "intervene"}
        | ({"confound_rule": CONFOUND_RULE} if cfg.control.initial_state else {}),
        "seed": int(cfg.seed),
        "inputs": input_fingerprint(cfg) if inputs is None else inputs,
        "variant": variant,
    } | ({"test": mode_of(cfg)} if mode_of(cfg) != OBSERVATIONAL else {})  # observational keys as before


def intervened_key(cfg: DictConfig, inputs: Fingerprint = None) -> str:
    """The ``@intervened`` re-run's key: the cell's content, tested interventionally."""
    return content_hash(_cell_content(cfg, INTERVENED_KEY, inputs) | {"test": INTERVENTIONAL})


def cell_name(cfg: DictConfig, variant: str = "") -> str:
    return run_name(str(cfg.env.name), str(cfg.policy.name), f"{cfg.transform.spec}{variant}", int(cfg.seed),
                    mode_of(cfg))


# ---------------------------------------------------------------------- resolution


def resolve_source(cfg: DictConfig, inputs: Fingerprint = None) -> Source:
    """Where a cell's trajectories come from: a simulated rollout, or recorded files."""
    inputs = input_fingerprint(cfg) if inputs is None else inputs
    schema = make_schema(cfg.env)
    if is_minari(cfg.env):
        return resolve_minari(cfg, inputs, schema, lambda key: _rollout_path(cfg, key))
    if cfg.env.get("path"):
        if cfg.policy.get("agent") is not None:
            raise SchemaError(f"env {cfg.env.name} replays recorded trajectories, so policy {cfg.policy.name!r} "
                              "would never run; use policy=recorded")
        t_column = cfg.env.get("t_column")
        id_column = cfg.env.get("traj_id_column", "traj_id")
        key = content_hash({"files": inputs, "columns": schema.columns, "t": t_column, "id": id_column})
        return DatasetSpec(
            env_name=str(cfg.env.name), policy_name=str(cfg.policy.name), files=tuple(dataset_files(cfg.env)),
            schema=schema, t_column=t_column, id_column=str(id_column), seed=int(cfg.seed), key=key,
            path=_rollout_path(cfg, key),
        )
    key = rollout_key(cfg, inputs)
    return RolloutSpec(
        system=system(cfg.env, cfg.policy), schema=schema, n_traj=int(cfg.data.n_traj), seed=int(cfg.seed),
        batch=int(cfg.data.rollout_batch), stride=int(cfg.data.get("stride", 1)),
        workers=int(cfg.data.get("rollout_workers", 1)), key=key, path=_rollout_path(cfg, key),
    )


def resolve_labels(cfg: DictConfig, source: Source, schema: Schema, transform: Transform,
                   mode: str = OBSERVATIONAL, under: str = "labelled") -> LabelSpec:
    """``under``: the folder of ``paths.data`` it goes in. A re-run's files go in ``reruns``, not
    in ``labelled``, which is the DVC transform stage's output: the sweep (its discriminate
    stage) makes them, only for the cells that read confounded."""
    fractions = {k: float(v) for k, v in cfg.data.splits.items()}
    intervention, base = None, source.key
    if mode != OBSERVATIONAL and isinstance(source, MinariSpec):
        # A dataset's cells re-simulate with the env and policy of the config, not of the data.
        recorded = recorded_system(cfg.env, cfg.policy)
        intervention = InterventionSpec(mode=mode, system=recorded, stride=1, batch=int(cfg.data.rollout_batch))
        base = content_hash([source.key, recorded.key])
    elif mode != OBSERVATIONAL:
        assert isinstance(source, RolloutSpec), "validate() refuses interventional tests on recorded data"
        intervention = InterventionSpec(mode=mode, system=source.system, stride=source.stride, batch=source.batch)
    key = labelled_key(base, schema, transform, int(cfg.seed), fractions, mode)
    safe = transform.spec.replace("+", "_then_")
    where = Path(cfg.paths.data) / under / cfg.env.name / cfg.policy.name / safe
    if mode != OBSERVATIONAL:
        where = where / mode
    return LabelSpec(transform=transform, schema=schema, seed=int(cfg.seed), splits=fractions, key=key,
                     path=where / f"seed{cfg.seed}-{key}.parquet", intervention=intervention)


def resolve_folds(cfg: DictConfig) -> tuple[int, float]:
    """``data.folds`` (``AUTO_FOLDS`` for ``auto``) and each fold's validation share."""
    folds = cfg.data.get("folds", 1)
    if folds == "auto":
        folds = AUTO_FOLDS
    elif isinstance(folds, bool) or not isinstance(folds, int) or folds < 1:
        raise ConfigError(f"data.folds must be `auto` or a whole number >= 1 (1: the single split), got {folds!r}")
    splits = cfg.data.splits
    return folds, float(splits.val) / (float(splits.train) + float(splits.val))


def resolve_tests(cfg: DictConfig) -> TestSpec:
    folds, fold_val = resolve_folds(cfg)
    return TestSpec(
        folds=folds,
        fold_val=fold_val,
        discriminator=DiscriminatorConfig(**plain(cfg.discriminator)),
        verdict=VerdictSpec(**{k: float(v) for k, v in plain(cfg.verdict).items()}),
        initial_state=bool(cfg.control.initial_state),
        seed=int(cfg.seed),
        mode=mode_of(cfg),
        trees=TreesConfig(**plain(cfg.trees)),
        control_cache=Path(cfg.paths.data) / "controls" / str(cfg.env.name) / str(cfg.policy.name),
    )


def resolve_sensitivity(cfg: DictConfig, source: Source, schema: Schema) -> SensitivitySpec:
    """The planted control runs on the source's identity labelling (the identity cell's file)."""
    sens = cfg.sensitivity
    rarities = tuple(float(r) for r in sens.rarities)
    if sens.enabled and (not rarities or any(not 0 < r < 1 for r in rarities)):
        raise SchemaError(f"sensitivity.rarities must be fractions in (0, 1), got {list(rarities)}")
    labels = resolve_labels(cfg, source, schema, parse_transform("identity", schema)) if sens.enabled else None
    return SensitivitySpec(enabled=bool(sens.enabled), rarities=rarities, required=float(sens.required),
                           labels=labels, directory=Path(cfg.paths.data) / "sensitivity" / cfg.env.name / cfg.policy.name)


def resolve_cell(cfg: DictConfig) -> CellSpec:
    """One cell's config as the typed spec its stages run on (validated), with its planned looks."""
    return with_looks(cfg, _resolve_one(cfg), _resolve_one)


def _resolve_one(cfg: DictConfig) -> CellSpec:
    schema, transform = validate(cfg)
    inputs = input_fingerprint(cfg)  # hashed once: every key below covers the same files
    source = resolve_source(cfg, inputs)
    intervened = intervenes(cfg)
    return CellSpec(
        env_name=str(cfg.env.name),
        policy_name=str(cfg.policy.name),
        transform=str(cfg.transform.spec),
        seed=int(cfg.seed),
        source=source,
        labels=resolve_labels(cfg, source, schema, transform, mode_of(cfg)),
        test=resolve_tests(cfg),
        sensitivity=resolve_sensitivity(cfg, source, schema),
        # An interventional test cannot be confounded, so it has nothing to match.
        matching=str(cfg.control.matching) if mode_of(cfg) == OBSERVATIONAL else "off",
        init_support=tuple(plain(cfg.env.get("init_support")) or ()),
        key=cell_key(cfg, inputs=inputs),
        matched_key=cell_key(cfg, MATCHED_KEY, inputs),
        # The same cell with class 1 re-simulated from the transformed starts (its @intervened re-run).
        intervened=resolve_labels(cfg, source, schema, transform, INTERVENTIONAL, "reruns") if intervened else None,
        intervened_key=intervened_key(cfg, inputs) if intervened else "",
        pool_key=pool_key(cfg, inputs),
        # Every setting that decides the cell, one param per leaf, so the UI can filter on it.
        params={k: v for group in ("env", "policy", "data", "control", "verdict", "discriminator", "trees",
                                   "sensitivity")
                for k, v in flatten(cfg[group], group).items()} | {"test.mode": mode_of(cfg)},
        config_yaml=OmegaConf.to_yaml(cfg, resolve=True),
    )
