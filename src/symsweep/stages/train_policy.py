"""Stage 0: train a policy with stable-baselines3 on a symsweep simulator, to an SB3 ``.zip``.

The simulator is the very one the rollouts use, wrapped as a ``VecEnv``
(:class:`~symsweep.envs.vec_env.BatchedVecEnv`), so the trained policy sees the physics it is
later tested on. Observations are normalised with SB3's ``VecNormalize``: its statistics are
saved beside the policy as ``<name>.vecnormalize.pkl`` (the RL Zoo convention), and
:class:`~symsweep.policies.sb3.SB3Policy` applies them when it acts.

A recipe (``conf/train/<name>.yaml``) fixes the algorithm, its hyperparameters and the budget;
it carries its own ``seed`` (a sweep's seed repeats the discriminator, not the policy), and
its hash is written to ``<name>.json`` with the training record, so a rerun with an unchanged
recipe is a no-op and a changed one retrains. The budget has two limits: ``total_timesteps``,
and ``max_minutes`` of wall time, whichever comes first.

    python -m symsweep.train +train=uav_rl
"""

from __future__ import annotations

import json
import logging
import time
from collections import defaultdict, deque
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from symsweep.errors import SchemaError
from symsweep.policies.sb3 import normalizer_path
from symsweep.seeding import content_hash, derive_seed, file_hash
from symsweep.store import atomic_path, file_lock
from symsweep.systems import make_sim, plain

log = logging.getLogger(__name__)

def policy_files(zip_path: Path) -> tuple[Path, Path, Path]:
    """The policy, its observation-normalisation statistics, and its training record."""
    zip_path = Path(zip_path)
    return zip_path, normalizer_path(zip_path), zip_path.with_suffix(".json")


def recipe_key(cfg: DictConfig) -> str:
    return content_hash({"env": plain(cfg.env.sim), "train": {k: v for k, v in plain(cfg.train).items()
                                                               if k not in ("force", "log_every", "num_threads")},
                         })


def train_policy(cfg: DictConfig) -> Path:
    """Train the recipe ``cfg.train`` unless its policy file is up to date; returns its path."""
    if cfg.get("train") is None:
        raise SchemaError("no training recipe selected; pick one with +train=<name> (see conf/train/)")
    tc = cfg.train
    out, norm_path, record_path = policy_files(Path(cfg.paths.data) / "policies" / f"{tc.name}.zip")
    key = recipe_key(cfg)
    with file_lock(out):
        if not tc.get("force") and out.exists() and record_path.exists():
            record = json.loads(record_path.read_text())
            if record.get("recipe_key") == key and record.get("sha") == file_hash(out):
                log.info("policy up to date: %s (recipe %s)", out, key)
                return out
        record = _train(cfg, out, norm_path)
        record["recipe_key"] = key
        record["sha"] = file_hash(out)
        with atomic_path(record_path) as tmp:
            tmp.write_text(json.dumps(record, indent=2))
    log.info("policy written: %s (%d steps in %.0f s)", out, record["timesteps"], record["seconds"])
    return out


def _train(cfg: DictConfig, out: Path, norm_path: Path) -> dict[str, Any]:
    import stable_baselines3 as sb3
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecNormalize

    from symsweep.envs.vec_env import BatchedVecEnv

    tc = cfg.train
    algo = getattr(sb3, str(tc.algo).upper(), None)
    if algo is None:
        raise SchemaError(f"train.algo {tc.algo!r} is not a stable-baselines3 algorithm (PPO, SAC, TD3, A2C, ...)")
    seed = derive_seed(int(tc.seed), "train", str(tc.name)) % (2**31)
    torch.set_num_threads(int(tc.get("num_threads", 1)))
    set_random_seed(seed)
    sim = make_sim(cfg.env)
    gamma = float(plain(tc.hyperparams).get("gamma", 0.99))
    venv = VecNormalize(BatchedVecEnv(sim, int(tc.n_envs), seed=seed), norm_obs=bool(tc.normalize.obs),
                        norm_reward=bool(tc.normalize.reward), gamma=gamma)
    model = algo(str(tc.policy), venv, seed=seed, device="cpu", verbose=0, **_hyperparams(tc))
    t_start = time.perf_counter()  # the wall-time budget covers pretraining too
    cloned: dict[str, Any] | None = None
    if tc.get("pretrain") is not None:
        from symsweep.stages.pretrain import pretrain

        demo_sim = make_sim(cfg.env)  # its own clients: the VecEnv's copies stay as they are
        try:
            cloned = pretrain(model, venv, demo_sim, tc.pretrain, seed, gamma)
        finally:
            if hasattr(demo_sim, "close"):
                demo_sim.close()

    class Budget(BaseCallback):
        """Stops at ``max_minutes`` and logs episode reward and task metrics as it goes."""

        def __init__(self) -> None:
            super().__init__()
            self.t0 = t_start
            self.rewards: deque[float] = deque(maxlen=500)
            self.metrics: defaultdict[str, deque[float]] = defaultdict(lambda: deque(maxlen=500))
            self.returns = np.zeros(venv.num_envs)
            self.next_log = int(tc.log_every)

        def _on_step(self) -> bool:
            self.returns += venv.get_original_reward()
            for i, done in enumerate(self.locals["dones"]):
                if done:
                    self.rewards.append(float(self.returns[i]))
                    self.returns[i] = 0.0
                    for k, v in self.locals["infos"][i].get("episode_metrics", {}).items():
                        self.metrics[k].append(v)
            if self.num_timesteps >= self.next_log:
                self.next_log += int(tc.log_every)
                log.info("train %s: %d steps, %.0f s, %s", tc.name, self.num_timesteps, self.elapsed(), self.summary())
            return self.elapsed() < 60.0 * float(tc.max_minutes)

        def elapsed(self) -> float:
            return time.perf_counter() - self.t0

        def summary(self) -> str:
            parts = [f"return {np.mean(self.rewards):.2f}"] if self.rewards else []
            return ", ".join(parts + [f"{k} {np.mean(v):.3f}" for k, v in self.metrics.items()])

    budget = Budget()
    model.learn(total_timesteps=int(tc.total_timesteps), callback=budget, progress_bar=False)
    with atomic_path(out) as tmp:
        model.save(tmp.with_suffix(".zip"))  # SB3 appends .zip to a path without it
        tmp.with_suffix(".zip").replace(tmp)
    with atomic_path(norm_path) as tmp:
        venv.save(tmp)
    return {
        "algo": str(tc.algo).upper(),
        "timesteps": int(model.num_timesteps),
        "seconds": round(budget.elapsed(), 1),
        "stopped_by": "max_minutes" if model.num_timesteps < int(tc.total_timesteps) else "total_timesteps",
        "last_episodes": {"return": float(np.mean(budget.rewards)) if budget.rewards else None,
                          **{k: float(np.mean(v)) for k, v in budget.metrics.items()}},
        **({"pretrain": cloned} if cloned is not None else {}),
    }


