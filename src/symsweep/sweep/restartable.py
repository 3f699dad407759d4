"""Whether an env's simulator can start from given states, read from the env's config.

The interventional test modes need it (``test=interventional|replay`` refuse an env without
it, before any work), and a confounded observational cell gets its ``@intervened`` re-run
where it holds (``control.intervene=auto``; :mod:`symsweep.sweep.cell`). Both read it here, so
they agree on which envs qualify: symsweep's simulators, and a gymnasium env with a reset
hook, built in for the classic-control envs or named as ``env.reset_to``.
"""

from __future__ import annotations

from hydra.utils import get_class
from omegaconf import DictConfig

from symsweep.envs.base import BatchedSim
from symsweep.envs.gymnasium_sim import GymnasiumSim
from symsweep.envs.reset_hooks import built_in_hook, resolve_hook
from symsweep.util.errors import SchemaError


def _sim_class(env_cfg: DictConfig) -> type:
    target = str(env_cfg.sim.get("_target_", ""))
    try:
        return get_class(target)
    except Exception as e:  # noqa: BLE001 - hydra raises several kinds for a bad path
        raise SchemaError(f"env {env_cfg.name}: sim._target_ {target!r} does not import: {e}") from None


def can_restart(env_cfg: DictConfig) -> bool:
    """Whether the env's simulator starts from given states: symsweep's simulators, and a
    gymnasium env with a reset hook (built in, or named as ``env.reset_to``, which must then
    import). Recorded data (a Parquet dataset) has no simulator."""
    if env_cfg.get("path"):
        return False
    cls = _sim_class(env_cfg)
    if issubclass(cls, GymnasiumSim):
        if env_cfg.sim.get("reset_to"):
            resolve_hook(str(env_cfg.sim.id), env_cfg.sim.reset_to)  # raises, naming it, if it does not import
            return True
        return built_in_hook(str(env_cfg.sim.id)) is not None
    return issubclass(cls, BatchedSim) and cls.can_reset_to()


def check_restartable(env_cfg: DictConfig, mode: str) -> None:
    """An interventional mode needs a simulator that starts from given states: say so before
    any work is done, naming the env and what to do."""
    if env_cfg.get("path"):
        raise SchemaError(f"test={mode} re-simulates from transformed starts, but env {env_cfg.name} replays recorded "
                          "trajectories (a Parquet dataset) and has no simulator; use test=observational")
    cls = _sim_class(env_cfg)
    if issubclass(cls, GymnasiumSim):
        resolve_hook(str(env_cfg.sim.id), env_cfg.sim.get("reset_to"))
    elif not (issubclass(cls, BatchedSim) and cls.can_reset_to()):
        raise SchemaError(f"test={mode} needs env {env_cfg.name}'s simulator {env_cfg.sim.get('_target_')} to start "
                          "from given states, and it has no reset_to(obs, rng) (symsweep.envs.base.BatchedSim); add "
                          "one, or use test=observational")
