"""Shared fixtures. What tests import lives in ``tests/helpers/``."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    """A fresh working directory for one CLI run: its own mlflow.db, data/ and outputs/."""
    return tmp_path
