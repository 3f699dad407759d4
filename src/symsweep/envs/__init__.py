"""Simulators, and their gymnasium registrations.

Importing this package registers ``symsweep/Billiard-v0``, ``symsweep/UAVWind-v0`` and
``symsweep/Pusher-v0`` with gymnasium, so ``gymnasium.make("symsweep/UAVWind-v0")`` works after
``import symsweep.envs``. Registration names each simulator by its import path, so a module is
imported only when its env is made: importing this package does not import PyBullet.
"""

from gymnasium.envs.registration import register, registry

from symsweep.envs.base import BatchedSim
from symsweep.envs.billiard import BilliardSim

__all__ = ["BatchedSim", "BilliardSim"]

_SIMS = {
    "symsweep/Billiard-v0": "symsweep.envs.billiard:BilliardSim",
    "symsweep/UAVWind-v0": "symsweep.envs.uav_wind:UAVWindSim",
    "symsweep/Pusher-v0": "symsweep.envs.pusher:PusherSim",
}
for _id, _sim in _SIMS.items():
    if _id not in registry:
        register(id=_id, entry_point="symsweep.envs.gym_wrapper:SimEnv", kwargs={"sim": _sim})
