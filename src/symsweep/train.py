"""``python -m symsweep.train +train=<recipe> [overrides]``: train a policy (see stages/train_policy).

This is the train stage's edge: a recipe's config (``conf/train/<name>.yaml``) becomes a
:class:`~symsweep.stages.spec.TrainSpec` here, and nowhere below. It also trains, before a sweep
starts, the policies a sweep's cells name by recipe but that are missing.
"""

from __future__ import annotations

import logging
import sys
from concurrent.futures import ProcessPoolExecutor
from functools import partial
from multiprocessing import get_context
from pathlib import Path

from hydra import compose
from omegaconf import DictConfig

from symsweep.stages.spec import PretrainSpec, TrainSpec
from symsweep.stages.train_policy import policy_files, train_policy
from symsweep.sweep.grid import config_dir, hydra_context
from symsweep.sweep.systems import build_policy, build_sim
from symsweep.util.cli import run
from symsweep.util.containers import plain
from symsweep.util.errors import SchemaError
from symsweep.util.seeding import content_hash, file_hash

log = logging.getLogger(__name__)


def recipe_key(cfg: DictConfig) -> str:
    """A hash of the simulator and the recipe, less what does not change the policy."""
    ignored = ("force", "log_every", "num_threads")
    key: dict = {"env": plain(cfg.env.sim), "train": {k: v for k, v in plain(cfg.train).items() if k not in ignored}}
    path = group_path(cfg.train)
    if path is not None:  # the group file's content, not only its name, decides the policy
        key["canonical_sha"] = file_hash(path) if path.is_file() else None
    return content_hash(key)


def group_path(tc: DictConfig) -> Path | None:
    """The group file ``train.canonical`` names: a name from conf/groups/ (``uav_o2``), or a
    path to any group.yaml (``outputs/<experiment>/<env>/<policy>/group.yaml``)."""
    name = tc.get("canonical")
    if not name:
        return None
    if "/" not in str(name) and not str(name).endswith((".yaml", ".yml")):
        return config_dir() / "groups" / f"{name}.yaml"
    return Path(name)


def resolve_training(cfg: DictConfig) -> TrainSpec:
    """The recipe ``cfg.train`` as the typed spec the train stage runs on."""
    if cfg.get("train") is None:
        raise SchemaError("no training recipe selected; pick one with +train=<name> (see conf/train/)")
    tc = cfg.train
    pc = tc.get("pretrain")
    canonical = group_path(tc)
    if canonical is not None:
        from symsweep.canonical.groupfile import load

        load(canonical)  # a bad group file fails here, before any simulator starts
        if pc is not None:
            raise SchemaError("train.canonical with train.pretrain: cloning a demonstrator into a canonical frame is "
                              "not supported; drop one of them")
    pretrain = None if pc is None else PretrainSpec(
        make_expert=partial(build_policy, plain(pc.expert)),
        episodes=int(pc.episodes),
        exec_noise=float(pc.exec_noise),
        epochs=int(pc.epochs),
        batch_size=int(pc.batch_size),
        lr=float(pc.lr),
        value_weight=float(pc.value_weight),
        log_std=float(pc.log_std),
    )
    return TrainSpec(
        name=str(tc.name),
        make_sim=partial(build_sim, plain(cfg.env.sim)),
        algo=str(tc.algo),
        policy=str(tc.policy),
        hyperparams=plain(tc.hyperparams),
        n_envs=int(tc.n_envs),
        normalize_obs=bool(tc.normalize.obs),
        normalize_reward=bool(tc.normalize.reward),
        total_timesteps=int(tc.total_timesteps),
        max_minutes=float(tc.max_minutes),
        log_every=int(tc.log_every),
        seed=int(tc.seed),
        num_threads=int(tc.get("num_threads", 1)),
        force=bool(tc.get("force")),
        pretrain=pretrain,
        out=Path(cfg.paths.data) / "policies" / f"{tc.name}.zip",
        key=recipe_key(cfg),
        canonical=canonical,
    )


def train_from_config(cfg: DictConfig) -> Path:
    """Train the recipe ``cfg.train`` unless its policy file is up to date; returns its path."""
    return train_policy(resolve_training(cfg))


def ensure_policies(cfgs: list[DictConfig]) -> None:
    """Train, before a sweep starts, every policy its cells name by recipe but that is missing.

    A policy config with ``train: <recipe>`` says which recipe makes its file; an existing file
    is used as it is (it may be the user's own), so a sweep never retrains behind one's back.
    Missing policies train side by side, one process each (``policy_training.workers`` at a
    time): a training run uses one core, and the pusher's two policies then take the time of
    one. ``policy_training.overrides`` are applied to every recipe (a smoke test's tiny budget).
    """
    todo: dict[str, TrainSpec] = {}
    for cfg in cfgs:
        recipe, agent = cfg.policy.get("train"), cfg.policy.get("agent")
        if not recipe or agent is None or Path(agent.path).exists() or str(agent.path) in todo:
            continue
        extra = list(cfg.policy_training.overrides)
        spec = resolve_training(compose("config", overrides=[f"+train={recipe}", f"paths.data={cfg.paths.data}", *extra]))
        made = policy_files(spec.out)[0]
        if made.resolve() != Path(agent.path).resolve():
            raise SchemaError(f"policy {cfg.policy.name}: recipe {recipe!r} writes {made}, not {agent.path}")
        log.info("policy %s is missing: training it with recipe %s first", agent.path, recipe)
        todo[str(agent.path)] = spec
    workers = int(cfgs[0].policy_training.workers) if cfgs else 1
    if len(todo) == 1 or workers <= 1:
        for spec in todo.values():
            train_policy(spec)
    elif todo:
        with ProcessPoolExecutor(min(workers, len(todo)), mp_context=get_context("spawn")) as pool:
            for path in pool.map(_train_in_worker, todo.values()):
                log.info("policy trained: %s", path)


def _train_in_worker(spec: TrainSpec) -> Path:
    """Process-pool entry: a spawned worker has no logging set up of its own."""
    logging.basicConfig(level=logging.INFO, format="[%(asctime)s][%(name)s][%(levelname)s] - %(message)s")
    return train_policy(spec)


def main(argv: list[str]) -> int:
    """Command-line (and DVC) entry point: ``+train=<recipe>`` plus any overrides."""
    with hydra_context():
        cfg = compose("config", overrides=list(argv))
    print(f"policy: {train_from_config(cfg)}")
    return 0


if __name__ == "__main__":
    run(main, sys.argv[1:])
