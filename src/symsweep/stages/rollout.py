"""Stage 1: roll a policy out in a simulator and store the trajectories as Parquet.

The file is named by a hash of everything that determines its contents (the simulator and
policy configs, the content of any policy file, the number of trajectories and the seed), so every job
of a sweep that needs the same data finds the same file, and a changed policy file makes a
new one. A file lock makes sure that only one of several concurrent jobs writes it.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from symsweep.envs.base import BatchedSim
from symsweep.errors import SchemaError
from symsweep.policies.base import Policy
from symsweep.progress import progress_bar
from symsweep.schema import Schema
from symsweep.seeding import content_hash, rng_for
from symsweep.store import file_lock, read_trajectories, write_trajectories
from symsweep.systems import (
    check_columns,
    dataset_files,
    input_fingerprint,
    make_policy,
    make_schema,
    make_sim,
    plain,
)
from symsweep.trajectories import Trajectories

log = logging.getLogger(__name__)


def simulate(
    sim: BatchedSim, policy: Policy, n_traj: int, rng: np.random.Generator, batch: int = 4096, stride: int = 1
) -> Trajectories:
    """Run ``n_traj`` episodes in batches; rows for each trajectory are contiguous.

    Episodes that terminate early simply stop contributing rows, so trajectories may have
    different lengths. ``stride`` keeps every k-th step: the simulator and the policy still run
    at full rate, but long episodes (the UAV's 600 control steps) reach the discriminator at a
    length it can train on.
    """
    cols = sim.state_columns + sim.action_columns
    batch = min(batch, sim.max_batch or batch)
    parts: list[np.ndarray] = []
    ids: list[np.ndarray] = []
    steps: list[np.ndarray] = []
    with progress_bar() as bar:
        task = bar.add_task("rollout", total=n_traj)
        for start in range(0, n_traj, batch):
            n = min(batch, n_traj - start)
            state = sim.reset(n, rng)
            # Time-major buffers: each step writes one contiguous block.
            rows = np.empty((sim.horizon, n, len(cols)), dtype=np.float32)
            alive = np.zeros((sim.horizon, n), dtype=bool)
            live = np.ones(n, dtype=bool)
            n_obs = len(sim.state_columns)
            for t in range(sim.horizon):
                obs = sim.observe(state)
                act = policy.act(obs, rng)
                rows[t, :, :n_obs] = obs
                rows[t, :, n_obs:] = act
                alive[t] = live
                state = sim.step(state, act)
                live = live & ~sim.done(state)
                if not live.any():
                    break
            alive[np.arange(sim.horizon) % stride != 0] = False
            keep = alive.T  # trajectory-major, so each trajectory's rows come out contiguous
            parts.append(rows.transpose(1, 0, 2)[keep])
            ids.append(np.repeat(np.arange(start, start + n), keep.sum(axis=1)))
            steps.append(np.nonzero(keep)[1])
            bar.update(task, advance=n)
    flat = np.concatenate(parts)
    return Trajectories(
        traj_id=np.concatenate(ids).astype(np.int64),
        t=(np.concatenate(steps) * sim.dt).astype(np.float32),
        columns={c: flat[:, j] for j, c in enumerate(cols)},
    )


def rollout_key(cfg: DictConfig) -> str:
    return content_hash(
        {
            "env": plain(cfg.env.sim),
            "policy": plain(cfg.policy.agent),
            "inputs": input_fingerprint(cfg),
            "n_traj": int(cfg.data.n_traj),
            "stride": int(cfg.data.get("stride", 1)),
            "seed": int(cfg.seed),
        }
    )


def rollout_path(cfg: DictConfig, key: str) -> Path:
    return Path(cfg.paths.data) / "rollouts" / cfg.env.name / cfg.policy.name / f"seed{cfg.seed}-{key}.parquet"


def ensure_rollout(cfg: DictConfig) -> tuple[Path, str]:
    """The rollout file for this config, made if missing; returns (path, content key)."""
    schema = make_schema(cfg.env)
    if cfg.env.get("path"):
        if cfg.policy.get("agent") is not None:
            raise SchemaError(
                f"env {cfg.env.name} replays recorded trajectories, so policy {cfg.policy.name!r} would never run; "
                "use policy=recorded"
            )
        return import_dataset(cfg, schema)
    sim = make_sim(cfg.env)
    check_columns(schema, sim.state_columns + sim.action_columns, f"env {cfg.env.name}")
    key = rollout_key(cfg)
    path = rollout_path(cfg, key)
    with file_lock(path):
        if path.exists():
            log.info("rollout cached: %s", path)
            return path, key
        policy = make_policy(cfg.policy, sim)  # only now: loading a policy file can be slow
        trajs = simulate(sim, policy, int(cfg.data.n_traj), rng_for(cfg.seed, "rollout"), int(cfg.data.rollout_batch),
                         int(cfg.data.get("stride", 1)))
        trajs.meta = {
            "kind": "rollout",
            "env": cfg.env.name,
            "policy": cfg.policy.name,
            "seed": int(cfg.seed),
            "config_hash": key,
            "schema": schema.to_dict(),
            "state_columns": list(sim.state_columns),
            "action_columns": list(sim.action_columns),
        }
        write_trajectories(path, trajs)
        log.info("rollout written: %s (%d trajectories)", path, trajs.n_traj)
    return path, key


def import_dataset(cfg: DictConfig, schema: Schema) -> tuple[Path, str]:
    """Validate trajectories recorded elsewhere and store them in symsweep's own layout.

    Every file is checked by the same reader as symsweep's own rollouts (missing columns,
    types, NaN, empty files), and several files are joined with fresh trajectory ids.
    """
    files = dataset_files(cfg.env)
    t_column = cfg.env.get("t_column")
    id_column = cfg.env.get("traj_id_column", "traj_id")
    key = content_hash({"files": input_fingerprint(cfg), "columns": schema.columns, "t": t_column, "id": id_column})
    path = rollout_path(cfg, key)
    with file_lock(path):
        if path.exists():
            log.info("dataset cached: %s", path)
            return path, key
        parts = [read_trajectories(f, schema.columns, t_column=t_column, traj_id_column=id_column) for f in files]
        for f, part in zip(files, parts, strict=True):
            schema.check_values(part.columns, str(f))
        offsets = np.cumsum([0] + [p.n_traj for p in parts[:-1]])
        trajs = Trajectories(
            traj_id=np.concatenate([p.row_traj + o for p, o in zip(parts, offsets, strict=True)]).astype(np.int64),
            t=np.concatenate([p.t for p in parts]),
            columns={c: np.concatenate([p.columns[c] for p in parts]) for c in schema.columns},
            meta={"kind": "imported", "env": cfg.env.name, "policy": cfg.policy.name, "seed": int(cfg.seed),
                  "config_hash": key, "schema": schema.to_dict(), "sources": [str(f) for f in files]},
        )
        write_trajectories(path, trajs)
        log.info("dataset imported: %s (%d trajectories from %d file(s))", path, trajs.n_traj, len(files))
    return path, key


def main(argv: list[str]) -> int:
    """DVC entry point: make every rollout that the experiment's sweep grid needs."""
    from symsweep.sweep import expand

    made = {ensure_rollout(cfg)[0] for cfg in expand(argv)}
    for path in sorted(made):
        print(f"rollout: {path}")
    return 0
