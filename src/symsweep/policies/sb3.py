"""Any stable-baselines3 ``.zip`` as a batched policy, restored with the algorithm's ``load``.

A policy trained on normalised observations (``stages/train_policy``) has SB3's
``VecNormalize`` statistics beside it, as ``<name>.vecnormalize.pkl``; they are loaded with
``VecNormalize.load`` and applied to every batch, as RL Zoo does at evaluation.

A policy trained in a canonical frame (``train.canonical``, docs/canonical.md) has its group
file beside it, as ``<name>.canonical.yaml``: each batch is then brought to canonical form
before normalisation, and the actions are mapped back to the env's frame, exactly as the
training env's :class:`~symsweep.canonical.wrappers.CanonicalVecEnv` did.

Stochastic SB3 policies sample with torch's global generator, so before every batch the
policy reseeds torch from the rollout's own rng: the same seed gives the same actions.
The file's content hash is part of the rollout and cell keys (``symsweep.sweep.inputs.input_fingerprint``),
so retraining it (a new file) makes new rollouts and new cells, and nothing else.
"""

from __future__ import annotations

import functools
import logging
from pathlib import Path

import numpy as np
import torch

from symsweep.envs.base import BatchedSim
from symsweep.policies.base import Policy
from symsweep.util.errors import DataError
from symsweep.util.seeding import file_hash

log = logging.getLogger(__name__)

ALGOS = ("PPO", "SAC", "TD3", "A2C", "DDPG", "DQN")


def load_model(path: str | Path, algo: str = "auto"):
    # Lazy: rollout workers import this module for every policy, and only SB3 policies need SB3.
    import stable_baselines3 as sb3

    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: no such SB3 policy file; train one or fix policy.agent.path")
    announce_pickle(path)
    names = ALGOS if algo == "auto" else (algo.upper(),)
    errors = []
    for name in names:
        cls = getattr(sb3, name, None)
        if cls is None:
            raise DataError(f"policy.agent.algo {algo!r} is not a stable-baselines3 algorithm; use one of {', '.join(ALGOS)}")
        try:
            return cls.load(path, device="cpu")
        except Exception as e:  # SB3 raises many types for a zip of another algorithm
            errors.append(f"{name}: {type(e).__name__}")
    raise DataError(f"{path}: not a loadable stable-baselines3 policy ({'; '.join(errors)}); set policy.agent.algo")


def announce_pickle(path: Path) -> None:
    """Say, once per file and process, which policy file is unpickled and its content hash.

    SB3 zips and VecNormalize ``.pkl`` files are pickles: loading one runs whatever code it
    holds. The hash (the same one in every rollout's and cell's key) says exactly which file ran.
    """
    _announce(str(Path(path).resolve()), file_hash(path))


@functools.cache
def _announce(path: str, sha: str) -> None:
    log.info("loading %s (sha256 %s): a pickle, which runs code as it loads; use only files you trust", path, sha)


def normalizer_path(path: str | Path) -> Path:
    """Where SB3's observation statistics for the policy file ``path`` live, if it has any."""
    stem = Path(path).with_suffix("")
    return stem.with_name(stem.name + ".vecnormalize.pkl")


def canonical_path(path: str | Path) -> Path:
    """Where the group file of a policy trained in a canonical frame lives, if it has one."""
    stem = Path(path).with_suffix("")
    return stem.with_name(stem.name + ".canonical.yaml")


class SB3Policy(Policy):
    def __init__(self, sim: BatchedSim, path: str, algo: str = "auto", deterministic: bool = False) -> None:
        super().__init__(sim)
        self.path = Path(path)
        self.model = load_model(self.path, algo)
        self.deterministic = bool(deterministic)
        want = len(sim.state_columns)
        got = int(np.prod(self.model.observation_space.shape))
        if got != want:
            raise DataError(f"{self.path}: the policy expects observations of size {got}, the env gives {want}")
        self.normalizer = self._load_normalizer(normalizer_path(self.path))
        self.canon = self._load_canonical(canonical_path(self.path))

    def _load_canonical(self, path: Path):
        if not path.is_file():
            return None
        from symsweep.canonical.groupfile import load  # lazy, as in load_model
        from symsweep.canonical.rule import Canonicaliser

        log.info("%s acts in the canonical frame of %s", self.path, path)
        return Canonicaliser(load(path), self.sim.state_columns, self.sim.action_columns)

    def _load_normalizer(self, path: Path):
        if not path.is_file():
            return None
        # Lazy, as in load_model: only a policy with normalisation statistics needs SB3's VecEnvs.
        from stable_baselines3.common.vec_env import VecNormalize

        from symsweep.envs.vec_env import BatchedVecEnv

        announce_pickle(path)
        try:
            return VecNormalize.load(str(path), BatchedVecEnv(self.sim, 1))
        except (ValueError, AssertionError, EOFError, OSError) as e:
            raise DataError(f"{path}: cannot use these observation statistics with {self.path} ({e})") from e

    def act(self, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        torch.manual_seed(int(rng.integers(0, 2**31 - 1)))
        shape = (obs.shape[0], *self.model.observation_space.shape)
        G = None
        if self.canon is not None:
            obs, G = self.canon.canonicalise(obs)
        x = obs.reshape(shape).astype(np.float32)
        if self.normalizer is not None:
            x = self.normalizer.normalize_obs(x)
        action, _ = self.model.predict(x, deterministic=self.deterministic)
        action = np.asarray(action, dtype=np.float64).reshape(obs.shape[0], -1)
        if G is not None:
            space = self.model.action_space
            action = self.canon.to_env(G, action, space.low, space.high)
        return action
