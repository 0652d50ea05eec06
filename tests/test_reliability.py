"""ICC(2,1) and ICC(2,k) against psych (tests/R/icc.R), with and without missing cells."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pingouin as pg
import pytest

from hlstudy.models.reliability import ReliabilityError, icc, rater_icc

R = Path(__file__).resolve().parent / "R"
REFERENCE = json.loads((R / "icc.json").read_text())


@pytest.fixture(scope="module")
def complete() -> pd.DataFrame:
    return pd.read_csv(R / "data_case.csv")


@pytest.fixture(scope="module")
def incomplete(complete) -> pd.DataFrame:
    rows = pd.read_csv(R / "icc_dropped_rows.csv")["row"].to_numpy() - 1  # R's rows are 1-based
    return complete.drop(index=rows)


def test_complete_data_matches_psych_anova_and_f_intervals(complete):
    icc = rater_icc(complete, rater="rater", target="character")
    ref = REFERENCE["complete"]
    assert icc["method"] == "anova" and icc["n_missing_cells"] == 0
    assert icc["ICC2_1"]["value"] == pytest.approx(ref["ICC2"], rel=1e-10)
    assert icc["ICC2_k"]["value"] == pytest.approx(ref["ICC2k"], rel=1e-10)
    np.testing.assert_allclose(icc["ICC2_1"]["ci95"], [ref["ICC2_low"], ref["ICC2_high"]], rtol=1e-9)
    np.testing.assert_allclose(icc["ICC2_k"]["ci95"], [ref["ICC2k_low"], ref["ICC2k_high"]], rtol=1e-9)
    # pingouin gives the same point estimates but rounds its intervals to two decimals.
    theirs = pg.intraclass_corr(complete, targets="character", raters="rater", ratings="score").set_index("Type")
    assert theirs.loc["ICC(A,1)", "ICC"] == pytest.approx(icc["ICC2_1"]["value"], rel=1e-10)
    assert icc["ICC2_1"]["ci95"][0] != round(icc["ICC2_1"]["ci95"][0], 2)


def test_missing_cells_use_reml_components_as_psych_lmer(incomplete):
    icc = rater_icc(incomplete, rater="rater", target="character")
    ref = REFERENCE["missing"]
    assert icc["method"] == "reml" and icc["n_missing_cells"] == REFERENCE["n_dropped"] == 163
    # lme4 and hlstudy's engine agree on REML variance components to about 1e-6.
    assert icc["ICC2_1"]["value"] == pytest.approx(ref["ICC2"], rel=1e-4)
    assert icc["ICC2_k"]["value"] == pytest.approx(ref["ICC2k"], rel=1e-4)
    # The bootstrap interval: seeded, around the estimate, near psych's approximate F interval.
    low, high = icc["ICC2_1"]["ci95"]
    assert low < icc["ICC2_1"]["value"] < high
    assert abs(low - ref["ICC2_low"]) < 0.01 and abs(high - ref["ICC2_high"]) < 0.01
    assert "parametric bootstrap" in icc["method_text"] and "163 of 1092 cells missing" in icc["method_text"]
    again = rater_icc(incomplete, rater="rater", target="character")
    assert again["ICC2_1"]["ci95"] == icc["ICC2_1"]["ci95"]


def test_three_missing_cells_keep_all_52_characters(complete):
    # pingouin drops every character with a missing cell: 49 of 52 would remain.
    holed = complete.drop(index=[0, 100, 200])
    icc = rater_icc(holed, rater="rater", target="character")
    assert icc["n_targets"] == 52 and icc["method"] == "reml"
    assert icc["ICC2_1"]["value"] == pytest.approx(REFERENCE["complete"]["ICC2"], rel=0.02)


def test_icc_is_laid_out_like_pingouin_and_agrees_with_it(complete):
    ours = icc(complete, targets="character", raters="rater", ratings="score").set_index("Type")
    theirs = pg.intraclass_corr(complete, targets="character", raters="rater", ratings="score").set_index("Type")
    assert list(ours.index) == ["ICC(A,1)", "ICC(A,k)"]
    assert list(theirs.columns) == list(ours.columns[:-1]) and ours.columns[-1] == "method"
    for kind in ours.index:
        for column in ("ICC", "F", "pval"):
            assert ours.loc[kind, column] == pytest.approx(theirs.loc[kind, column], rel=1e-9)
        assert (ours.loc[kind, "df1"], ours.loc[kind, "df2"]) == (theirs.loc[kind, "df1"], theirs.loc[kind, "df2"])
        # pingouin rounds its interval to two decimals; ours is psych's, unrounded
        np.testing.assert_allclose(np.round(ours.loc[kind, "CI95"], 2), theirs.loc[kind, "CI95"])
    ref = REFERENCE["complete"]
    np.testing.assert_allclose(ours.loc["ICC(A,1)", "CI95"], [ref["ICC2_low"], ref["ICC2_high"]], rtol=1e-9)


def test_icc_with_missing_cells_has_no_f_test(incomplete):
    table = icc(incomplete, targets="character", raters="rater")
    assert (table["method"] == "reml").all() and table["F"].isna().all() and table["df1"].isna().all()
    assert table.loc[0, "ICC"] == pytest.approx(REFERENCE["missing"]["ICC2"], rel=1e-4)


@pytest.mark.parametrize("frame, message", [
    (pd.DataFrame({"rater_key": ["a"] * 3, "char_id": ["A", "B", "C"], "score": [1.0, 2, 3]}), "2 raters"),
    (pd.DataFrame({"rater_key": ["a", "b", "a", "b"], "char_id": ["A", "A", "B", "B"], "score": [5.0] * 4}),
     "same value"),
])
def test_degenerate_ratings_are_a_clear_error(frame, message):
    with pytest.raises(ReliabilityError, match=message):
        rater_icc(frame)
