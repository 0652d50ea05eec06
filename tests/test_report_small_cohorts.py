"""A real cohort of two raters through the report (issue 26): what cannot be estimated says
so in its own cell, and no library warning reaches the terminal.  Before: Table III printed
``-inf (nan)`` (earlier ``61.67 (292649.47)``, p = 1) as an ordinary contrast, and numpy's
and pingouin's ``RuntimeWarning`` lines came out during ``make report``."""

from __future__ import annotations

import warnings

import pandas as pd
import pytest

from conftest import copy_shipped
from hlstudy.cohorts.intake import add_cohort
from hlstudy.library_warnings import collected_warnings, warning_notes
from hlstudy.paths import ProjectPaths
from hlstudy.report import STEPS, run_report


@pytest.fixture(scope="module")
def two_raters(dataset_dir, tmp_path_factory) -> ProjectPaths:
    root = tmp_path_factory.mktemp("two")
    copy_shipped(root)
    paths = ProjectPaths.at(root, dataset_dir)
    shipped = paths.ratings / "simulated-paper"
    ratings = pd.read_csv(shipped / "ratings.csv")
    keep = sorted(ratings["rater"].unique())[:2]
    source = root / "lab.csv"
    ratings[ratings["rater"].isin(keep)].drop(columns=["data", "score"], errors="ignore").assign(
        raw=lambda f: (f["raw"] * 100).round(1)).to_csv(source, index=False)
    answers = pd.read_csv(shipped / "questionnaire.csv")
    questionnaire = root / "answers.csv"
    answers[answers["rater"].isin(keep)].drop(columns=["data"], errors="ignore").to_csv(questionnaire, index=False)
    add_cohort(paths, source, "two-raters", 0, 100, questionnaire=questionnaire, declare_real="a test's two raters",
               allow_duplicate=True)
    return paths


@pytest.mark.slow
def test_two_raters_report_not_estimable_cells_and_no_warning(two_raters, tmp_path, capfd):
    steps = tuple(s for s in STEPS if s.name in ("ratings", "model"))
    out = tmp_path / "out"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a warning that escaped a step would fail it
        code = run_report(two_raters, out, steps=steps, argv=["hlstudy", "report"])
    printed = capfd.readouterr()
    assert code == 0, printed.err
    assert "Warning" not in printed.err and "warn(" not in printed.err
    table = (out / "questionnaire_table_III.md").read_text()
    assert "| not estimable |" in table and "inf (" not in table and "nan" not in table
    assert "is not estimable: its estimate runs off" in table


def test_library_warnings_become_one_note_each():
    import numpy as np

    with collected_warnings() as caught:
        for _ in range(4):
            np.log(np.array([-1.0]))
        np.array([1.0]) / np.array([0.0])
    notes = warning_notes(caught)
    assert notes == ["a library warned (RuntimeWarning from test_report_small_cohorts, 4 times): invalid value "
                     "encountered in log", "a library warned (RuntimeWarning from test_report_small_cohorts): divide "
                     "by zero encountered in divide"]
