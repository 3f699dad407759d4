"""Stage 0: train a policy with stable-baselines3 on a symsweep simulator, to an SB3 ``.zip``.

The simulator is the very one the rollouts use, wrapped as a ``VecEnv``
(:class:`~symsweep.envs.vec_env.BatchedVecEnv`), so the trained policy sees the physics it is
later tested on. Observations are normalised with SB3's ``VecNormalize``: its statistics are
saved beside the policy as ``<name>.vecnormalize.pkl`` (the RL Zoo convention), and
:class:`~symsweep.policies.sb3.SB3Policy` applies them when it acts.

A recipe (``conf/train/<name>.yaml``) fixes the algorithm, its hyperparameters and the budget;
it carries its own ``seed`` (a sweep's seed repeats the discriminator, not the policy), and
its hash is written to ``<name>.json`` with the training record, so a rerun with an unchanged
recipe is a no-op and a changed one retrains. The budget is ``total_timesteps``; ``max_minutes``
of wall time is a safety cap, and when it fires the policy depends on how busy the machine was,
so it is logged as a warning and recorded (``stopped_by``). The record also holds what says
whether two trainings should match: the steps, the torch and SB3 versions and the thread count.

``train.canonical`` names a group file: the policy is then trained in its canonical frame
(:class:`~symsweep.canonical.wrappers.CanonicalVecEnv`, inside the normalisation), and the group
file is copied beside the policy as ``<name>.canonical.yaml``, where
:class:`~symsweep.policies.sb3.SB3Policy` finds it (docs/canonical.md).

    python -m symsweep.train +train=uav_rl
"""

from __future__ import annotations

import copy
import json
import logging
import time
from collections import defaultdict, deque
from pathlib import Path
from typing import Any

import numpy as np
import stable_baselines3 as sb3
import torch
from hydra.utils import get_class
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.utils import set_random_seed
from stable_baselines3.common.vec_env import VecNormalize

from symsweep.data.cache import cached_output
from symsweep.data.store import atomic_path
from symsweep.envs.vec_env import BatchedVecEnv
from symsweep.policies.sb3 import canonical_path, normalizer_path
from symsweep.stages.pretrain import pretrain
from symsweep.stages.spec import TrainSpec
from symsweep.util.errors import SchemaError
from symsweep.util.seeding import derive_seed, file_hash

log = logging.getLogger(__name__)


def policy_files(zip_path: Path) -> tuple[Path, Path, Path]:
    """The policy, its observation-normalisation statistics, and its training record."""
    zip_path = Path(zip_path)
    return zip_path, normalizer_path(zip_path), zip_path.with_suffix(".json")


def train_policy(spec: TrainSpec) -> Path:
    """Train ``spec`` unless its policy file is up to date; returns the policy's path."""
    out, norm_path, record_path = policy_files(spec.out)

    def is_current(path: Path) -> bool:
        if spec.force or not out.exists():
            return False
        record = json.loads(path.read_text())
        current = record.get("recipe_key") == spec.key and record.get("sha") == file_hash(out)
        if current:
            log.info("policy up to date: %s (recipe %s)", out, spec.key)
        return current

    def build(tmp: Path) -> None:
        record = _train(spec, out, norm_path)
        record["recipe_key"] = spec.key
        record["sha"] = file_hash(out)
        tmp.write_text(json.dumps(record, indent=2))
        log.info("policy written: %s (%d steps in %.0f s)", out, record["timesteps"], record["seconds"])

    # The record is written last, so it exists only beside a finished policy.
    cached_output(record_path, build, f"policy {out.name} record", is_current)
    return out


