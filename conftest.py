"""Shared fixtures: the real dataset (fetched by `make test`) and a scratch project."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

REPO = Path(__file__).resolve().parent


def _dataset_dir() -> Path | None:
    for candidate in (os.environ.get("HLSTUDY_DATA_DIR"), REPO / "demonstrations",
                      os.environ.get("HLSTUDY_DATA_FROM")):
        if candidate and (Path(candidate) / "human").is_dir():
            return Path(candidate)
    return None


@pytest.fixture(scope="session")
def dataset_dir() -> Path:
    """The verified public dataset (``human/``, ``generated/``)."""
    found = _dataset_dir()
    if found is None:
        pytest.fail("dataset not found: run `make data` (or set HLSTUDY_DATA_FROM)")
    return found


@pytest.fixture(scope="session")
def demonstrations(dataset_dir):
    from hlstudy.data import load_demonstrations

    return load_demonstrations(dataset_dir / "human")


@pytest.fixture(scope="session")
def generated(dataset_dir):
    from hlstudy.data import load_generated

    return load_generated(dataset_dir / "generated")
