"""A local Minari dataset, opened through Minari's own API, with errors that say what to do.

Minari (Farama's offline-RL dataset standard, D4RL's successor) keeps each dataset under a
root directory: ``~/.minari/datasets`` or ``$MINARI_DATASETS_PATH``, one folder per ID
(``namespace/name-vN``) with a ``data/`` folder of files. symsweep reads them with
``minari.load_dataset`` and ``iterate_episodes``, never by parsing the files itself, so any
storage backend Minari supports (HDF5 by default, Arrow) reads the same.

Minari is an optional extra (``pip install 'symsweep[minari]'``): it is imported on first use,
and a missing install is a one-line error, not an ImportError deep in a worker.

Every check a dataset can fail before any work is done is here, so the sweep's validation
(:func:`symsweep.sweep.minari_source.check_minari`) fails on the first cell: an unknown ID
(listing the local ones), a dataset written by a Minari version this one cannot read, an
observation space a schema cannot take (images), and a dataset with no episodes.
"""

from __future__ import annotations

import importlib
import warnings
from pathlib import Path
from types import ModuleType
from typing import Any

import gymnasium as gym

from symsweep.envs.spaces import Layout, layout
from symsweep.util.errors import ConfigError, DataError, SchemaError

INSTALL = "pip install 'symsweep[minari]'"


def minari_module() -> ModuleType:
    """``minari``, or a ConfigError that says how to install it."""
    try:
        return importlib.import_module("minari")
    except ImportError as e:
        raise ConfigError(f"env=minari needs the Minari package, which is not installed ({e}): {INSTALL}") from None


def check_id(dataset_id: str) -> None:
    """A ConfigError unless ``dataset_id`` has Minari's form ``(namespace/)name-vN``."""
    minari_module()
    from minari.dataset.minari_dataset import parse_dataset_id  # local: an optional dependency

    try:
        parse_dataset_id(dataset_id)
    except ValueError:
        raise ConfigError(f"env.dataset_id {dataset_id!r} is not a Minari dataset ID; IDs read (namespace/)name-vN, "
                          "with a namespace of at least two characters, e.g. symsweep/mountain-car-random-v0") from None


def dataset_dir(dataset_id: str) -> Path:
    """The dataset's folder under Minari's root (``$MINARI_DATASETS_PATH`` or ``~/.minari/datasets``)."""
    minari_module()
    from minari.storage import get_dataset_path  # local: an optional dependency, checked just above

    return Path(get_dataset_path(dataset_id))


def root() -> Path:
    return dataset_dir("")


def local_ids() -> list[str]:
    """The IDs of the datasets under Minari's root, for error messages."""
    with warnings.catch_warnings():  # a misconfigured folder is warned about, then skipped
        warnings.simplefilter("ignore")
        return sorted(minari_module().list_local_datasets())


def raw_metadata(dataset_id: str) -> dict[str, Any]:
    """The dataset's ``metadata.json``, read before Minari is asked to open it, so an unknown
    ID and an unsupported version get symsweep's messages rather than Minari's."""
    check_id(dataset_id)
    data = dataset_dir(dataset_id) / "data"
    if not (data / "metadata.json").is_file():
        known = local_ids()
        listing = f"the local ones are: {', '.join(known)}" if known else "there are none"
        raise DataError(f"env.dataset_id {dataset_id!r}: no such Minari dataset under {root()} ({listing}); "
                        "check the ID, or set MINARI_DATASETS_PATH to the root that holds it")
    from minari.dataset.minari_storage import MinariStorage  # local: an optional dependency

    try:
        return MinariStorage.read_raw_metadata(data)
    except (ValueError, OSError) as e:
        raise DataError(f"env.dataset_id {dataset_id!r}: its metadata in {data} cannot be read ({e}); "
                        "re-create the dataset") from None


def check_version(dataset_id: str, metadata: dict[str, Any]) -> None:
    minari = minari_module()
    version = str(metadata.get("minari_version", "?"))
    if version not in minari.supported_dataset_versions:
        supported = ", ".join(sorted(minari.supported_dataset_versions))
        raise DataError(f"env.dataset_id {dataset_id!r} was written by Minari {version}, which the installed Minari "
                        f"{minari.__version__} cannot read (it reads datasets of {supported}); re-create the dataset "
                        f"with a supported Minari, or install the Minari that wrote it")


def open_dataset(dataset_id: str) -> Any:
    """The dataset as a ``minari.MinariDataset``, checked: it exists, its version is readable,
    and it has episodes."""
    metadata = raw_metadata(dataset_id)
    check_version(dataset_id, metadata)
    try:
        dataset = minari_module().load_dataset(dataset_id)
    except (ValueError, OSError, KeyError) as e:
        raise DataError(f"env.dataset_id {dataset_id!r}: Minari cannot open it ({e}); re-create the dataset") from None
    if dataset.total_episodes == 0 or dataset.total_steps == 0:
        raise DataError(f"env.dataset_id {dataset_id!r} has no episodes (no recorded steps); "
                        "add episodes to it, or pick another dataset")
    return dataset


def spaces(dataset_id: str, dataset: Any) -> tuple[Layout, Layout]:
    """The flat layouts of the dataset's observation and action spaces (errors name the dataset)."""
    where = f"Minari dataset {dataset_id!r}"
    obs = layout(dataset.observation_space, f"{where}: observation space")
    act = dataset.action_space
    if not isinstance(act, gym.spaces.Box | gym.spaces.Discrete):
        raise SchemaError(f"{where}: action space {act}; symsweep takes Box and Discrete actions")
    return obs, layout(act, f"{where}: action space")


def dataset_files(dataset_id: str) -> list[Path]:
    """Every file of the dataset (its data and metadata), sorted: what its fingerprint covers."""
    data = dataset_dir(dataset_id) / "data"
    return sorted(p for p in data.rglob("*") if p.is_file())


def env_spec_id(dataset: Any) -> str | None:
    """The gymnasium ID of the env the dataset was recorded from, if it records one."""
    spec = dataset.env_spec
    return None if spec is None else str(spec.id)
