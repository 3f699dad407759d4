"""The environment a Minari dataset was recorded from, as a :class:`BatchedSim`, by dataset ID.

A Minari dataset usually stores its environment's spec, and ``dataset.recover_environment()``
builds that env again. With a reset hook (:mod:`symsweep.envs.reset_hooks`: built in for the
classic-control envs, or ``env.reset_to``), symsweep can then start it from the dataset's
transformed starts, which is what ``test=interventional|replay`` need (docs/interventions.md).
Everything else is :class:`~symsweep.envs.gymnasium_sim.GymnasiumSim`: the same flat columns
(a Dict observation flattened by key), the same stepping, so the re-simulated episodes line up
with the imported ones column for column.
"""

from __future__ import annotations

import gymnasium as gym

from symsweep.data.minari_store import open_dataset
from symsweep.envs.gymnasium_sim import GymnasiumSim
from symsweep.util.errors import SchemaError


def recover(dataset_id: str) -> gym.Env:
    """``recover_environment()`` of the dataset, or a SchemaError saying it records no env."""
    dataset = open_dataset(dataset_id)
    if dataset.env_spec is None:
        raise SchemaError(f"Minari dataset {dataset_id!r} records no environment spec, so test=interventional and "
                          "test=replay have no environment to re-simulate; use test=observational, or re-create the "
                          "dataset with env= set (minari.create_dataset_from_buffers)")
    try:
        return dataset.recover_environment()
    except gym.error.Error as e:
        raise SchemaError(f"Minari dataset {dataset_id!r}: its environment {dataset.env_spec.id!r} cannot be made "
                          f"({e}); install the package that registers it") from None


class MinariSim(GymnasiumSim):
    """The recovered env of ``dataset_id``; ``horizon`` None: the spec's own time limit."""

    def __init__(self, dataset_id: str, horizon: int | None = None, reset_to: str | None = None) -> None:
        self.dataset_id = str(dataset_id)
        probe = recover(self.dataset_id)
        limit = probe.spec.max_episode_steps if probe.spec is not None else None
        probe.close()
        if horizon is None and limit is None:
            raise SchemaError(f"Minari dataset {self.dataset_id!r}: its environment has no time limit, so set "
                              "env.max_steps to the number of steps a re-simulated episode may run")
        super().__init__(id=probe.spec.id, horizon=int(horizon if horizon is not None else limit), reset_to=reset_to)

    def _make(self) -> gym.Env:
        return recover(self.dataset_id)
