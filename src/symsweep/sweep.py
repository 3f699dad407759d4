"""The sweep grid, expanded exactly as Hydra's basic sweeper expands it.

Used where the grid is needed outside a running job: validating every cell before a
multirun starts (so a bad transform fails before any work), and the DVC stages, which
materialise rollouts and labelled datasets for every cell of an experiment.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from hydra import compose, initialize_config_dir
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser
from omegaconf import DictConfig


def config_dir() -> Path:
    """The packaged configs when installed as a wheel, else the repository's ``conf/``."""
    here = Path(__file__).resolve().parent
    packaged = here / "conf"
    return packaged if packaged.is_dir() else here.parents[1] / "conf"


def job_overrides(sweeper_params: dict, cli_overrides: Sequence[str]) -> list[list[str]]:
    """One override list per job: the config's sweeper params, then the command line's."""
    args = [f"{k}={v}" for k, v in sweeper_params.items()] + list(cli_overrides)
    parsed = OverridesParser.create().parse_overrides(args)
    return BasicSweeper.split_arguments(parsed, None)[0]


@contextmanager
def hydra_context() -> Iterator[None]:
    """Compose configs whether or not a Hydra app is already running in this process."""
    if GlobalHydra.instance().is_initialized():
        yield
        return
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        yield


def expand(cli_overrides: Sequence[str]) -> list[DictConfig]:
    """Every job's composed config for a multirun with these command-line overrides."""
    with hydra_context():
        base = compose("config", overrides=[o for o in cli_overrides if "," not in o], return_hydra_config=True)
        params = dict(base.hydra.sweeper.get("params") or {})
        return [compose("config", overrides=job) for job in job_overrides(params, cli_overrides)]
