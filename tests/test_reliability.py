"""The six ICCs against psych (tests/R/icc.R), with and without missing cells; bad inputs."""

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
    assert icc["ICC2_1"]["value"] == pytest.approx(ref["ICC2"], rel=1e-5)
    assert icc["ICC2_k"]["value"] == pytest.approx(ref["ICC2k"], rel=1e-5)
    np.testing.assert_allclose(icc["ICC2_1"]["ci95"], [ref["ICC2_low"], ref["ICC2_high"]], rtol=1e-4)
    assert "psych's lmer=TRUE" in icc["method_text"] and "163 of 1092 cells missing" in icc["method_text"]


@pytest.mark.parametrize("data, key, method, rtol", [("complete", "complete_forms", "anova", 1e-6),
                                                     ("incomplete", "missing_forms", "lmer", 1e-4)])
def test_all_six_forms_and_their_bounds_agree_with_psych(request, data, key, method, rtol):
    table = icc(request.getfixturevalue(data), targets="character", raters="rater").set_index("Type")
    ref = REFERENCE[key]
    assert list(table.index) == list(ref) == ["ICC1", "ICC2", "ICC3", "ICC1k", "ICC2k", "ICC3k"]
    assert (table["method"] == method).all()
    for form, expected in ref.items():
        row = table.loc[form]
        assert row["ICC"] == pytest.approx(expected["ICC"], rel=rtol)
        assert row["F"] == pytest.approx(expected["F"], rel=rtol)
        assert (row["df1"], row["df2"]) == (expected["df1"], expected["df2"])
        assert row["pval"] == pytest.approx(expected["p"], rel=rtol * 100, abs=1e-12)
        np.testing.assert_allclose(row["CI95"], [expected["low"], expected["high"]], rtol=rtol)


def test_three_missing_cells_keep_all_52_characters(complete):
    # pingouin drops every character with a missing cell: 49 of 52 would remain.
    holed = complete.drop(index=[0, 100, 200])
    icc = rater_icc(holed, rater="rater", target="character")
    assert icc["n_targets"] == 52 and icc["method"] == "reml"
    assert icc["ICC2_1"]["value"] == pytest.approx(REFERENCE["complete"]["ICC2"], rel=0.02)


def test_pingouin_s_forms_are_psych_s_under_other_names(complete):
    ours = icc(complete, targets="character", raters="rater", ratings="score").set_index("Type")
    theirs = pg.intraclass_corr(complete, targets="character", raters="rater", ratings="score").set_index("Type")
    names = {"ICC1": "ICC(1,1)", "ICC2": "ICC(A,1)", "ICC3": "ICC(C,1)", "ICC1k": "ICC(1,k)", "ICC2k": "ICC(A,k)",
             "ICC3k": "ICC(C,k)"}
    for form, theirs_name in names.items():
        for column in ("ICC", "F", "pval"):
            assert ours.loc[form, column] == pytest.approx(theirs.loc[theirs_name, column], rel=1e-9)
        # pingouin rounds its interval to two decimals; ours is psych's, unrounded
        np.testing.assert_allclose(np.round(ours.loc[form, "CI95"], 2), theirs.loc[theirs_name, "CI95"], atol=0.011)


@pytest.mark.parametrize("frame, message", [
    (pd.DataFrame({"rater_key": ["a"] * 3, "char_id": ["A", "B", "C"], "score": [1.0, 2, 3]}), "2 raters"),
    (pd.DataFrame({"rater_key": ["a", "b", "a", "b"], "char_id": ["A", "A", "B", "B"], "score": [5.0] * 4}),
     "same value"),
])
def test_degenerate_ratings_are_a_clear_error(frame, message):
    with pytest.raises(ReliabilityError, match=message):
        rater_icc(frame)


@pytest.mark.parametrize("change, message", [
    (lambda d: d.drop(columns="score"), "no column 'score'"),
    (lambda d: d.assign(score=d["score"].astype(str).where(d.index != 7, "n/a")), "holds text: 'n/a' in row 7"),
    (lambda d: pd.concat([d, d.iloc[[3]]]), "was rated 2 times by rater"),
])
def test_bad_rating_tables_name_the_problem(complete, change, message):
    with pytest.raises(ReliabilityError, match=message):
        icc(change(complete), targets="character", raters="rater")
