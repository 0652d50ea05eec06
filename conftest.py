"""Shared fixtures: the real dataset (fetched by `make test`) and a scratch project.

The tests and the doctests see only what the repository ships: ``$HLSTUDY_ROOT`` points at
a scratch project holding the shipped cohort and codebook (a lab's own cohorts in the
checkout's ``ratings/`` stay out of every test) and a link to the dataset.
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

REPO = Path(__file__).resolve().parent
#: What the repository ships of ratings/ and questionnaires/.
SHIPPED = ("ratings/simulated-paper", "ratings/README.md", "questionnaires")


def copy_shipped(root: Path) -> Path:
    """A project folder at ``root`` with the repository's shipped cohort and codebook only."""
    for item in SHIPPED:
        source, target = REPO / item, Path(root) / item
        if source.is_dir():
            shutil.copytree(source, target)
        elif source.is_file():
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target)
    return Path(root)


def _dataset_dir() -> Path | None:
    for candidate in (os.environ.get("HLSTUDY_DATA_DIR"), REPO / "demonstrations",
                      os.environ.get("HLSTUDY_DATA_FROM")):
        if candidate and (Path(candidate) / "human").is_dir():
            return Path(candidate)
    return None


def shipped_root() -> Path:
    """The scratch project of this test session (the shipped cohort and codebook, the dataset)."""
    return Path(os.environ["HLSTUDY_ROOT"])


def _scratch_project() -> None:
    if os.environ.get("HLSTUDY_ROOT"):  # the user chose a project: keep it
        return
    scratch = Path(tempfile.mkdtemp(prefix="hlstudy-tests-"))
    atexit.register(shutil.rmtree, scratch, ignore_errors=True)
    project = copy_shipped(scratch / "project")
    found = _dataset_dir()
    if found is not None:
        (project / "demonstrations").symlink_to(found.resolve(), target_is_directory=True)
    os.environ["HLSTUDY_ROOT"] = str(project)


_scratch_project()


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


def pytest_configure(config) -> None:
    """Under ``make test``'s two workers each worker gets its own CPU: the report's own worker
    pools and BLAS then size themselves to one CPU instead of every worker using them all
    (four processes on two cores ran slower than one)."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    count = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1") or 1)
    if not worker.startswith("gw") or count < 2 or not hasattr(os, "sched_setaffinity"):
        return
    cpus = sorted(os.sched_getaffinity(0))
    if len(cpus) < count:
        return
    share = set(cpus[int(worker[2:]) % count::count])
    os.sched_setaffinity(0, share)
    from threadpoolctl import threadpool_limits

    threadpool_limits(len(share))
