"""Stage 2 for the interventional test modes: start the simulator from transformed states.

The observational test (the paper's) compares ``g tau`` with ``tau``. When g moves the starts
where none lie, it can only answer "confounded". Where symsweep owns the simulator it can run
the experiment instead (docs/interventions.md). Every source trajectory is used once, in one
class, as in the observational test, and each draws its own element g:

* ``interventional``: class 0 is ``g tau`` (the symmetry's prediction); class 1 is what really
  happens from ``g s0``: a new episode started there, with the policy in the loop. Both classes
  start from g applied to the starts, so no confound is possible: a difference comes from the
  dynamics or from the policy. It asks "is the closed loop equivariant?".
* ``replay``: both classes replay recorded actions open loop, so only the environment is
  tested, on any policy's data. Class 0 is ``g`` applied to a re-run of ``tau``'s own actions
  from its own start; class 1 runs ``g a_t`` from ``g s0``. (Comparing with ``g tau`` itself
  would compare open loop with closed loop: a policy that answers the gusts it meets would
  look asymmetric in any environment.) It asks "is the environment equivariant?".

A recorded action stands for ``stride`` simulator steps, so replays hold it that long: exact at
stride 1. Columns outside the schema are not transformed (the UAV's yaw, which every start
draws uniformly and independently, so its distribution is unchanged).

The fraction of transformed starts the simulator could not take as given (it observes them
otherwise: clamped into the pen, folded into the box) and of those that ended at once
(below the ground) is returned with the dataset, and recorded in the cell's MLflow run: such
starts are simulated as the simulator would, never silently dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from symsweep.data.labelled import Labelled, split_and_label
from symsweep.data.trajectories import Trajectories
from symsweep.schema.fields import Schema
from symsweep.schema.transforms import Transform
from symsweep.stages.simulate import Batch, Starts, assemble, batch_sizes, run_batch
from symsweep.stages.spec import REPLAY, InterventionSpec
from symsweep.util.errors import DataError
from symsweep.util.seeding import rng_for


@dataclass
class StartReport:
    """How the transformed starts fared: fractions of those re-simulated from ``g s0``."""

    n_started: int
    altered: float  # observed otherwise than asked for (clamped, folded, joints over tip)
    ended: float  # done at once (below the ground)

    def metrics(self) -> dict[str, float]:
        return {"starts_altered_fraction": self.altered, "starts_ended_fraction": self.ended,
                "n_restarted": float(self.n_started)}


def intervene(trajs: Trajectories, schema: Schema, transform: Transform, seed: int, fractions: dict[str, float],
              spec: InterventionSpec) -> tuple[Labelled, StartReport]:
    """The labelled dataset of ``spec.mode`` from a rollout's full trajectories (every state and
    action column), split as the observational cell of the same seed is."""
    if trajs.n_traj < 6:
        raise DataError(f"only {trajs.n_traj} trajectories; a two-sample test needs at least 6 (2 per split)")
    sim = spec.system.make_sim()
    state_cols, action_cols = list(sim.state_columns), list(sim.action_columns)
    missing = [c for c in state_cols + action_cols if c not in trajs.columns]
    if missing:
        raise DataError(f"the rollout lacks column(s) {', '.join(missing)}, which starting {spec.system.env_name} "
                        "from given states needs")
    split, label = split_and_label(trajs.n_traj, fractions, seed, transform.spec)
    R, b = _elements(trajs, schema, transform, seed, spec.mode)
    moved = _moved(trajs, schema, transform, R, b)
    first = trajs.offsets[:-1]
    g_start = np.stack([moved[c][first] for c in state_cols], axis=-1).astype(np.float64)
    one = label == 1
    g_actions = _held(moved, action_cols, trajs, spec.stride) if spec.mode == REPLAY else None
    restarted, parts = _simulate(sim, spec, Starts(g_start[one], *(_pick(g_actions, one))), seed, "g-start")
    zero = ~one
    if spec.mode == REPLAY:
        own = np.stack([trajs.columns[c][first] for c in state_cols], axis=-1).astype(np.float64)
        actions = _held(trajs.columns, action_cols, trajs, spec.stride)
        rerun, _ = _simulate(sim, spec, Starts(own[zero], *(_pick(actions, zero))), seed, "own-start")
        kept = Trajectories(rerun.traj_id, rerun.t, transform.apply(
            {c: rerun.columns[c] for c in schema.columns}, R[zero], b[zero], rerun.row_traj, schema.acted_fields))
    else:
        kept = Trajectories(trajs.traj_id, trajs.t, {c: moved[c] for c in schema.fed_columns}).select(zero)
    out = _interleave({0: kept, 1: restarted}, label, schema.fed_columns)
    out.meta = dict(trajs.meta)
    n = int(one.sum())
    report = StartReport(
        n_started=n,
        altered=float(np.mean(np.concatenate([p.start_altered for p in parts]))) if n else 0.0,
        ended=float(np.mean(np.concatenate([p.start_ended for p in parts]))) if n else 0.0,
    )
    return Labelled(out, label, split), report


def _elements(trajs: Trajectories, schema: Schema, transform: Transform, seed: int, mode: str) -> tuple[np.ndarray, ...]:
    """One element per trajectory, whichever class it lands in (its own stream per mode)."""
    anchor0 = trajs.initial(schema.anchor_columns).astype(np.float64) if schema.anchor_columns else None
    return transform.sample(trajs.n_traj, rng_for(seed, "transform", transform.spec, mode), anchor0)


def _moved(trajs: Trajectories, schema: Schema, transform: Transform, R: np.ndarray, b: np.ndarray) -> dict:
    """Every column, with every schema field (fed or not, actions included) transformed."""
    cols = {c: np.asarray(v, dtype=np.float32) for c, v in trajs.columns.items()}
    if transform.is_identity:
        return cols
    return transform.apply(cols, R, b, trajs.row_traj, schema.fields)


def _held(columns: dict, action_cols: list[str], trajs: Trajectories, stride: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-step actions (n, T * stride, n_action), each recorded one held for ``stride`` steps,
    and each trajectory's number of steps."""
    sub = Trajectories(trajs.traj_id, trajs.t, {c: columns[c] for c in action_cols})
    acts, lengths = sub.padded(action_cols)
    return np.repeat(acts.astype(np.float64), stride, axis=1), lengths.astype(np.int64) * stride


