"""Simulators, and their gymnasium registrations.

Importing this package registers ``symsweep/Billiard-v0`` with gymnasium, so
``gymnasium.make("symsweep/Billiard-v0")`` works after ``import symsweep.envs``.
"""

from gymnasium.envs.registration import register, registry

from symsweep.envs.base import BatchedSim
from symsweep.envs.billiard import BilliardSim

__all__ = ["BatchedSim", "BilliardSim"]

if "symsweep/Billiard-v0" not in registry:
    register(
        id="symsweep/Billiard-v0",
        entry_point="symsweep.envs.gym_wrapper:SimEnv",
        kwargs={"sim": "symsweep.envs.billiard:BilliardSim"},
    )
