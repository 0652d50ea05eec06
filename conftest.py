"""Shared fixtures: the real dataset (fetched by `make test`) and a scratch project.

The tests and the doctests see only what the repository ships: ``$HLSTUDY_ROOT`` points at
a scratch project holding the shipped cohort and codebook (a lab's own cohorts in the
checkout's ``ratings/`` stay out of every test) and a link to the dataset.
"""

from __future__ import annotations

import atexit
import os
import re
import shutil
import tempfile
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

REPO = Path(__file__).resolve().parent
#: What the repository ships of ratings/ and questionnaires/.
SHIPPED = ("ratings/simulated-paper", "ratings/simulated-forced-choice", "ratings/README.md", "questionnaires")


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


def slider_export(path: Path, n_raters: int = 12) -> Path:
    """A real-looking cohort's long export (not the simulator's values): slider 0-100, one decimal,
    seeded; ``path`` gets columns participant, character, rating."""
    import numpy as np
    import pandas as pd

    from hlstudy.characters import CHAR_IDS

    rng = np.random.default_rng(2027)
    leniency = rng.normal(0, 12, n_raters)
    values = np.clip(70 + leniency[:, None] + rng.normal(0, 18, (n_raters, 52)), 0, 100).round(1)
    pd.DataFrame({"participant": np.repeat([f"L{i:02d}" for i in range(n_raters)], 52),
                  "character": np.tile(CHAR_IDS, n_raters), "rating": values.ravel()}).to_csv(path, index=False)
    return path


#: Words that end in "s" and are singular (a count of one may take them).
_SINGULAR_S = {"analysis", "class", "process", "status", "axis", "yes", "plus", "less", "bias", "focus", "basis",
               "ms", "days", "series", "gaussian's", "lmertest's"}
#: A count other than one with a singular noun: "0 file", "52 character".
_MANY_SINGULAR = re.compile(r"(?<![\d.,:/-])(?:0|[2-9]|[1-9]\d+|\d{1,3}(?:,\d{3})+) (file|rater|rating|character|"
                            r"row|step|cell|answer|cohort|item|trajectory|value|observation|level|column|trial|"
                            r"session|folder|note|stroke|participant|demonstration|score)\b(?![-'(])")
_ONE_ANY_PLURAL = re.compile(r"(?<![\d.,:/-])1 ([a-z]+s)\b(?![-'(])")
#: R's own wording, kept as R prints it.
_R_WORDING = ("observation(s) deleted due to missingness", "refitting model(s) with ML")


def wording_slips(text: str) -> list[str]:
    """The number slips, glued notes and repeated notes in a command's output."""
    found = [m.group(0) for m in _ONE_ANY_PLURAL.finditer(text) if m.group(1) not in _SINGULAR_S]
    found += [m.group(0) for m in _MANY_SINGULAR.finditer(text)]
    plain = text
    for wording in _R_WORDING:
        plain = plain.replace(wording, "")
    found += re.findall(r"\w+\(s\)", plain)
    found += re.findall(r"\d(?:note|Note|warning|Warning):", text)
    notes = [line.strip() for line in text.splitlines() if line.strip().startswith("note:")]
    found += [f"twice: {n}" for n in {n for n in notes if notes.count(n) > 1}]
    return found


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