def _pick(held: tuple[np.ndarray, np.ndarray] | None, mask: np.ndarray) -> tuple:
    return () if held is None else (held[0][mask], held[1][mask])


def _simulate(sim, spec: InterventionSpec, starts: Starts, seed: int, stream: str) -> tuple[Trajectories, list[Batch]]:
    """Episodes from ``starts``, in batches, each batch drawing from its own stream."""
    policy = None if starts.actions is not None else spec.system.make_policy(sim)
    sizes = batch_sizes(len(starts), min(spec.batch, sim.max_batch or spec.batch))
    parts, lo = [], 0
    for k, size in enumerate(sizes):
        rng = rng_for(seed, "intervene", spec.mode, stream, str(k))
        parts.append(run_batch(sim, policy, size, rng, spec.stride, metrics=False, starts=starts.part(lo, lo + size)))
        lo += size
    if not parts:
        return Trajectories(np.zeros(0, np.int64), np.zeros(0, np.float32), {}), []
    return assemble(parts, sim.state_columns + sim.action_columns, sim.dt, spec.stride).trajs, parts


def _interleave(by_label: dict[int, Trajectories], label: np.ndarray, names: list[str]) -> Trajectories:
    """One trajectory set in source order: trajectory i is the next one of ``by_label[label[i]]``
    (each class's trajectories are in source order already). Rows move by one gather."""
    classes = [k for k in by_label if (label == k).any()]
    lengths = np.zeros(len(label), dtype=np.int64)
    starts = np.zeros(len(label), dtype=np.int64)
    base = 0
    for k in classes:
        t = by_label[k]
        lengths[label == k] = t.lengths
        starts[label == k] = t.offsets[:-1] + base
        base += t.n_rows
    rows = np.repeat(starts, lengths) + (np.arange(int(lengths.sum())) - np.repeat(np.cumsum(lengths) - lengths, lengths))
    stacked = {c: np.concatenate([by_label[k].columns[c] for k in classes]) for c in names}
    return Trajectories(
        traj_id=np.repeat(np.arange(len(label), dtype=np.int64), lengths),
        t=np.concatenate([by_label[k].t for k in classes])[rows].astype(np.float32),
        columns={c: v[rows].astype(np.float32) for c, v in stacked.items()},
    )
