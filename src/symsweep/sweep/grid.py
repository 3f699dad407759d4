"""The sweep grid, expanded exactly as Hydra's basic sweeper expands it.

Hydra keeps its sweeper's expansion private (``hydra._internal``), so this re-states it on
Hydra's public override parser: each override is a list of values (a discrete sweep, such as
``a,b`` or ``range(0,181,5)``, or one value), a later override of the same key replaces an
earlier one, and the grid is their Cartesian product in order. ``tests/test_sweep_grid.py``
checks it against the basic sweeper's own expansion, so a change in Hydra fails loudly.

Used where the grid is needed outside a running job: validating every cell before a
multirun starts (so a bad transform fails before any work), and the DVC stages, which
materialise rollouts and labelled datasets for every cell of an experiment.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException
from omegaconf import DictConfig


def config_dir() -> Path:
    """The packaged configs when installed as a wheel, else the repository's ``conf/``."""
    package = Path(__file__).resolve().parents[1]  # src/symsweep (this module is sweep/grid.py)
    packaged = package / "conf"
    return packaged if packaged.is_dir() else package.parents[1] / "conf"


def job_overrides(sweeper_params: dict, cli_overrides: Sequence[str]) -> list[list[str]]:
    """One override list per job: the config's sweeper params, then the command line's."""
    args = [f"{k}={v}" for k, v in sweeper_params.items()] + list(cli_overrides)
    choices: dict[str, list[str]] = {}
    for override in OverridesParser.create().parse_overrides(args):
        key = override.get_key_element()
        if not override.is_sweep_override():
            choices[key] = [f"{key}={override.get_value_element_as_str()}"]
        elif override.is_discrete_sweep():
            choices[key] = [f"{key}={value}" for value in override.sweep_string_iterator()]
        else:
            raise HydraException(f"{override.input_line}: the basic sweeper only sweeps lists and ranges, "
                                 "not intervals; list the values to try")
    return [list(job) for job in itertools.product(*choices.values())]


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
