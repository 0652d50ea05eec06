"""Report benchmark: the time of each step of `hlstudy report` (`make bench`).

Goal: the whole report in under 3 minutes on this machine (2 cores).  Each step runs once
into a scratch folder; pytest-benchmark prints one row per step.
"""

import shutil
from pathlib import Path

import pytest

from hlstudy.cohorts.folders import select_cohorts
from hlstudy.paths import ProjectPaths
from hlstudy.report import STEPS, ReportContext

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def project(dataset_dir, tmp_path_factory):
    root = tmp_path_factory.mktemp("bench-project")
    for folder in ("ratings", "questionnaires"):
        shutil.copytree(REPO / folder, root / folder)
    return ProjectPaths.at(root, dataset_dir)


@pytest.mark.parametrize("step", STEPS, ids=[s.name for s in STEPS])
def test_report_step(benchmark, project, step, tmp_path):
    context = ReportContext(project, tmp_path, select_cohorts(project))
    written = benchmark.pedantic(step.run, args=(context,), rounds=1, iterations=1)
    assert written
