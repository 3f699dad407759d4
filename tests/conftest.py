"""Shared fixtures. What tests import lives in ``tests/helpers/``."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def empty_mlflow_store(tmp_path_factory) -> Path:
    """An ``mlflow.db`` that MLflow itself created and migrated, and nothing else, made once per
    test process: creating one (its tables, then every schema migration) costs each CLI run some
    3 s of a 2-core CI machine, and a copy of it is what every fresh directory's first command
    makes anyway."""
    from mlflow.tracking import MlflowClient

    path = tmp_path_factory.mktemp("mlflow-store") / "mlflow.db"
    MlflowClient(tracking_uri=f"sqlite:///{path}").search_experiments()
    return path


@pytest.fixture
def workdir(tmp_path: Path, empty_mlflow_store: Path) -> Path:
    """A working directory for one test's CLI runs: its own mlflow.db (created and empty), data/
    and outputs/. Tests of what a first command does in an empty directory use ``fresh_workdir``."""
    shutil.copyfile(empty_mlflow_store, tmp_path / "mlflow.db")
    return tmp_path


@pytest.fixture
def fresh_workdir(tmp_path: Path) -> Path:
    """An empty working directory: the command under test creates the MLflow store itself."""
    return tmp_path