def _hyperparams(tc: DictConfig) -> dict[str, Any]:
    """The algorithm's keyword arguments, with class names in ``policy_kwargs`` imported.

    YAML can only name a class, so ``features_extractor_class: symsweep.policies.features.X``
    is a dotted path here and a class for SB3 (which pickles it into the saved ``.zip``).
    """
    from hydra.utils import get_class

    hp = plain(tc.hyperparams)
    pk = dict(hp.get("policy_kwargs") or {})
    for key in ("features_extractor_class", "activation_fn"):
        if isinstance(pk.get(key), str):
            try:
                pk[key] = get_class(pk[key])
            except Exception as e:
                raise SchemaError(f"train.hyperparams.policy_kwargs.{key}: cannot import {pk[key]!r} ({e})") from e
    if pk:
        hp["policy_kwargs"] = pk
    return hp


def ensure_policies(cfgs: list[DictConfig]) -> None:
    """Train, before a sweep starts, every policy its cells name by recipe but that is missing.

    A policy config with ``train: <recipe>`` says which recipe makes its file; an existing file
    is used as it is (it may be the user's own), so a sweep never retrains behind one's back.
    Missing policies train side by side, one process each (``policy_training.workers`` at a
    time): a training run uses one core, and the pusher's two policies then take the time of
    one. ``policy_training.overrides`` are applied to every recipe (a smoke test's tiny budget).
    """
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import get_context

    from hydra import compose

    todo: dict[str, DictConfig] = {}
    for cfg in cfgs:
        recipe, agent = cfg.policy.get("train"), cfg.policy.get("agent")
        if not recipe or agent is None or Path(agent.path).exists() or str(agent.path) in todo:
            continue
        extra = list(cfg.policy_training.overrides)
        train_cfg = compose("config", overrides=[f"+train={recipe}", f"paths.data={cfg.paths.data}", *extra])
        made = policy_files(Path(train_cfg.paths.data) / "policies" / f"{train_cfg.train.name}.zip")[0]
        if made.resolve() != Path(agent.path).resolve():
            raise SchemaError(f"policy {cfg.policy.name}: recipe {recipe!r} writes {made}, not {agent.path}")
        log.info("policy %s is missing: training it with recipe %s first", agent.path, recipe)
        todo[str(agent.path)] = train_cfg
    workers = int(cfgs[0].policy_training.workers) if cfgs else 1
    if len(todo) == 1 or workers <= 1:
        for train_cfg in todo.values():
            train_policy(train_cfg)
    elif todo:
        with ProcessPoolExecutor(min(workers, len(todo)), mp_context=get_context("spawn")) as pool:
            for path in pool.map(_train_container, [OmegaConf.to_container(c, resolve=True) for c in todo.values()]):
                log.info("policy trained: %s", path)


def _train_container(cfg: dict) -> Path:
    """Process-pool entry: configs travel as plain containers."""
    import logging as _logging

    _logging.basicConfig(level=_logging.INFO, format="[%(asctime)s][%(name)s][%(levelname)s] - %(message)s")
    return train_policy(OmegaConf.create(cfg))


def main(argv: list[str]) -> int:
    """DVC / command-line entry point: ``+train=<recipe>`` plus any overrides."""
    from hydra import compose

    from symsweep.sweep import hydra_context

    with hydra_context():
        cfg = compose("config", overrides=list(argv))
    print(f"policy: {train_policy(cfg)}")
    return 0
