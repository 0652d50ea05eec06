"""A killed or concurrent ``cohort add`` leaves the old cohort or the new one, never a half."""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hlstudy import atomic
from hlstudy.characters import CHAR_IDS
from hlstudy.cohorts.folders import load_cohort
from hlstudy.cohorts.intake import add_cohort
from hlstudy.cohorts.overview import cohort_overview
from hlstudy.paths import ProjectPaths

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def project(tmp_path) -> ProjectPaths:
    (tmp_path / "questionnaires").mkdir()
    shutil.copy(REPO / "questionnaires" / "codebook.toml", tmp_path / "questionnaires" / "codebook.toml")
    return ProjectPaths.at(tmp_path)


def _ratings_file(path: Path, n_raters: int, seed: int) -> Path:
    rng = np.random.default_rng(seed)
    pd.DataFrame({"rater": np.repeat([f"P{i:04d}" for i in range(n_raters)], 52),
                  "character": np.tile(CHAR_IDS, n_raters),
                  "value": rng.integers(0, 101, n_raters * 52)}).to_csv(path, index=False)
    return path


def _command(project: ProjectPaths, source: Path) -> list[str]:
    return [sys.executable, "-m", "hlstudy.cli", "--root", str(project.root), "cohort", "add", str(source),
            "--name", "big", "--raw-min", "0", "--raw-max", "100", "--replace"]


def _state(project: ProjectPaths) -> int:
    """Raters of the one visible cohort; fails on anything half-written or unreadable."""
    overview, problems = cohort_overview(project)
    assert problems == []
    visible = sorted(p.name for p in project.ratings.iterdir() if not p.name.startswith("."))
    assert visible == ["big"] and overview["cohort"].tolist() == ["big"]
    return int(overview["raters"].iloc[0])


@pytest.mark.slow
def test_sigkill_at_20_random_moments_leaves_old_or_new(project, tmp_path):
    add_cohort(project, _ratings_file(tmp_path / "old.csv", 3, 1), "big", 0, 100)
    large = _ratings_file(tmp_path / "large.csv", 2000, 2)  # 104,000 ratings
    started = time.perf_counter()
    subprocess.run(_command(project, large), check=True, capture_output=True)
    duration = time.perf_counter() - started
    add_cohort(project, tmp_path / "old.csv", "big", 0, 100, replace=True)
    rng = np.random.default_rng(20261214)
    delays = np.sort(rng.uniform(0.0, 1.2 * duration, 20))
    delays[0], delays[-1] = 0.0, np.inf  # certainly before anything; the last one runs to its end
    seen = []
    for delay in delays:
        process = subprocess.Popen(_command(project, large), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        if np.isfinite(delay):
            time.sleep(delay)
            process.send_signal(signal.SIGKILL)
        process.wait()
        raters = _state(project)
        assert raters in (3, 2000)
        seen.append(raters)
        load_cohort(project.ratings / "big")  # and it reads in full
    assert seen[0] == 3 and seen[-1] == 2000
    report = add_cohort(project, tmp_path / "old.csv", "big", 0, 100, replace=True)
    assert report.n_raters == 3 and _state(project) == 3
    assert [p.name for p in project.ratings.iterdir() if p.name.startswith(atomic.STAGING_PREFIX)] == []


def test_without_an_atomic_swap_the_fallback_still_replaces_whole_folders(project, tmp_path, monkeypatch):
    add_cohort(project, _ratings_file(tmp_path / "a.csv", 3, 1), "big", 0, 100)
    monkeypatch.setattr(atomic, "exchange_paths", lambda a, b: False)
    add_cohort(project, _ratings_file(tmp_path / "b.csv", 5, 2), "big", 0, 100, replace=True)
    assert _state(project) == 5
    assert [p.name for p in project.ratings.iterdir() if p.name.startswith(".hlstudy-")] == []


def test_a_failure_while_staging_leaves_the_old_cohort(project, tmp_path, monkeypatch):
    add_cohort(project, _ratings_file(tmp_path / "a.csv", 3, 1), "big", 0, 100)

    def broken(staged, target):
        raise OSError("disk full")

    monkeypatch.setattr("hlstudy.cohorts.folders.commit_folder", broken)
    with pytest.raises(OSError, match="disk full"):
        add_cohort(project, _ratings_file(tmp_path / "b.csv", 5, 2), "big", 0, 100, replace=True)
    assert _state(project) == 3
    assert [p.name for p in project.ratings.iterdir() if p.name.startswith(".hlstudy-staging")] == []


@pytest.mark.slow
def test_two_concurrent_adds_end_in_one_whole_cohort(project, tmp_path):
    add_cohort(project, _ratings_file(tmp_path / "a.csv", 3, 1), "big", 0, 100)
    sources = [_ratings_file(tmp_path / f"c{k}.csv", n, k) for k, n in ((1, 400), (2, 700))]
    processes = [subprocess.Popen(_command(project, s), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
                 for s in sources]
    errors = [p.communicate()[1].decode() for p in processes]
    assert [p.returncode for p in processes] == [0, 0], errors
    assert _state(project) in (400, 700)
