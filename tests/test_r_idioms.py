"""What an R user writes without thinking (issue 39), against R (tests/R/r_idioms.R -> r_idioms.json:
lme4 1.1-31, lmerTest 3.1-3, emmeans 1.8.4-1, ordinal 2022.11-16, on lme4's sleepstudy and ordinal's
soup and wine): results that print as R prints them, factor levels as the user set them, R's
functions inside formulas, emmeans' specs, the ddf names, swapped arguments."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import hlstudy as hl
from hlstudy.models.design import ModelError

HERE = Path(__file__).resolve().parent
REF = json.loads((HERE / "R" / "r_idioms.json").read_text())
SLEEP = pd.read_csv(HERE / "R" / "lme4_data" / "sleepstudy.csv").assign(
    t=lambda d: np.exp(d["Days"] / 10))


def soup_data() -> pd.DataFrame:
    """ordinal's soup as r_idioms.R sets it: GENDER's levels Male, Female; AGEGROUP ordered."""
    soup = pd.read_csv(HERE / "R" / "ordinal_data" / "soup.csv")
    soup["GENDER"] = pd.Categorical(soup["GENDER"], categories=["Male", "Female"])
    soup["AGEGROUP"] = pd.Categorical(soup["AGEGROUP"], categories=sorted(soup["AGEGROUP"].unique()), ordered=True)
    soup["sure"] = soup["SURENESS"].astype(float)
    return soup


def r_lines(lines: list[str]) -> list[str]:
    """R's printed lines as hlstudy prints them: no trailing spaces, no ``Data:`` line (R names the
    variable the data were in; hlstudy is given a frame), ASCII quotes in the significance legend."""
    return [line.rstrip().replace("\u2018", "'").replace("\u2019", "'") for line in lines
            if not line.strip().lower().startswith("data:")]


# --- 1. results print as R prints them -----------------------------------------------------------
def test_a_linear_mixed_fit_prints_as_lme4_prints_it():
    reml = hl.lmer("Reaction ~ Days + (Days | Subject)", SLEEP)
    ml = hl.lmer("Reaction ~ Days + (1 | Subject)", SLEEP, reml=False)
    assert repr(reml).splitlines() == r_lines(REF["print"]["lmer_reml"])
    assert str(ml).splitlines() == r_lines(REF["print"]["lmer_ml"])


def test_f_tests_and_comparisons_print_as_lmertest_and_lme4_print_them():
    fit = hl.lmer("Reaction ~ Days + (Days | Subject)", SLEEP)
    assert repr(hl.anova(fit)).splitlines() == r_lines(REF["print"]["anova"])
    small = hl.lmer("Reaction ~ Days + (1 | Subject)", SLEEP, reml=False)
    large = hl.lmer("Reaction ~ Days + (Days | Subject)", SLEEP, reml=False)
    ours = repr(hl.anova(small, large)).splitlines()
    theirs = [line.replace("m_slopes", "m2").replace("m_ml", "m1") for line in r_lines(REF["print"]["compare"])]
    # R names the models by their variables (m_ml, m_slopes); hlstudy m1, m2: compare the numbers' columns
    assert [line.split() for line in ours] == [line.split() for line in theirs]


def test_an_ordinal_fit_prints_as_ordinal_prints_it():
    wine = pd.read_csv(HERE / "R" / "ordinal_data" / "wine.csv")
    ours = repr(hl.clmm("rating ~ temp + contact + (1 | judge)", wine)).splitlines()
    theirs = r_lines(REF["print"]["clmm"])
    # ordinal adds the optimiser's iterations and gradient (niter, max.grad) to the statistics line
    stats = theirs.index(" link  threshold nobs logLik AIC    niter    max.grad")
    assert ours[:stats] == theirs[:stats]
    assert ours[stats].split() == theirs[stats].split()[:5] and ours[stats + 1].split() == theirs[stats + 1].split()[:5]
    assert ours[stats + 2:] == [line for line in theirs[stats + 2:]]


def test_every_result_prints_itself_and_shows_html_not_a_dataclass():
    fit = hl.lmer("Reaction ~ Days + (Days | Subject)", SLEEP)
    results = {"lmer": fit, "anova": hl.anova(fit), "emmeans": hl.emmeans(fit, "Days", at={"Days": [0, 9]}),
               "compare": hl.compare(hl.lmer("Reaction ~ Days + (1 | Subject)", SLEEP), fit),
               "clmm": hl.clmm("score ~ item + (1 | rater)",
                               hl.load_questionnaires().query("table == 'collaboration'")),
               "ordbeta": hl.ordbeta("score ~ case + (1 | rater_key) + (1 | char_id)", hl.load_ratings())}
    for name, result in results.items():
        text = repr(result)
        assert "=" not in text.splitlines()[0] or name == "ordbeta", (name, text[:80])   # no Class(field=...)
        assert "cov_beta" not in text and "array(" not in text and "ModelFrame" not in text, name
        assert result.summary() and not result.summary().lstrip().startswith("{"), name   # text, not JSON
        html = result._repr_html_()
        assert html.startswith('<div class="hlstudy-result">') and "<script" not in html, name
    assert "<table" in results["anova"]._repr_html_() and "<table" in results["emmeans"]._repr_html_()
    assert repr(results["ordbeta"]).startswith("SIMULATED DATA")
    assert results["anova"].table.loc["Days", "F"] == pytest.approx(45.853, abs=1e-3)   # the table a user indexes


@pytest.mark.slow
def test_a_notebook_shows_each_result_and_figure_as_its_last_line(tmp_path, dataset_dir, monkeypatch):
    """Executed without ``%matplotlib inline``: each cell's last line is displayed readably."""
    from nbclient import NotebookClient
    from nbformat.v4 import new_code_cell, new_notebook

    sleep = tmp_path / "sleep.csv"
    SLEEP.to_csv(sleep, index=False)
    cells = ["import pandas as pd, hlstudy as hl\n"
             f"d = pd.read_csv({str(sleep)!r})\nm = hl.lmer('Reaction ~ Days + (Days | Subject)', d)\nm",
             "hl.anova(m)", "hl.emmeans(m, 'pairwise ~ Days', at={'Days': [0, 9]})",
             "hl.compare(hl.lmer('Reaction ~ Days + (1 | Subject)', d), m)", "hl.diagnostics_figure(m)"]
    book = new_notebook(cells=[new_code_cell(c) for c in cells])
    monkeypatch.setenv("HLSTUDY_DATA_DIR", str(dataset_dir))
    monkeypatch.delenv("MPLBACKEND", raising=False)
    NotebookClient(book, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    shown = [next(o for o in c.outputs if o.output_type == "execute_result")["data"] for c in book.cells]
    assert shown[0]["text/plain"].startswith("Linear mixed model fit by REML ['lmerModLmerTest']")
    assert shown[1]["text/plain"].startswith("Type III Analysis of Variance Table with Satterthwaite's method")
    assert "$contrasts" in shown[2]["text/plain"] and "Days9 - Days0" not in shown[2]["text/plain"]
    assert " Days0 - Days9" in shown[2]["text/plain"]
    assert shown[3]["text/plain"].startswith("refitting model(s) with ML")
    assert all("text/html" in s for s in shown[:4])
    assert "image/png" in shown[4] and len(shown[4]["image/png"]) > 10_000


# --- 2. factor levels as the user set them ----------------------------------------------------------
def test_a_categorical_s_first_category_is_the_reference_in_every_model():
    soup = soup_data()
    ref = REF["soup_gender"]
    fit = hl.clmm(ref["formula"], soup)
    assert list(fit.coefficients.index) == ref["names"]        # GENDERFemale, as R: Male is the reference
    np.testing.assert_allclose(fit.coefficients["estimate"], ref["estimate"], atol=2e-5)
    ordered = REF["lmer_ordered"]
    lin = hl.lmer(ordered["formula"], soup)
    assert list(lin.fixed.index) == ordered["names"]           # AGEGROUP.L, .Q, .C: contr.poly, as R
    np.testing.assert_allclose(lin.fixed["estimate"], ordered["estimate"], atol=1e-7)
    np.testing.assert_allclose(lin.fixed["se"], ordered["se"], rtol=1e-6)
    assert lin.loglik == pytest.approx(ordered["loglik"], abs=1e-6)


def test_sum_contrasts_give_afex_s_coefficients_and_the_same_type_iii_tests():
    ref = REF["lmer_sum"]
    fit = hl.lmer(ref["formula"], soup_data(), contrasts={"PROD": "contr.sum", "GENDER": "sum"})
    assert list(fit.fixed.index) == ref["names"]
    np.testing.assert_allclose(fit.fixed["estimate"], ref["estimate"], atol=1e-8)
    np.testing.assert_allclose(fit.fixed["se"], ref["se"], rtol=1e-6)
    table = hl.anova(fit).table
    np.testing.assert_allclose(table["F"], ref["anova_F"], rtol=1e-6)
    np.testing.assert_allclose(table["den_df"], ref["anova_df"], rtol=1e-6)
    treatment = hl.anova(hl.lmer(ref["formula"], soup_data())).table
    np.testing.assert_allclose(treatment["F"], table["F"], rtol=1e-8)   # type III is coding-free


@pytest.mark.parametrize("spec", ["helmert", "contr.nothing"])
def test_an_unknown_contrast_names_the_choices(spec):
    with pytest.raises(ModelError, match="sum"):
        hl.lmer("sure ~ PROD + (1 | RESP)", soup_data(), contrasts={"PROD": spec})


# --- 3. R's functions inside a formula --------------------------------------------------------------
@pytest.mark.parametrize("case", REF["transforms"], ids=[c["formula"] for c in REF["transforms"]])
def test_formula_functions_give_r_s_terms_and_numbers(case):
    fit = hl.lmer(case["formula"], SLEEP)
    assert list(fit.fixed.index) == case["names"]
    np.testing.assert_allclose(fit.fixed["estimate"], case["estimate"], rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(fit.fixed["se"], case["se"], rtol=1e-5)
    assert fit.loglik == pytest.approx(case["loglik"], abs=1e-6)


def test_marginal_means_are_taken_on_the_original_variable():
    ref = REF["emmeans"]
    poly = hl.emmeans(hl.lmer("Reaction ~ poly(Days, 2) + (1 | Subject)", SLEEP), "Days", at={"Days": [0, 5, 9]})
    np.testing.assert_allclose(poly.means["emmean"], ref["poly"]["emmean"], rtol=1e-9)
    np.testing.assert_allclose(poly.means["se"], ref["poly"]["se"], rtol=1e-6)
    np.testing.assert_allclose(poly.means["df"], ref["poly"]["df"], rtol=1e-6)
    factor = hl.emmeans(hl.lmer("Reaction ~ factor(Days) + (1 | Subject)", SLEEP), "Days")
    assert factor.means["Days"].tolist() == ref["factor"]["levels"]
    np.testing.assert_allclose(factor.means["emmean"], ref["factor"]["emmean"], rtol=1e-9)
    scale = hl.emmeans(hl.lmer("Reaction ~ scale(Days) + (1 | Subject)", SLEEP), "Days", at={"Days": [2, 7]})
    np.testing.assert_allclose(scale.means["emmean"], ref["scale"]["emmean"], rtol=1e-9)
    np.testing.assert_allclose(scale.means["se"], ref["scale"]["se"], rtol=1e-6)


def test_predictions_transform_new_data_with_the_fitted_state():
    fit = hl.lmer("Reaction ~ poly(Days, 2) + scale(Days) + (1 | Subject)", SLEEP)
    rows = SLEEP.iloc[[3, 40, 170]]
    np.testing.assert_allclose(fit.predict(rows.reset_index(drop=True)), fit.fitted[[3, 40, 170]], rtol=1e-12)


@pytest.mark.parametrize("formula, words", [
    ("Reaction ~ spline(Days) + (1 | Subject)", "spline() is not a function hlstudy reads"),
    ("Reaction ~ log(Days) + (1 | Subject)", "log(Days) is not finite for 18 values"),
    ("Reaction ~ poly(Days, 12) + (1 | Subject)", "less than the number of distinct values"),
    ("Reaction ~ log(Days + 1 + (1 | Subject)", "never closed"),
    ("Reaction ~ I(Subject^2) + (1 | Subject)", "needs numbers"),
])
def test_a_formula_function_r_would_refuse_is_a_clear_error(formula, words):
    data = SLEEP.assign(Subject=SLEEP["Subject"].astype(str))
    with pytest.raises(ModelError, match=words.replace("(", r"\(").replace(")", r"\)")):
        hl.lmer(formula, data)


# --- 6. R's idioms ----------------------------------------------------------------------------------
def test_emmeans_formula_specs_and_numeric_at_values_as_emmeans_reads_them():
    ref = REF["idioms"]
    fit = hl.lmer("sure ~ PROD * GENDER + (1 | RESP)", soup_data())
    by = hl.emmeans(fit, "pairwise ~ PROD | GENDER", ddf="Kenward-Roger").contrasts   # emmeans' default for lmer
    assert by["contrast"].tolist() == ref["by_gender"]["contrast"]
    assert by["GENDER"].tolist() == ref["by_gender"]["GENDER"]
    np.testing.assert_allclose(by["estimate"], ref["by_gender"]["estimate"], rtol=1e-7)
    np.testing.assert_allclose(by["df"], ref["by_gender"]["df"], rtol=1e-6)
    np.testing.assert_allclose(by["p"], ref["by_gender"]["p"], rtol=1e-4)   # 1e-31: the two-mean Tukey is the t test
    days = hl.emmeans(hl.lmer("Reaction ~ Days + (Days | Subject)", SLEEP), "revpairwise ~ Days", at={"Days": [0, 5]})
    assert days.contrasts["contrast"].tolist() == [ref["days"]["contrast"]]
    assert days.contrasts["estimate"].iloc[0] == pytest.approx(ref["days"]["estimate"], rel=1e-9)
    assert days.contrasts["df"].iloc[0] == pytest.approx(ref["days"]["df"], rel=1e-6)


@pytest.mark.parametrize("ddf", ["Kenward-Roger", "kenward-roger", "KR", "kenward_roger", "KENWARD-ROGER"])
def test_ddf_is_read_in_any_spelling_r_uses(ddf):
    fit = hl.lmer("Reaction ~ Days + (Days | Subject)", SLEEP)
    assert hl.anova(fit, ddf=ddf).ddf == "kenward-roger"
    assert hl.anova(fit, ddf="Satterthwaite").table["den_df"].iloc[0] == pytest.approx(17.0, abs=1e-6)


def test_anova_of_two_fits_is_the_likelihood_ratio_test():
    small, large = (hl.lmer(f, SLEEP) for f in ("Reaction ~ Days + (1 | Subject)",
                                                "Reaction ~ Days + (Days | Subject)"))
    assert hl.anova(small, large).table["Chisq"].iloc[1] == pytest.approx(42.139, abs=1e-3)
    assert hl.anova(small, large).table.equals(hl.compare(small, large).table)


@pytest.mark.parametrize("call", [lambda: hl.lmer(SLEEP, "Reaction ~ Days + (1 | Subject)"),
                                  lambda: hl.clmm(SLEEP, "Reaction ~ Days + (1 | Subject)"),
                                  lambda: hl.ordbeta(SLEEP, "Reaction ~ Days + (1 | Subject)")])
def test_swapped_arguments_are_named_in_one_line(call):
    with pytest.raises(ModelError) as caught:
        call()
    message = str(caught.value)
    assert "the formula comes first" in message and "\n" not in message and len(message) < 200


# --- 4. --data reads what cohort add reads -------------------------------------------------------------
def test_model_data_reads_a_decimal_comma_file_and_an_xlsx_sheet_as_cohort_add_does(tmp_path, capsys):
    from hlstudy.cli import main

    semicolon = tmp_path / "sleep.csv"
    SLEEP.assign(Reaction=SLEEP["Reaction"].map(lambda v: f"{v:.6f}".replace(".", ","))).to_csv(
        semicolon, sep=";", index=False)
    sheet = tmp_path / "sleep.xlsx"
    SLEEP.to_excel(sheet, index=False)
    fitted = {}
    for path in (semicolon, sheet):
        assert main(["model", "--formula", "Reaction ~ Days + (1 | Subject)", "--data", str(path), "--json"]) == 0
        captured = capsys.readouterr()
        fitted[path.suffix] = json.loads(captured.out)["fixed"]["Days"]["estimate"]
        assert f"{path.name}: read as" in captured.err and "180 rows" in captured.err
        assert ("semicolon-separated" if path.suffix == ".csv" else ".xlsx sheet") in captured.err
    assert fitted[".csv"] == pytest.approx(fitted[".xlsx"], rel=1e-9)
    direct = hl.lmer("Reaction ~ Days + (1 | Subject)", SLEEP).fixed.loc["Days", "estimate"]
    assert fitted[".xlsx"] == pytest.approx(direct, rel=1e-9)


def test_factor_and_levels_on_the_command_line_say_what_a_coefficient_means(tmp_path, capsys):
    from hlstudy.cli import main

    path = tmp_path / "sleep.csv"
    SLEEP.to_csv(path, index=False)
    base = ["model", "--formula", "Reaction ~ Days + (1 | Subject)", "--data", str(path), "--json"]
    assert main([*base, "--factor", "Days"]) == 0
    names = list(json.loads(capsys.readouterr().out)["fixed"])
    assert names[:3] == ["(Intercept)", "Days1", "Days2"]          # R's factor(Days): levels as numbers
    assert main([*base, "--levels", "Days=9,0,1,2,3,4,5,6,7,8"]) == 0
    assert list(json.loads(capsys.readouterr().out)["fixed"])[1] == "Days0"   # 9 is the reference
    assert main([*base, "--levels", "Days=0,1"]) == 2
    assert "are not among the levels given" in capsys.readouterr().err
    assert main([*base, "--ddf", "KR"]) == 0
    assert main([*base, "--ddf", "containment"]) == 2
    assert "choose 'Satterthwaite' or 'Kenward-Roger'" in capsys.readouterr().err


# --- 7. the results paragraph says what the model is ----------------------------------------------------
def test_a_singular_fit_has_no_conditional_r2_as_performance_says():
    ref = REF["r2_singular"]
    fit = hl.lmer("score ~ case + (1 | rater) + (1 | character)", pd.read_csv(HERE / "R" / "data_singular.csv"))
    shares = hl.r2(fit)
    assert fit.singular and ref["singular"] and not ref["conditional"]
    assert shares["marginal"] == pytest.approx(ref["marginal"], rel=1e-6)
    assert np.isnan(shares["conditional"]) and "singular" in shares.note
    assert "Conditional R2: NA" in repr(shares)
    with pytest.raises(ModelError, match="R² \\(Nakagawa\\) is defined here for linear and binomial mixed models"):
        hl.r2(hl.clmm("score ~ item + (1 | rater)", hl.load_questionnaires().query("table == 'collaboration'")))


def test_the_results_paragraph_says_a_reported_fit_is_singular_and_leaves_r2c_undefined():
    from hlstudy.analyses.apa import results_paragraph

    numbers = {"formula": "score ~ case + (1 | rater) + (1 | character)", "structure": "Reported: the "
               "intercepts-only model.", "fixed": {"estimate": 1.0, "se": 0.5, "t": 2.0, "df": 50.0, "p": 0.05},
               "f_test": {"F": 4.0, "num_df": 1, "den_df": 50.0, "p": 0.05},
               "means": [{"case": c, "emmean": 70.0, "se": 2.0, "ci_low": 66.0, "ci_high": 74.0}
                         for c in ("Lowercase", "Uppercase")],
               "contrast": {"contrast": "Lowercase - Uppercase", "estimate": -1.0, "se": 0.5, "t": -2.0, "df": 50.0,
                            "p": 0.05},
               "icc": {f: {"value": 0.5, "low": 0.4, "high": 0.6} for f in ("ICC2", "ICC2k")}, "simulated": False}
    text = results_paragraph(**numbers, r2={"marginal": 0.027, "conditional": float("nan")},
                             singular="rater (Intercept)")
    assert "The fit was singular: the rater (Intercept) variance was estimated at zero" in text
    assert "R²c is not defined for a singular fit" in text and "R²c =" not in text
    plain = results_paragraph(**numbers, r2={"marginal": 0.02, "conditional": 0.3})
    assert "singular" not in plain and "R²c = .300" in plain


def test_the_random_structure_table_puts_the_ml_aic_beside_the_ml_deviance():
    from hlstudy.analyses.random_structure import choose_random_structure

    table = choose_random_structure(hl.load_ratings()).table
    npar = table["parameters"] - 0   # the ML refit estimates the same parameters
    np.testing.assert_allclose(table["ml_aic"], table["ml_deviance"] + 2 * npar, rtol=1e-12)
    assert (table["ml_aic"] > table["ml_deviance"]).all()


# --- 5. post-hoc tests on every model ------------------------------------------------------------------
WINE = pd.read_csv(HERE / "R" / "ordinal_data" / "wine.csv")
ORDBETA = pd.read_csv(HERE / "R" / "data_ordbeta.csv")
POSTHOC = REF["posthoc"]


def test_marginal_means_of_an_ordinal_fit_on_emmeans_three_scales():
    fit = hl.clmm("rating ~ temp * contact + (1 | judge)", WINE)
    # clmm's optimum is ordinal's to ~1e-5 in the parameters (logLik within 4e-6): the means agree to that
    for mode, ref in (("latent", POSTHOC["clmm_latent"]), ("mean.class", POSTHOC["clmm_mean_class"])):
        means = hl.emmeans(fit, "temp", mode=mode).means
        np.testing.assert_allclose(means["emmean"], ref["estimate"], atol=3e-5)
        np.testing.assert_allclose(means["se"], ref["se"], rtol=1e-4)
        assert np.isinf(means["df"]).all() and ref["df"] == ["Inf", "Inf"]
    prob = hl.emmeans(fit, "temp", mode="prob").means.sort_values(["rating", "temp"])
    np.testing.assert_allclose(prob["emmean"], POSTHOC["clmm_prob"]["estimate"], atol=3e-5)
    np.testing.assert_allclose(prob["se"], POSTHOC["clmm_prob"]["se"], rtol=2e-4, atol=1e-6)
    pairs = hl.emmeans(fit, "pairwise ~ temp | contact").contrasts
    np.testing.assert_allclose(pairs["estimate"], POSTHOC["clmm_pairs"]["estimate"], atol=3e-5)
    np.testing.assert_allclose(pairs["p"], POSTHOC["clmm_pairs"]["p"], rtol=1e-3)
    assert "z.ratio" in repr(hl.emmeans(fit, "pairwise ~ temp"))


def test_marginal_means_of_an_ordered_beta_fit_on_the_link_and_the_response_scale():
    fit = hl.ordbeta("score ~ case * x + (1 | rater) + (1 | character)", ORDBETA)
    link = hl.emmeans(fit, "case").means
    np.testing.assert_allclose(link["emmean"], POSTHOC["ordbeta_link"]["estimate"], rtol=1e-5)
    np.testing.assert_allclose(link["se"], POSTHOC["ordbeta_link"]["se"], rtol=1e-4)
    assert link["df"].tolist() == POSTHOC["ordbeta_link"]["df"]   # glmmTMB's residual df, as emmeans
    response = hl.emmeans(fit, "case", type="response").means
    np.testing.assert_allclose(response["emmean"], 100 * np.array(POSTHOC["ordbeta_response"]["estimate"]), rtol=1e-5)
    np.testing.assert_allclose(response["se"], 100 * np.array(POSTHOC["ordbeta_response"]["se"]), rtol=1e-4)


@pytest.mark.parametrize("name", ["joint_clmm", "joint_ordbeta", "joint_lmer"])
def test_joint_tests_of_every_model_as_emmeans_gives_them(name):
    ref = POSTHOC[name]
    fit = {"joint_clmm": lambda: hl.clmm("rating ~ temp * contact + (1 | judge)", WINE),
           "joint_ordbeta": lambda: hl.ordbeta("score ~ case * x + (1 | rater) + (1 | character)", ORDBETA),
           "joint_lmer": lambda: hl.lmer("score ~ case * feat + (1 | rater) + (1 | character)",
                                         pd.read_csv(HERE / "R" / "data_slopes.csv"))}[name]()
    table = hl.joint_tests(fit).table
    assert table.index.tolist() == ref["terms"] and table["df1"].tolist() == ref["df1"]
    # emmeans rounds F to 3 decimals; ordinal's and hlstudy's Laplace optima on wine differ by 4e-6 in
    # logLik (-81.5359597 against -81.5359640), which moves the F by up to 1e-4 relative
    np.testing.assert_allclose(table["F"], ref["F"], atol=6e-4, rtol=2e-4 if name == "joint_clmm" else 0)
    expected_df2 = [np.inf if v == "Inf" else v for v in ref["df2"]]
    np.testing.assert_allclose(table["df2"], expected_df2, atol=6e-3)   # and df2 to 2


def test_likelihood_ratio_tests_of_ordinal_and_ordered_beta_fits():
    small, large = (hl.clmm(f, WINE) for f in ("rating ~ temp + (1 | judge)", "rating ~ temp * contact + (1 | judge)"))
    lrt = hl.anova(small, large).table
    assert lrt["Chisq"].iloc[1] == pytest.approx(POSTHOC["lrt_clmm"]["chisq"], abs=2e-4)
    assert lrt["Df"].iloc[1] == POSTHOC["lrt_clmm"]["df"]
    small, large = (hl.ordbeta(f, ORDBETA) for f in ("score ~ case + (1 | rater) + (1 | character)",
                                                     "score ~ case * x + (1 | rater) + (1 | character)"))
    lrt = hl.compare(small, large).table
    assert lrt["Chisq"].iloc[1] == pytest.approx(POSTHOC["lrt_ordbeta"]["chisq"], abs=2e-4)
    assert lrt["p"].iloc[1] == pytest.approx(POSTHOC["lrt_ordbeta"]["p"], rel=1e-3)


def test_where_r_has_no_answer_for_an_ordinal_fit_one_line_says_so():
    fit = hl.clmm("rating ~ temp + (1 | judge)", WINE)
    for call, words in ((lambda: hl.anova(fit), "use hl.joint_tests(fit)"),
                        (lambda: hl.r2(fit), "performance's r2_nakagawa has no answer for clmm"),
                        (lambda: hl.diagnostics_figure(fit), "has no residuals on the response's scale"),
                        (lambda: hl.emmeans(fit, "temp", mode="linear"), "choose 'latent'")):
        with pytest.raises(ModelError, match=words.replace("(", r"\(").replace(")", r"\)")) as caught:
            call()
        assert "\n" not in str(caught.value)


@pytest.mark.parametrize("fit", [hl.clmm, hl.ordbeta])
def test_an_offset_the_engine_cannot_fit_is_refused_not_dropped(fit):
    data = WINE.assign(n=2.0, score=WINE["rating"] * 20.0)
    formula = ("rating" if fit is hl.clmm else "score") + " ~ temp + offset(log(n)) + (1 | judge)"
    with pytest.raises(ModelError, match=r"offset\(log\(n\)\): hl\.\w+ fits no offset yet"):
        fit(formula, data)


@pytest.mark.parametrize("argv", [["model", "--sheet", "S"], ["model", "--factor", "Days"],
                                  ["likert", "--levels", "item=a,b"]])
def test_data_reading_options_without_a_data_file_are_refused(argv, capsys):
    from hlstudy.cli import main

    assert main(argv) == 2
    assert "--formula" in capsys.readouterr().err
