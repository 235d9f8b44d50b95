"""Shared fixtures: where the real datasets are, and tiny seeded synthetic data."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]


def shared_data_dir() -> Path | None:
    """The real datasets folder: $SENSORIMOTOR_SHARED_DATA, else ../shared/data beside the repo."""
    env = os.environ.get("SENSORIMOTOR_SHARED_DATA")
    path = Path(env) if env else REPO_ROOT.parent / "shared" / "data"
    return path if path.is_dir() else None


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """Path of the real datasets folder; skips the test when it is absent."""
    path = shared_data_dir()
    if path is None:
        pytest.skip("real datasets not found: set SENSORIMOTOR_SHARED_DATA or place them at ../shared/data")
    return path
