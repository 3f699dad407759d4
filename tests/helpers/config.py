"""Composed configs, as a Hydra job would see them, for tests that call stages directly."""

from __future__ import annotations

from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

from symsweep.sweep.grid import config_dir


def compose_config(*overrides: str) -> DictConfig:
    """symsweep's primary config with ``overrides``, composed from the repository's ``conf/``."""
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose("config", overrides=list(overrides))
