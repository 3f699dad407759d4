"""The batch loop: run a policy in a batched simulator and record the trajectories in memory.

A rollout is cut into batches of at most ``batch`` copies (as equal as possible). Batch ``b``
draws every random number from its own stream when the caller gives one per batch, so batches
can run in any process, in any order, and still make the same trajectories: that is what lets
:mod:`symsweep.stages.workers` share them out. This module runs them in this process.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from symsweep.data.trajectories import Trajectories
from symsweep.envs.base import BatchedSim
from symsweep.policies.base import Policy
from symsweep.stages.shared_memory import SharedArray, discard
from symsweep.util.progress import progress_bar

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
class Batch:
    """One batch's share of a rollout, in a form that is cheap to send between processes.

    A trajectory's rows are its recorded steps 0, stride, 2 stride, ... (a copy that is done
    stays done), so its length says which steps they are.
    """

    block: np.ndarray | SharedArray  # (n_columns, rows) float32; each trajectory's rows contiguous
    lengths: np.ndarray  # (n,) int64: rows per trajectory
    metrics: dict[str, np.ndarray]  # name -> (n,)
    pid: int
    #: with given starts: which copies' first observation differs from the start asked for
    #: (the simulator could not take it as given), and which ended at once
    start_altered: np.ndarray | None = None
    start_ended: np.ndarray | None = None


@dataclass(frozen=True)
class Starts:
    """Episodes to run from given states (the interventional tests) instead of ``sim.reset``.

    ``obs`` (n, n_state) are the observations to start from. ``actions``, if given, are
    replayed open loop instead of asking the policy: (n, T, n_action), action t at step t, and
    copy i runs at most ``steps[i]`` steps (the actions it has).
    """

    obs: np.ndarray
    actions: np.ndarray | None = None
    steps: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.obs)

    def part(self, lo: int, hi: int) -> Starts:
        cut = (lambda a: None if a is None else a[lo:hi])  # noqa: E731
        return Starts(self.obs[lo:hi], cut(self.actions), cut(self.steps))


#: How far an observed start may lie from the one asked for and still count as taken as given.
START_TOL = 1e-5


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


def run_batch(
    sim: BatchedSim,
    policy: Policy | None,
    n: int,
    rng: np.random.Generator,
    stride: int,
    metrics: bool,
    shared: bool = False,
    scratch: dict | None = None,
    starts: Starts | None = None,
) -> Batch:
    """Run ``n`` copies to their end (or the horizon), recording every ``stride``-th step.

    ``shared``: put the recorded rows in shared memory (for a pool worker to hand back).
    ``scratch``: keeps the recording buffer for the next batch (fresh memory is slow to touch).
    ``starts``: start from these states (``sim.reset_to``), replaying their actions if given.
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
    altered = ended = None
    if starts is None:
        state = sim.reset(n, rng)
    else:
        state = sim.reset_to(starts.obs, rng)
        first = sim.observe(state)
        altered = ~np.all(np.abs(first - starts.obs) <= START_TOL * (1.0 + np.abs(starts.obs)), axis=1)
        ended = np.asarray(sim.done(state), dtype=bool).copy()
    replay = starts is not None and starts.actions is not None
    if not replay:
        policy.reset(n, rng)
    for t in range(sim.horizon):
        if replay:
            live &= t < starts.steps
            if not live.any():
                break
        obs = sim.observe(state)
        act = starts.actions[:, min(t, starts.actions.shape[1] - 1)] if replay else policy.act(obs, rng)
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
    if shared and SharedArray.fits(rows.itemsize * int(np.prod(shape))):
        block, out, shm = SharedArray.empty(shape, rows.dtype)
        np.take(rows.reshape(n_cols, -1), k * n + traj, axis=1, out=out, mode="clip")
        del out
        shm.close()
    else:
        block = np.take(rows.reshape(n_cols, -1), k * n + traj, axis=1)
    return Batch(block=block, lengths=keep.sum(axis=1), metrics=ends.values, pid=os.getpid(),
                 start_altered=altered, start_ended=ended)


def assemble(parts: list[Batch], columns: tuple[str, ...], dt: float, stride: int) -> Rollout:
    """The batches, in batch order, as one rollout with trajectory ids 0..n_traj-1."""
    lengths = np.concatenate([p.lengths for p in parts]).astype(np.int64)
    if len(parts) == 1 and isinstance(parts[0].block, np.ndarray):
        block = parts[0].block
    else:
        block = np.empty((len(columns), int(lengths.sum())), dtype=np.float32)
        start = 0
        for i, p in enumerate(parts):
            stop = start + p.block.shape[1]
            if isinstance(p.block, SharedArray):
                try:
                    with p.block.opened() as shared:
                        block[:, start:stop] = shared
                except BaseException:
                    discard([q.block for q in parts[i + 1 :]])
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
    ``b`` its own Generator, ``rng(b)`` (what :func:`symsweep.stages.workers.rollout` uses, so that a rollout made in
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
                run_batch(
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
    return assemble(parts, sim.state_columns + sim.action_columns, sim.dt, stride)


def simulate(
    sim: BatchedSim, policy: Policy, n_traj: int, rng: RngSource, batch: int = 4096, stride: int = 1
) -> Trajectories:
    """The trajectories of :func:`simulate_rollout` (without episode metrics)."""
    return simulate_rollout(sim, policy, n_traj, rng, batch, stride, metrics=False).trajs