def _train(spec: TrainSpec, out: Path, norm_path: Path) -> dict[str, Any]:
    algo = getattr(sb3, spec.algo.upper(), None)
    if algo is None:
        raise SchemaError(f"train.algo {spec.algo!r} is not a stable-baselines3 algorithm (PPO, SAC, TD3, A2C, ...)")
    seed = derive_seed(spec.seed, "train", spec.name) % (2**31)
    torch.set_num_threads(spec.num_threads)
    set_random_seed(seed)
    sim = spec.make_sim()
    gamma = float(spec.hyperparams.get("gamma", 0.99))
    base = BatchedVecEnv(sim, spec.n_envs, seed=seed)
    if spec.canonical is not None:
        from symsweep.canonical.wrappers import CanonicalVecEnv

        base = CanonicalVecEnv(base, spec.canonical)  # inside VecNormalize: it must see raw states
    venv = VecNormalize(base, norm_obs=spec.normalize_obs, norm_reward=spec.normalize_reward, gamma=gamma)
    model = algo(spec.policy, venv, seed=seed, device="cpu", verbose=0, **_hyperparams(spec.hyperparams))
    # The curve is kept in the policy's record (Budget below), so SB3's logger writes nothing;
    # its default would still make an empty /tmp/SB3-<date> directory for every training.
    model.set_logger(Logger(folder=None, output_formats=[]))
    t_start = time.perf_counter()  # the wall-time budget covers pretraining too
    cloned: dict[str, Any] | None = None
    if spec.pretrain is not None:
        demo_sim = spec.make_sim()  # its own clients: the VecEnv's copies stay as they are
        try:
            cloned = pretrain(model, venv, demo_sim, spec.pretrain, seed, gamma)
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
            self.next_log = spec.log_every
            self.curve: list[dict[str, float]] = []  # the logged points, kept in the record for plots

        def _on_step(self) -> bool:
            self.returns += venv.get_original_reward()
            for i, done in enumerate(self.locals["dones"]):
                if done:
                    self.rewards.append(float(self.returns[i]))
                    self.returns[i] = 0.0
                    for k, v in self.locals["infos"][i].get("episode_metrics", {}).items():
                        self.metrics[k].append(v)
            if self.num_timesteps >= self.next_log:
                self.next_log += spec.log_every
                log.info("train %s: %d steps, %.0f s, %s", spec.name, self.num_timesteps, self.elapsed(), self.summary())
                self.curve.append(self.point())
            return self.elapsed() < 60.0 * spec.max_minutes

        def elapsed(self) -> float:
            return time.perf_counter() - self.t0

        def point(self) -> dict[str, float | None]:
            means = {k: float(np.mean(v)) for k, v in self.metrics.items()}
            ret = float(np.mean(self.rewards)) if self.rewards else None
            return {"steps": int(self.num_timesteps), "seconds": round(self.elapsed(), 1), "return": ret, **means}

        def summary(self) -> str:
            parts = [f"return {np.mean(self.rewards):.2f}"] if self.rewards else []
            return ", ".join(parts + [f"{k} {np.mean(v):.3f}" for k, v in self.metrics.items()])

    budget = Budget()
    model.learn(total_timesteps=spec.total_timesteps, callback=budget, progress_bar=False)
    with atomic_path(out) as tmp:
        model.save(tmp.with_suffix(".zip"))  # SB3 appends .zip to a path without it
        tmp.with_suffix(".zip").replace(tmp)
    with atomic_path(norm_path) as tmp:
        venv.save(tmp)
    group = canonical_path(out)
    if spec.canonical is not None:
        with atomic_path(group) as tmp:
            tmp.write_bytes(Path(spec.canonical).read_bytes())
    elif group.exists():
        group.unlink()  # an earlier canonical training's group does not belong to this policy
    capped = model.num_timesteps < spec.total_timesteps
    if capped:
        log.warning("train %s: the wall-time cap (max_minutes=%g) stopped training at %d of %d steps; this policy "
                    "depends on the machine's load, and another training of the recipe will differ", spec.name,
                    spec.max_minutes, model.num_timesteps, spec.total_timesteps)
    return {
        "algo": spec.algo.upper(),
        "timesteps": int(model.num_timesteps),
        "total_timesteps": spec.total_timesteps,
        "seconds": round(budget.elapsed(), 1),
        "stopped_by": "max_minutes" if capped else "total_timesteps",
        "torch": torch.__version__,
        "stable_baselines3": sb3.__version__,
        "num_threads": spec.num_threads,
        "canonical": None if spec.canonical is None else {"group": str(spec.canonical),
                                                          "sha": file_hash(spec.canonical)},
        "last_episodes": {"return": float(np.mean(budget.rewards)) if budget.rewards else None,
                          **{k: float(np.mean(v)) for k, v in budget.metrics.items()}},
        "curve": budget.curve,  # every log_every steps: the running means of the last 500 episodes
        **({"pretrain": cloned} if cloned is not None else {}),
    }


def _hyperparams(configured: dict[str, Any]) -> dict[str, Any]:
    """The algorithm's keyword arguments, with class names in ``policy_kwargs`` imported.

    YAML can only name a class, so ``features_extractor_class: symsweep.policies.extractors.X``
    is a dotted path here and a class for SB3 (which pickles it into the saved ``.zip``).
    """
    hp = copy.deepcopy(configured)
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
