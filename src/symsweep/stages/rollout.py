"""Stage 1: roll a policy out in a simulator and store the trajectories as Parquet.

The file is named by a hash of everything that determines its contents (the simulator and
policy configs, the content of any policy file, the number of trajectories, the batch size and
the seed; not the number of worker processes; see :func:`symsweep.sweep.systems.rollout_key`), so
every job of a sweep that needs the same data finds the same file, and a changed policy file
makes a new one. :func:`symsweep.data.cache.cached_output` makes sure only one of several
concurrent jobs writes it.
"""

from __future__ import annotations

from pathlib import Path

from symsweep.data.cache import cached_output
from symsweep.data.store import write_trajectories
from symsweep.schema.fields import Schema
from symsweep.stages.import_dataset import import_dataset
from symsweep.stages.import_minari import import_minari
from symsweep.stages.spec import DatasetSpec, MinariSpec, RolloutSpec, Source
from symsweep.stages.workers import rollout
from symsweep.util.errors import SchemaError

#: Bumped whenever the same config would give different trajectories (part of the cache key).
#: 2: batches of equal size, each with its own random stream (so they can run in parallel).
ROLLOUT_SCHEME = 2


def check_columns(schema: Schema, available: tuple[str, ...], where: str) -> None:
    """Every schema column must be something the simulator records."""
    missing = [c for c in schema.columns if c not in available]
    for c in missing:
        kind, _, idx = c.partition("_")
        if kind in ("obs", "action") and idx.isdigit():
            size = sum(a.startswith(kind + "_") for a in available)
            field = next(f.name for f in schema.fields if c in f.columns)
            raise SchemaError(
                f"{where}: field {field!r} uses {kind} index {idx}, which is out of range: "
                f"the {'observation' if kind == 'obs' else 'action'} has {size} entries (indices 0..{size - 1})"
            )
    if missing:
        raise SchemaError(
            f"{where}: schema names column(s) {', '.join(missing)}, which the simulator does not produce; "
            f"it produces {', '.join(available)}"
        )


def ensure_rollout(spec: RolloutSpec) -> Path:
    """The rollout file of ``spec``, made if missing."""
    sim = spec.system.make_sim()
    schema = spec.schema
    check_columns(schema, sim.state_columns + sim.action_columns, f"env {spec.system.env_name}")

    def build(tmp: Path) -> None:
        # Only now is the policy built (loading a policy file can be slow), in each worker.
        trajs = rollout(spec.system, spec.n_traj, spec.seed, spec.batch, spec.stride, spec.workers,
                        metrics=False, sim=sim).trajs
        trajs.meta = {
            "kind": "rollout",
            "env": spec.system.env_name,
            "policy": spec.system.policy_name,
            "seed": spec.seed,
            "config_hash": spec.key,
            "schema": schema.to_dict(),
            "state_columns": list(sim.state_columns),
            "action_columns": list(sim.action_columns),
        }
        write_trajectories(tmp, trajs)

    cached_output(spec.path, build, "rollout")
    return spec.path


def ensure_trajectories(source: Source) -> Path:
    """Stage 1 for any source: the rollout file, or the imported dataset, made if missing."""
    if isinstance(source, MinariSpec):
        return import_minari(source)
    return import_dataset(source) if isinstance(source, DatasetSpec) else ensure_rollout(source)
