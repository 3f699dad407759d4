"""Stage 1: roll a policy out in a simulator and store the trajectories as Parquet.

The file is named by a hash of everything that determines its contents (the simulator and
policy configs, the content of any policy file, the number of trajectories, the batch size and
the seed; not the number of worker processes), so every job of a sweep that needs the same
data finds the same file, and a changed policy file makes a new one. A file lock makes sure
that only one of several concurrent jobs writes it.

A rollout is cut into batches of at most ``data.rollout_batch`` copies (as equal as possible),
and batch ``b`` draws every random number from its own stream, ``rng_for(seed, "rollout",
str(b))``. So the batches can run in any process, in any order: ``data.rollout_workers``
processes share them out, and the file is byte-identical for every number of workers.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import sys
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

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

#: Bumped whenever the same config would give different trajectories (part of the cache key).
#: 2: batches of equal size, each with its own random stream (so they can run in parallel).
ROLLOUT_SCHEME = 2

#: An rng for a whole rollout (its batches draw from it in turn), or one per batch: ``rng(b)``.
RngSource = np.random.Generator | Callable[[int], np.random.Generator]


@dataclass
class Rollout:
    """A rollout's trajectories and, per trajectory, the task measures where its episode ended."""

    trajs: Trajectories
    #: ``sim.episode_metrics`` of each copy at the step its episode ended (the first step
    #: ``sim.done`` was true, else the horizon): name -> (n_traj,) float64, in traj_id order.
    #: Empty for a simulator without a task.
    episode_metrics: dict[str, np.ndarray] = field(default_factory=dict)
    #: the process that ran each batch, in batch order (to see the work was shared out)
    batch_pids: list[int] = field(default_factory=list)


@dataclass
class _Batch:
    """One batch's share of a rollout, in a form that is cheap to send between processes.

    A trajectory's rows are its recorded steps 0, stride, 2 stride, ... (a copy that is done
    stays done), so its length says which steps they are.
    """

    block: np.ndarray | _Shared  # (n_columns, rows) float32; each trajectory's rows contiguous
    lengths: np.ndarray  # (n,) int64: rows per trajectory
    metrics: dict[str, np.ndarray]  # name -> (n,)
    pid: int


@dataclass
class _Shared:
    """An array in a named shared-memory block: what a worker hands back instead of pickling
    (and piping) tens of megabytes. The receiver copies it out once and unlinks it."""

    name: str
    shape: tuple[int, ...]
    dtype: str

    @staticmethod
    def fits(nbytes: int) -> bool:
        """Whether a block fits (with room to spare) where POSIX shared memory lives, if known."""
        try:
            st = os.statvfs("/dev/shm")
        except OSError:
            return sys.platform != "linux"
        return st.f_bavail * st.f_frsize > 4 * nbytes + (64 << 20)

    @classmethod
    def empty(cls, shape: tuple[int, ...], dtype) -> tuple[_Shared, np.ndarray, Any]:
        from multiprocessing import shared_memory

        dtype = np.dtype(dtype)
        shm = shared_memory.SharedMemory(
            create=True, size=max(1, int(np.prod(shape)) * dtype.itemsize)
        )
        return cls(shm.name, tuple(shape), dtype.str), np.ndarray(shape, dtype, buffer=shm.buf), shm

    @contextlib.contextmanager
    def opened(self, unlink: bool = True) -> Iterator[np.ndarray]:
        """The array, valid inside the block only (then the memory is unmapped, and unlinked)."""
        from multiprocessing import shared_memory

        shm = shared_memory.SharedMemory(name=self.name)
        try:
            yield np.ndarray(self.shape, np.dtype(self.dtype), buffer=shm.buf)
        finally:
            shm.close()
            if unlink:
                shm.unlink()


