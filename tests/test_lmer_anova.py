"""hl.anova, hl.compare and hl.r2 against lmerTest 3.1.3, lme4 1.1.31 and performance 0.10.2
(tests/R/lmer_anova.R wrote tests/R/lmer_anova.json)."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import hlstudy as hl
from hlstudy.models import ModelError
from hlstudy.models.inference.anova import type1_contrasts, type3_contrasts

R_DIR = Path(__file__).parent / "R"
REFERENCE = json.loads((R_DIR / "lmer_anova.json").read_text())
FILES = {"data_slopes.csv": R_DIR / "data_slopes.csv", "sleepstudy.csv": R_DIR / "lme4_data" / "sleepstudy.csv"}


def _read(name: str) -> pd.DataFrame:
    data = pd.read_csv(FILES[name])
    if "Subject" in data:
        data["Subject"] = data["Subject"].astype(str)
    return data


@pytest.mark.parametrize("case", REFERENCE["anova"], ids=[c["name"] for c in REFERENCE["anova"]])
def test_f_tests_agree_with_lmertest(case):
    fit = hl.lmer(case["formula"], _read(case["file"]), reml=case["reml"])
    table = hl.anova(fit, type=case["type"]).table
    assert list(table.index) == list(case["terms"])
    for term, expected in case["terms"].items():
        row = table.loc[term]
        assert row["num_df"] == expected["num_df"]
        for column in ("F", "sum_sq", "mean_sq", "den_df", "p"):
            assert row[column] == pytest.approx(expected[column], rel=1e-5), (term, column)


def test_a_one_df_f_test_is_the_squared_t_test_of_the_summary():
    fit = hl.lmer("score ~ case + feat + (1 + case | rater) + (1 | character)", _read("data_slopes.csv"))
    table, fixed = fit.anova().table, fit.fixed   # the method form of hl.anova
    for term, column in (("case", "caseUppercase"), ("feat", "feat")):
        assert table.loc[term, "F"] == pytest.approx(fixed.loc[column, "t"] ** 2, rel=1e-12)
        assert table.loc[term, "den_df"] == pytest.approx(fixed.loc[column, "df"], rel=1e-12)
        assert table.loc[term, "p"] == pytest.approx(fixed.loc[column, "p"], rel=1e-9)


def test_type3_contrasts_of_a_factor_interaction_test_each_term_at_the_other_s_average():
    """With case contained in case:kind, the type III contrast of case averages over kind's levels:
    it is orthogonal to the interaction's columns in the over-parameterised design."""
    fit = hl.lmer("score ~ case * kind + (1 | rater)", _read("data_slopes.csv"))
    contrasts = type3_contrasts(fit)
    assert {t: c.shape for t, c in contrasts.items()} == {"case": (1, 6), "kind": (2, 6), "case:kind": (2, 6)}
    np.testing.assert_allclose(contrasts["case:kind"][:, [4, 5]], np.eye(2))
    one_term = hl.lmer("Reaction ~ Days + (1 | Subject)", _read("sleepstudy.csv"))
    np.testing.assert_array_equal(type3_contrasts(one_term)["Days"], type1_contrasts(one_term)["Days"])


def test_compare_agrees_with_lme4_anova():
    ref = REFERENCE["compare"]
    data = _read("sleepstudy.csv")
    fits = [hl.lmer(f, data) for f in ("Reaction ~ Days + (Days | Subject)", "Reaction ~ Days + (1 | Subject)",
                                       "Reaction ~ Days + (Days || Subject)")]
    result = hl.compare(*fits)   # any order: sorted by parameters, as lme4 sorts them
    table = result.table
    assert result.refitted and list(table["npar"]) == ref["npar"]
    for column in ("AIC", "BIC", "logLik", "deviance"):
        np.testing.assert_allclose(table[column], ref[column], rtol=1e-8)
    np.testing.assert_allclose(table["Chisq"].iloc[1:], ref["Chisq"][1:], rtol=1e-5)
    np.testing.assert_allclose(table["p"].iloc[1:], ref["p"][1:], rtol=1e-5)
    assert np.isnan(table["p"].iloc[0]) and result.to_dict()["models"][0]["p"] is None


def test_compare_refuses_different_rows_and_models_that_are_not_nested():
    data = _read("data_slopes.csv")
    a = hl.lmer("score ~ case + (1 | rater)", data)
    b = hl.lmer("score ~ feat + (1 | rater) + (1 | character)", data)
    with pytest.raises(ModelError, match="not nested"):
        hl.compare(a, b)
    c = hl.lmer("score ~ case + (1 | rater) + (1 | character)", data.iloc[100:])
    with pytest.raises(ModelError, match="different numbers of observations"):
        hl.compare(a, c)
    with pytest.raises(ModelError, match="type 3"):
        hl.anova(a, type=2)


@pytest.mark.parametrize("case", REFERENCE["r2"], ids=[c["name"] for c in REFERENCE["r2"]])
def test_r2_agrees_with_performance(case):
    fit = hl.lmer(case["formula"], _read(case["file"]))
    values = hl.r2(fit)
    assert values["marginal"] == pytest.approx(case["marginal"], rel=1e-5)
    assert values["conditional"] == pytest.approx(case["conditional"], rel=1e-5)
    assert 0 <= values["marginal"] <= values["conditional"] <= 1
