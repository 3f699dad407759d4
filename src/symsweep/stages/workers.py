"""A rollout's batches shared out over worker processes, byte-identical for any number of them.

Batch ``b`` draws from ``rng_for(seed, "rollout", str(b))`` and trajectory ids follow the batch
order, so the result does not depend on how many workers ran it or in which order they
finished. Each worker builds its own simulator and policy from the system's factories (an SB3
policy is loaded there, never pickled) and hands its rows back in shared memory.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import sys
from collections.abc import Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Any

from symsweep.envs.base import BatchedSim
from symsweep.policies.base import Policy
from symsweep.stages.shared_memory import discard
from symsweep.stages.simulate import (
    Batch,
    Rollout,
    assemble,
    batch_sizes,
    run_batch,
    simulate_rollout,
)
from symsweep.stages.spec import System
from symsweep.util.progress import progress_bar
from symsweep.util.seeding import rng_for

log = logging.getLogger(__name__)


@dataclass
class _WorkerState:
    """What one worker process keeps between the batches it runs: its simulator and policy
    (rebuilt only when a batch of another system arrives) and its recording buffer."""

    key: str = ""
    sim: BatchedSim | None = None
    policy: Policy | None = None
    scratch: dict[str, Any] = field(default_factory=dict)


#: This process's state, when it is a pool worker (each process has its own copy).
_STATE = _WorkerState()


def _init_worker() -> None:
    """A pool worker runs one batch at a time on one core: no thread pools of its own."""
    try:  # optional: threadpoolctl comes with scikit-learn, which mlflow brings
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:
        pass
    _torch_threads()


def _torch_threads() -> None:
    torch = sys.modules.get("torch")  # loaded by an SB3 policy, if the policy is one
    if torch is not None and torch.get_num_threads() != 1:
        torch.set_num_threads(1)


def _worker_batch(system: System, seed: int, b: int, n: int, stride: int, metrics: bool) -> Batch:
    """Batch ``b`` of a rollout, in a pool worker that builds (once) its own sim and policy."""
    if _STATE.key != system.key:
        _STATE.sim = system.make_sim()
        _STATE.policy = system.make_policy(_STATE.sim)
        _STATE.key = system.key
        _torch_threads()
    return run_batch(
        _STATE.sim, _STATE.policy, n, rng_for(seed, "rollout", str(b)), stride, metrics,
        shared=True, scratch=_STATE.scratch,
    )


def _discard_future(f: Future) -> None:
    if not f.cancelled() and f.exception() is None:
        discard([f.result().block])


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
    system: System,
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
    """The rollout of ``system``, shared out over ``workers`` processes (see the module).

    With one worker, or one batch, everything runs in this process. ``sim`` is this process's
    simulator for the system, if the caller has one already; ``pool`` an executor from
    :func:`rollout_pool` to use instead of starting one.
    """
    if sim is None:
        sim = system.make_sim()
    sizes = batch_sizes(n_traj, min(batch, sim.max_batch or batch))
    workers = min(int(workers), len(sizes))
    if workers > 1 and pool is None and multiprocessing.current_process().daemon:
        log.info("rollout: in a daemonic process, which cannot start workers; running in-process")
        workers = 1
    if workers <= 1 and pool is None:
        per_batch = lambda b: rng_for(seed, "rollout", str(b))  # noqa: E731
        return simulate_rollout(sim, system.make_policy(sim), n_traj, per_batch, batch, stride, metrics=metrics)
    own = pool is None
    executor = rollout_pool(workers) if own else pool
    with _standard_start_method():  # the pool starts its workers as the batches are submitted
        futures = {
            executor.submit(_worker_batch, system, int(seed), b, n, int(stride), metrics): n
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
    return assemble(parts, sim.state_columns + sim.action_columns, sim.dt, stride)