def batch_sizes(n_traj: int, batch: int) -> list[int]:
    """``n_traj`` cut into ``ceil(n_traj / batch)`` batches of as equal sizes as possible.

    Equal batches keep parallel workers evenly loaded (5000 trajectories at 4096 a batch are
    2 x 2500, not 4096 + 904). The sizes depend on nothing but the two numbers.
    """
    if n_traj <= 0:
        return []
    k = -(-n_traj // max(1, batch))
    return [n_traj // k + (i < n_traj % k) for i in range(k)]


class _EpisodeMetrics:
    """Collects ``sim.episode_metrics`` for the copies whose episodes end, step by step."""

    def __init__(self, n: int, enabled: bool) -> None:
        self.n, self.enabled, self.values = n, enabled, {}

    def add(self, sim: BatchedSim, state: Any, ended: np.ndarray) -> None:
        if not self.enabled or not ended.any():
            return
        m = sim.episode_metrics(state)
        if not m:  # a simulator without a task: never ask again
            self.enabled = False
            return
        for name, v in m.items():
            out = self.values.setdefault(name, np.full(self.n, np.nan))
            out[ended] = np.asarray(v, dtype=float)[ended]


def _run_batch(
    sim: BatchedSim,
    policy: Policy,
    n: int,
    rng: np.random.Generator,
    stride: int,
    metrics: bool,
    shared: bool = False,
    scratch: dict | None = None,
) -> _Batch:
    """Run ``n`` copies to their end (or the horizon), recording every ``stride``-th step.

    ``shared``: put the recorded rows in shared memory (for a pool worker to hand back).
    ``scratch``: keeps the recording buffer for the next batch (fresh memory is slow to touch).
    """
    n_obs = len(sim.state_columns)
    n_cols = n_obs + len(sim.action_columns)
    n_rec = len(range(0, sim.horizon, stride))
    # Column-major buffers: a recorded step writes one contiguous row per column.
    scratch = {} if scratch is None else scratch
    size = n_cols * n_rec * n
    if scratch.get("rows") is None or scratch["rows"].size < size:
        scratch["rows"] = None  # free the old one first
        scratch["rows"] = np.empty(size, dtype=np.float32)
    rows = scratch["rows"][:size].reshape(n_cols, n_rec, n)
    alive = np.zeros((n_rec, n), dtype=bool)
    live = np.ones(n, dtype=bool)
    ends = _EpisodeMetrics(n, metrics)
    state = sim.reset(n, rng)
    policy.reset(n, rng)
    for t in range(sim.horizon):
        obs = sim.observe(state)
        act = policy.act(obs, rng)
        if t % stride == 0:
            k = t // stride
            rows[:n_obs, k] = obs.T
            rows[n_obs:, k] = act.T
            alive[k] = live
        state = sim.step(state, act)
        done = sim.done(state)
        ends.add(sim, state, live & done)
        live = live & ~done
        if not live.any():
            break
    ends.add(sim, state, live)  # the episodes that ran to the horizon
    keep = alive.T  # (n, n_rec), trajectory-major: each trajectory's rows come out contiguous
    idx = np.flatnonzero(keep)
    traj, k = np.divmod(idx, n_rec)
    shape = (n_cols, idx.size)
    if shared and _Shared.fits(rows.itemsize * int(np.prod(shape))):
        block, out, shm = _Shared.empty(shape, rows.dtype)
        np.take(rows.reshape(n_cols, -1), k * n + traj, axis=1, out=out, mode="clip")
        del out
        shm.close()
    else:
        block = np.take(rows.reshape(n_cols, -1), k * n + traj, axis=1)
    return _Batch(block=block, lengths=keep.sum(axis=1), metrics=ends.values, pid=os.getpid())


def _assemble(parts: list[_Batch], columns: tuple[str, ...], dt: float, stride: int) -> Rollout:
    """The batches, in batch order, as one rollout with trajectory ids 0..n_traj-1."""
    lengths = np.concatenate([p.lengths for p in parts]).astype(np.int64)
    if len(parts) == 1 and isinstance(parts[0].block, np.ndarray):
        block = parts[0].block
    else:
        block = np.empty((len(columns), int(lengths.sum())), dtype=np.float32)
        start = 0
        for i, p in enumerate(parts):
            stop = start + p.block.shape[1]
            if isinstance(p.block, _Shared):
                try:
                    with p.block.opened() as shared:
                        block[:, start:stop] = shared
                except BaseException:
                    _discard(parts[i + 1 :])
                    raise
            else:
                block[:, start:stop] = p.block
            start = stop
    offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    steps = (np.arange(int(lengths.sum())) - np.repeat(offsets, lengths)) * stride
    names = [m for m in parts[0].metrics if all(m in p.metrics for p in parts)]
    trajs = Trajectories(
        traj_id=np.repeat(np.arange(len(lengths), dtype=np.int64), lengths),
        t=(steps * dt).astype(np.float32),
        columns={c: block[j] for j, c in enumerate(columns)},
    )
    metrics = {m: np.concatenate([p.metrics[m] for p in parts]) for m in names}
    return Rollout(trajs=trajs, episode_metrics=metrics, batch_pids=[p.pid for p in parts])


def _discard(parts: list[_Batch]) -> None:
    """Unlink the shared blocks of batches that will not be assembled (after an error)."""
    for p in parts:
        if isinstance(p.block, _Shared):
            with contextlib.suppress(FileNotFoundError), p.block.opened():
                pass


def _discard_future(f: Future) -> None:
    if not f.cancelled() and f.exception() is None:
        _discard([f.result()])


def simulate_rollout(
    sim: BatchedSim,
    policy: Policy,
    n_traj: int,
    rng: RngSource,
    batch: int = 4096,
    stride: int = 1,
    *,
    metrics: bool = True,
) -> Rollout:
    """Run ``n_traj`` episodes in this process, in batches; see :class:`Rollout`.

    ``rng`` is a Generator, which the batches draw from in turn, or a function giving batch
    ``b`` its own Generator, ``rng(b)`` (what :func:`rollout` uses, so that a rollout made in
    one process equals one shared out over several). Batches have at most ``batch`` copies, as
    equal as possible (:func:`batch_sizes`). Episodes that terminate early stop contributing
    rows, so trajectories may have different lengths; rows for each trajectory are
    contiguous. ``stride`` keeps every k-th step: the simulator and the policy still run at
    full rate, but long episodes (the UAV's 600 control steps) reach the discriminator at a
    length it can train on. ``metrics=False`` skips the episode metrics.
    """
    sizes = batch_sizes(n_traj, min(batch, sim.max_batch or batch))
    if not sizes:
        raise ValueError(f"a rollout needs at least one trajectory, not n_traj={n_traj}")
    parts, scratch = [], {}
    with progress_bar() as bar:
        task = bar.add_task("rollout", total=n_traj)
        for b, n in enumerate(sizes):
            parts.append(
                _run_batch(
                    sim,
                    policy,
                    n,
                    rng(b) if callable(rng) else rng,
                    stride,
                    metrics,
                    scratch=scratch,
                )
            )
            bar.update(task, advance=n)
    del scratch
    return _assemble(parts, sim.state_columns + sim.action_columns, sim.dt, stride)


def simulate(
    sim: BatchedSim, policy: Policy, n_traj: int, rng: RngSource, batch: int = 4096, stride: int = 1
) -> Trajectories:
    """The trajectories of :func:`simulate_rollout` (without episode metrics)."""
    return simulate_rollout(sim, policy, n_traj, rng, batch, stride, metrics=False).trajs


# ---------------------------------------------------------------------- parallel rollouts

_WORKER: dict[str, Any] = {}


def _init_worker() -> None:
    """A pool worker runs one batch at a time on one core: no thread pools of its own."""
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:
        pass
    _torch_threads()


def _torch_threads() -> None:
    torch = sys.modules.get("torch")  # loaded by an SB3 policy, if the policy is one
    if torch is not None and torch.get_num_threads() != 1:
        torch.set_num_threads(1)


def _worker_batch(
    env_cfg: dict, policy_cfg: dict, seed: int, b: int, n: int, stride: int, metrics: bool
) -> _Batch:
    """Batch ``b`` of a rollout, in a pool worker that builds (once) its own sim and policy."""
    key = content_hash([env_cfg, policy_cfg])
    if _WORKER.get("key") != key:
        sim = make_sim(OmegaConf.create(env_cfg))
        _WORKER.update(key=key, sim=sim, policy=make_policy(OmegaConf.create(policy_cfg), sim))
        _torch_threads()
    return _run_batch(
        _WORKER["sim"],
        _WORKER["policy"],
        n,
        rng_for(seed, "rollout", str(b)),
        stride,
        metrics,
        shared=True,
        scratch=_WORKER,
    )


@contextlib.contextmanager
def _standard_start_method() -> Iterator[None]:
    """Processes started in here can set themselves up, wherever this process came from.

    A spawned child first sets the parent's default start method. In a loky worker (joblib,
    so Hydra's joblib launcher) that is 'loky', which the child does not know: it would die
    before running anything. So while the pool starts its workers, the default is 'spawn'.
    """
    current = multiprocessing.get_start_method(allow_none=True)
    if current is None or current in multiprocessing.get_all_start_methods():
        yield
        return
    multiprocessing.set_start_method("spawn", force=True)
    try:
        yield
    finally:
        multiprocessing.set_start_method(current, force=True)


def rollout_pool(workers: int) -> ProcessPoolExecutor:
    """Worker processes for :func:`rollout`; reuse one across rollouts to pay its start once.

    The workers are spawned, not forked: the parent has torch (and its threads) loaded.
    """
    return ProcessPoolExecutor(
        workers, mp_context=multiprocessing.get_context("spawn"), initializer=_init_worker
    )


def rollout(
    env_cfg: DictConfig | dict,
    policy_cfg: DictConfig | dict,
    n_traj: int,
    seed: int,
    batch: int = 4096,
    stride: int = 1,
    workers: int = 1,
    *,
    metrics: bool = True,
    sim: BatchedSim | None = None,
    pool: Executor | None = None,
) -> Rollout:
    """The rollout of an env and a policy config, shared out over ``workers`` processes.

    Batch ``b`` draws from ``rng_for(seed, "rollout", str(b))`` and trajectory ids follow the
    batch order, so the result is byte-identical for any ``workers`` and any scheduling. Each
    worker builds its own simulator and policy from the configs (an SB3 policy is loaded
    there, never pickled). With one worker, or one batch, everything runs in this process.
    ``sim`` is this process's simulator for the env, if the caller has one already; ``pool``
    an executor from :func:`rollout_pool` to use instead of starting one.
    """
    env_plain, policy_plain = plain(env_cfg), plain(policy_cfg)
    if sim is None:
        sim = make_sim(OmegaConf.create(env_plain))
    sizes = batch_sizes(n_traj, min(batch, sim.max_batch or batch))
    per_batch = lambda b: rng_for(seed, "rollout", str(b))  # noqa: E731
    workers = min(int(workers), len(sizes))
    if workers > 1 and pool is None and multiprocessing.current_process().daemon:
        log.info("rollout: in a daemonic process, which cannot start workers; running in-process")
        workers = 1
    if workers <= 1 and pool is None:
        policy = make_policy(OmegaConf.create(policy_plain), sim)
        return simulate_rollout(sim, policy, n_traj, per_batch, batch, stride, metrics=metrics)
    own = pool is None
    executor = rollout_pool(workers) if own else pool
    with _standard_start_method():  # the pool starts its workers as the batches are submitted
        futures = {
            executor.submit(
                _worker_batch, env_plain, policy_plain, int(seed), b, n, int(stride), metrics
            ): n
            for b, n in enumerate(sizes)
        }
    try:
        with progress_bar() as bar:  # only this process draws it
            task = bar.add_task(f"rollout ({workers} workers)" if own else "rollout", total=n_traj)
            for f in as_completed(futures):
                f.result()  # a worker's error surfaces here, as soon as it happens
                bar.update(task, advance=futures[f])
    except BaseException:
        for f in futures:
            f.cancel()
            f.add_done_callback(_discard_future)  # now, or when a running batch finishes
        raise
    finally:
        if own:
            executor.shutdown(cancel_futures=True)
    parts = [f.result() for f in futures]  # batch order (dicts keep insertion order)
    return _assemble(parts, sim.state_columns + sim.action_columns, sim.dt, stride)


def rollout_key(cfg: DictConfig) -> str:
    return content_hash(
        {
            "env": plain(cfg.env.sim),
            "policy": plain(cfg.policy.agent),
            "inputs": input_fingerprint(cfg),
            "n_traj": int(cfg.data.n_traj),
            "stride": int(cfg.data.get("stride", 1)),
            "seed": int(cfg.seed),
            # The batches (one random stream each) decide the content; the workers do not.
            "batch": int(cfg.data.rollout_batch),
            "scheme": ROLLOUT_SCHEME,
        }
    )


def rollout_path(cfg: DictConfig, key: str) -> Path:
    return (
        Path(cfg.paths.data)
        / "rollouts"
        / cfg.env.name
        / cfg.policy.name
        / f"seed{cfg.seed}-{key}.parquet"
    )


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
        # Only now is the policy built (loading a policy file can be slow), in each worker.
        trajs = rollout(
            cfg.env,
            cfg.policy,
            int(cfg.data.n_traj),
            int(cfg.seed),
            int(cfg.data.rollout_batch),
            int(cfg.data.get("stride", 1)),
            int(cfg.data.get("rollout_workers", 1)),
            metrics=False,
            sim=sim,
        ).trajs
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
    key = content_hash(
        {"files": input_fingerprint(cfg), "columns": schema.columns, "t": t_column, "id": id_column}
    )
    path = rollout_path(cfg, key)
    with file_lock(path):
        if path.exists():
            log.info("dataset cached: %s", path)
            return path, key
        parts = [
            read_trajectories(f, schema.columns, t_column=t_column, traj_id_column=id_column)
            for f in files
        ]
        for f, part in zip(files, parts, strict=True):
            schema.check_values(part.columns, str(f))
        offsets = np.cumsum([0] + [p.n_traj for p in parts[:-1]])
        trajs = Trajectories(
            traj_id=np.concatenate(
                [p.row_traj + o for p, o in zip(parts, offsets, strict=True)]
            ).astype(np.int64),
            t=np.concatenate([p.t for p in parts]),
            columns={c: np.concatenate([p.columns[c] for p in parts]) for c in schema.columns},
            meta={
                "kind": "imported",
                "env": cfg.env.name,
                "policy": cfg.policy.name,
                "seed": int(cfg.seed),
                "config_hash": key,
                "schema": schema.to_dict(),
                "sources": [str(f) for f in files],
            },
        )
        write_trajectories(path, trajs)
        log.info(
            "dataset imported: %s (%d trajectories from %d file(s))", path, trajs.n_traj, len(files)
        )
    return path, key


def main(argv: list[str]) -> int:
    """DVC entry point: make every rollout that the experiment's sweep grid needs."""
    from symsweep.sweep import expand

    made = {ensure_rollout(cfg)[0] for cfg in expand(argv)}
    for path in sorted(made):
        print(f"rollout: {path}")
    return 0
