"""Trajectories from mirrored starts: the picture of what an interventional test measures.

For a few starts s0 of a policy's own stream, the policy is run from s0 and from g s0 (both
through ``BatchedSim.reset_to``, hidden variables drawn as the interventional test draws
them), and the second path is mapped back by g. An equivariant closed loop puts the two paths
on top of each other, up to the hidden variables (the UAV's gusts) that each start draws
afresh and a stochastic policy's own noise (each run has its own stream); a policy that
breaks g sends the mapped-back path elsewhere, which is what the test detects.

Only a fixed involution g (a mirror, a half turn) is drawn: the picture maps back by g itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from omegaconf import DictConfig

from symsweep.data.trajectories import Trajectories
from symsweep.schema.transforms import parse_transform
from symsweep.stages.simulate import Starts, assemble, run_batch
from symsweep.sweep.systems import make_policy, make_schema, make_sim
from symsweep.util.errors import SchemaError
from symsweep.util.seeding import rng_for


@dataclass
class MirroredPaths:
    """Per start, the anchor's planar path from s0 and, mapped back by g, from g s0 (each
    (T, 2)); ``points`` (n, k, 2) are the other point fields' starts (the UAV's targets)."""

    transform: str
    plane: list[str]  # the anchor's two in-plane columns, the picture's axes
    own: list[np.ndarray]
    mapped_back: list[np.ndarray]
    points: np.ndarray


def mirrored_paths(cfg: DictConfig, transform: str, n: int) -> MirroredPaths:
    """``n`` starts of ``cfg``'s (env, policy), each run as it is and mirrored by ``transform``."""
    sim, schema = make_sim(cfg.env), make_schema(cfg.env)
    if not sim.can_reset_to():
        raise SchemaError(f"env {cfg.env.name}: its simulator cannot start from given states (reset_to)")
    if not schema.anchor_columns:
        raise SchemaError(f"env {cfg.env.name}: the schema's frame names no anchor, whose path the picture draws")
    g = parse_transform(transform, schema)
    cols = tuple(sim.state_columns)
    s0 = sim.observe(sim.reset(n, rng_for(int(cfg.seed), "mirrored", "reset"))).astype(np.float64)
    R, b = g.sample(n, rng_for(int(cfg.seed), "mirrored", "element"), s0[:, [cols.index(c) for c in schema.anchor_columns]])
    if g.is_random or not np.allclose(R @ R, np.eye(R.shape[-1])) or np.any(b):
        raise SchemaError(f"evaluate.mirror={transform!r}: the picture maps paths back by g itself, so g must be a "
                          "fixed mirror or half turn (reflect_x, reflect_y, c2)")
    policy = make_policy(cfg.policy, sim)
    state_fields = tuple(f for f in schema.fields if set(f.columns) <= set(cols))
    moved = g.apply({c: s0[:, i] for i, c in enumerate(cols)}, R, b, np.arange(n), state_fields)
    gs0 = np.stack([np.asarray(moved.get(c, s0[:, i]), dtype=np.float64) for i, c in enumerate(cols)], axis=-1)
    own, mirrored = (_run(sim, policy, starts, rng_for(int(cfg.seed), "mirrored", name))
                     for name, starts in (("own", s0), ("mirrored", gs0)))
    back = Trajectories(mirrored.traj_id, mirrored.t,
                        g.apply({c: mirrored.columns[c] for c in schema.columns}, R, b, mirrored.row_traj))
    plane = schema.anchor_columns[:2]
    points = [f for f in schema.fields if f.kind == "point" and list(f.columns) != schema.anchor_columns]
    return MirroredPaths(
        transform, plane, _planar(own, plane), _planar(back, plane),
        np.stack([s0[:, [cols.index(c) for c in f.columns[:2]]] for f in points], axis=1) if points
        else np.zeros((n, 0, 2)),
    )


def _run(sim, policy, starts: np.ndarray, rng: np.random.Generator) -> Trajectories:
    batch = run_batch(sim, policy, len(starts), rng, 1, metrics=False, starts=Starts(starts))
    return assemble([batch], sim.state_columns + sim.action_columns, sim.dt, 1).trajs


def _planar(trajs: Trajectories, plane: list[str]) -> list[np.ndarray]:
    xy = np.stack([np.asarray(trajs.columns[c], dtype=np.float64) for c in plane], axis=-1)
    return [xy[lo:hi] for lo, hi in zip(trajs.offsets[:-1], trajs.offsets[1:], strict=True)]
