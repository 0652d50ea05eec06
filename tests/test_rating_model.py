"""The study's rating model (a formula fitted by hl.lmer) against lme4/lmerTest (tests/R/reference.R,
char_by_cohort.R) and statsmodels; its rules for terms, cohorts and degenerate ratings; its CLI."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import hlstudy as hl
from conftest import shipped_root
from hlstudy.analyses.rating_model import fit_rating_model, logit_scores
from hlstudy.models import ModelError
from hlstudy.models.mixed import mixed_model
from hlstudy.paths import ProjectPaths
from hlstudy.products.model import model_json

SHIPPED = shipped_root()  # the session's scratch project: only what the repository ships

R_DIR = Path(__file__).parent / "R"
REFERENCE = json.loads((R_DIR / "reference.json").read_text())


def _ratings(name: str) -> pd.DataFrame:
    frame = pd.read_csv(R_DIR / name).rename(columns={"character": "char_id"})
    frame["char_id"] = pd.Categorical(frame["char_id"])
    frame["cohort"] = "reference"
    return frame


@pytest.mark.parametrize("dataset, terms", [("case", ["case"]), ("covariate", ["case", "x"])])
def test_agrees_with_lme4_and_lmertest(dataset, terms):
    ref = REFERENCE[dataset]
    result = fit_rating_model(_ratings(ref["file"]), terms, rater="rater")
    assert result.model.criterion == pytest.approx(ref["reml_criterion"], rel=1e-9)
    for name, expected in ref["fixed"].items():
        row = result.fixed.loc[name]  # R's coefficient names, (Intercept) included
        assert row["estimate"] == pytest.approx(expected["estimate"], rel=1e-3, abs=1e-6)
        assert row["se"] == pytest.approx(expected["se"], rel=1e-2)
        assert row["df"] == pytest.approx(expected["df"], rel=1e-2)
        assert row["p"] == pytest.approx(expected["p"], rel=5e-2)
    for component, value in ref["variance"].items():
        assert result.variances[component] == pytest.approx(value, rel=1e-5)
    assert result.fixed.columns.tolist() == ["estimate", "se", "df", "t", "p", "ci_low", "ci_high", "p_z"]


@pytest.mark.parametrize("dataset, terms", [("case", ["case"]), ("covariate", ["case", "x"])])
def test_mixed_model_fits_a_users_own_frame_as_lmer_does(dataset, terms):
    """The public API on the reference file as it is (columns rater, character, score, ...)."""
    ref = REFERENCE[dataset]
    data = pd.read_csv(R_DIR / ref["file"])
    m = mixed_model(data, dv="score", fixed=terms, groups=("rater", "character"), reml=True)
    assert list(m.fixed.index) == list(ref["fixed"])
    assert list(m.fixed.columns) == ["estimate", "se", "df", "t", "p", "ci_low", "ci_high"]
    for name, expected in ref["fixed"].items():
        assert m.fixed.loc[name, "estimate"] == pytest.approx(expected["estimate"], rel=1e-3, abs=1e-6)
        assert m.fixed.loc[name, "df"] == pytest.approx(expected["df"], rel=1e-2)
    assert m.criterion == pytest.approx(ref["reml_criterion"], rel=1e-9)
    vc = m.varcorr.set_index("grp")
    assert vc.loc["Residual", "vcov"] == pytest.approx(ref["variance"]["residual"], rel=1e-5)
    assert vc.loc["rater", "sdcor"] ** 2 == pytest.approx(ref["variance"]["rater"], rel=1e-5)
    # the 95 % interval is the t interval with Satterthwaite df
    from scipy import stats

    row = m.fixed.iloc[-1]
    assert row["ci_high"] - row["estimate"] == pytest.approx(stats.t.ppf(0.975, row["df"]) * row["se"])
    text = m.summary()
    assert text.splitlines()[0].startswith("Linear mixed model fit by REML. t-tests use Satterthwaite's method")
    assert f"Formula: score ~ {' + '.join(terms)} + (1 | rater) + (1 | character)" in text
    assert f"REML criterion at convergence: {ref['reml_criterion']:.1f}" in text
    assert (f"Number of obs: {len(data)}, groups:  character, 52; rater, {data['rater'].nunique()}") in text
    assert any(line.startswith("(Intercept)") for line in text.splitlines())


def test_factor_levels_are_sorted_unless_a_categorical_orders_them():
    data = pd.read_csv(R_DIR / "data_case.csv")
    data["case"] = data["case"].map({"Uppercase": "upper", "Lowercase": "lower"})
    sorted_levels = mixed_model(data, fixed=["case"], groups=("rater", "character"))
    assert list(sorted_levels.fixed.index) == ["(Intercept)", "caseupper"]
    data["case"] = pd.Categorical(data["case"], categories=["upper", "lower"])
    ordered = mixed_model(data, fixed=["case"], groups=("rater", "character"))
    assert list(ordered.fixed.index) == ["(Intercept)", "caselower"]
    # the same model with the other reference level: the effect changes sign, nothing else
    assert ordered.fixed.loc["caselower", "estimate"] == pytest.approx(
        -sorted_levels.fixed.loc["caseupper", "estimate"], rel=1e-6)
    assert ordered.criterion == pytest.approx(sorted_levels.criterion, rel=1e-9)


def test_mixed_model_names_a_missing_column():
    from hlstudy.models.design import ModelError

    data = pd.read_csv(R_DIR / "data_case.csv")
    with pytest.raises(ModelError, match="no column 'char_id'"):
        mixed_model(data, groups=("rater", "char_id"))
    with pytest.raises(ModelError, match="unknown fixed-effect term 'feature_z'"):
        mixed_model(data, fixed=["case", "feature_z"], groups=("rater", "character"))


def test_covariate_t_test_is_less_optimistic_than_z():
    result = fit_rating_model(_ratings("data_covariate.csv"), ["case", "x"], rater="rater")
    row = result.fixed.loc["x"]
    assert row["p"] > 2 * row["p_z"]


def test_agrees_with_statsmodels_on_unbalanced_data():
    import statsmodels.formula.api as smf

    rng = np.random.default_rng(3)
    a = np.repeat(np.arange(12), 15)
    b = rng.integers(0, 9, size=a.size)
    y = 3 + 2 * (b % 2) + rng.normal(0, 1.5, 12)[a] + rng.normal(0, 1.5, 9)[b] + rng.normal(size=a.size)
    frame = pd.DataFrame({"y": y, "x": (b % 2).astype(float), "a": a, "b": b, "g": 1})
    frame = frame.drop_duplicates(["a", "b"]).reset_index(drop=True)
    ours = hl.lmer("y ~ x + (1 | a) + (1 | b)", frame.astype({"a": str, "b": str}))
    sm = smf.mixedlm("y ~ x", frame, groups="g", re_formula="0",
                     vc_formula={"a": "0 + C(a)", "b": "0 + C(b)"}).fit(reml=True, method=["lbfgs", "powell"])
    assert ours.beta == pytest.approx(sm.fe_params.to_numpy(), rel=1e-4)
    # statsmodels' SEs differ from lme4's conditional ones by ~2e-3 on unbalanced data.
    assert np.sqrt(np.diag(ours.cov_beta)) == pytest.approx(sm.bse_fe.to_numpy(), rel=5e-3)
    vc = ours.varcorr.set_index("grp")["vcov"]
    assert [vc["a"], vc["b"]] == pytest.approx(list(sm.vcomp), rel=1e-3)
    assert vc["Residual"] == pytest.approx(sm.scale, rel=1e-3)


def test_a_singular_fit_is_flagged():
    rng = np.random.default_rng(0)
    a = np.repeat(np.arange(20), 10)
    b = np.tile(np.arange(10), 20)
    noise = rng.normal(size=(20, 10))
    noise -= noise.mean(axis=0, keepdims=True)  # every character mean exactly equal
    data = pd.DataFrame({"y": rng.normal(0, 0.7, 20)[a] + noise.ravel(), "a": a.astype(str), "b": b.astype(str)})
    fit = hl.lmer("y ~ 1 + (1 | a) + (1 | b)", data)
    assert fit.singular and fit.converged
    assert fit.varcorr.set_index("grp").loc["b", "vcov"] == 0.0


def test_the_bootstrap_test_of_a_term_is_seeded_and_is_compare_s():
    data = _ratings("data_covariate.csv").iloc[:600]
    first = fit_rating_model(data, ["case", "x"], rater="rater", bootstrap=5, seed=9, sensitivity=False)
    second = fit_rating_model(data, ["case", "x"], rater="rater", bootstrap=5, seed=9, sensitivity=False)
    assert first.bootstrap == second.bootstrap and set(first.bootstrap) == {"case", "x"}
    test = first.bootstrap["x"]
    assert 1 / 6 <= test["p_boot"] <= 1 and test["df"] == 1 and test["n_boot"] == 5
    from hlstudy.cohorts.study import model_data

    frame = model_data(data, rater="rater")
    smaller = hl.lmer("score ~ case + (1 | rater) + (1 | character)", frame, reml=False)
    table = hl.compare(smaller, first.model, method="bootstrap", n_boot=5, seed=9).table
    assert test["lr"] == table["Chisq"].iloc[1] and test["p_boot"] == table["p_boot"].iloc[1]


def test_logit_offset():
    assert np.isfinite(logit_scores(np.array([0.0, 100.0, 50.0]))).all()
    assert logit_scores(np.array([20.0, 80.0])).sum() == pytest.approx(0.0)


def test_model_cli_json_and_tables(tmp_path, capsys):
    from hlstudy.cli import main

    covariates = tmp_path / "cov.csv"
    pd.DataFrame({"character": [c.replace("_Uppercase", "_upper").replace("_Lowercase", "_lower")
                                for c in __import__("hlstudy.characters").characters.CHAR_IDS],
                  "ldlj": np.linspace(-1, 1, 52)}).to_csv(covariates, index=False)
    assert main(["--root", str(SHIPPED), "model", "--covariates", str(covariates), "--terms", "ldlj", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert set(payload["fixed"]) == {"Intercept", "caseUppercase", "ldlj"}
    assert set(payload["fixed"]["ldlj"]) == {"estimate", "se", "df", "p", "p_z"}
    assert list(payload["variance"]) == ["rater", "character", "residual"]
    # the one model asked for: no sensitivity model, no ICC
    assert payload["icc"] is None and payload["logit_fixed"] is None and "ordered_beta" not in payload
    assert payload["notes"] == []
    assert payload["simulated"] is True and payload["n"] == 1092
    assert main(["--root", str(SHIPPED), "model", "--covariates", str(covariates), "--terms", "ldlj", "--json",
                 "--sensitivity"]) == 0
    full = json.loads(capsys.readouterr().out)
    assert full["fixed"] == payload["fixed"] and full["variance"] == payload["variance"]
    assert {"ICC2_1", "ICC2_k", "method", "method_text"} <= set(full["icc"])
    assert full["icc"]["method"] == "anova" and set(full["logit_fixed"]) == set(payload["fixed"])
    assert {"caseUppercase", "ldlj"} <= set(full["ordered_beta"]["ame"])
    assert {row["model"] for row in full["comparison"]} == {"Gaussian", "logit squeeze", "ordered beta"}
    assert main(["--root", str(SHIPPED), "model", "--out", str(tmp_path)]) == 0
    tex = (tmp_path / "model_fixed_effects.tex").read_text()
    assert "SIMULATED" in tex and "REML" in tex and "Satterthwaite" in tex
    assert not (tmp_path / "model_fixed_effects_logit.csv").exists()
    assert main(["--root", str(SHIPPED), "model", "--out", str(tmp_path / "all"), "--sensitivity"]) == 0
    assert {"model_fixed_effects_logit.csv", "model_ordered_beta.csv", "model_comparison.csv"} <= {
        p.name for p in (tmp_path / "all").iterdir()}
    assert main(["--root", str(SHIPPED), "model", "--family", "ordbeta", "--sensitivity"]) == 2
    assert "leave out --family" in capsys.readouterr().err


# ---------------------------------------------------------------- messy data
def _simulated_ratings():
    from hlstudy.cohorts import load_study

    return load_study(ProjectPaths.at(SHIPPED)).ratings


@pytest.mark.parametrize("mutate, message", [
    (lambda r: r.assign(score=50.0), "every score is 50: there is no variation"),
    (lambda r: r[r["rater"] == "R01"], "1 rater: a crossed model needs at least 2 raters"),
    (lambda r: r.iloc[:0], "no ratings to model"),
    (lambda r: r[r["char_id"] == "A_Uppercase"], "1 character"),
])
def test_degenerate_cohorts_are_a_clear_error(mutate, message):
    from hlstudy.models.design import ModelError

    with pytest.raises(ModelError, match=message):
        fit_rating_model(mutate(_simulated_ratings()))


def test_one_case_only_is_a_stated_reduced_model():
    ratings = _simulated_ratings()
    result = fit_rating_model(ratings[ratings["case"] == "Uppercase"])
    assert result.terms == () and list(result.fixed.index) == ["(Intercept)"]
    assert result.notes == ("only Uppercase characters were rated: the case term is left out (reduced model)",)
    assert model_json(result, None)["notes"] == list(result.notes)


def test_a_features_table_works_as_covariates(tmp_path, generated, capsys):
    from hlstudy.characters import registry_frame
    from hlstudy.cli import main
    from hlstudy.kinematics.features import feature_tables

    # A features table as users keep it: merged with the registry's letter, case and glyph.
    table = feature_tables(generated)[0].assign(char_id=lambda f: f["char_id"].astype(str))
    table = table.merge(registry_frame().drop(columns="order"), on="char_id")
    path = tmp_path / "features.csv"
    table.to_csv(path, index=False)
    assert {"case", "letter", "glyph"} <= set(table.columns)
    assert main(["--root", str(SHIPPED), "model", "--covariates", str(path), "--terms", "ldlj", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert set(payload["fixed"]) == {"Intercept", "caseUppercase", "ldlj"}
    table.loc[3, "case"] = "Uppercase" if table.loc[3, "case"] == "Lowercase" else "Lowercase"
    table.to_csv(path, index=False)
    assert main(["--root", str(SHIPPED), "model", "--covariates", str(path), "--terms", "ldlj"]) == 2
    err = capsys.readouterr().err
    assert "row 4, column 'case'" in err and "contradicts the registry" in err


# ---------------------------------------------------------------- several cohorts
CHAR_BY_COHORT = json.loads((Path(__file__).resolve().parent / "R" / "char_by_cohort.json").read_text())


@pytest.mark.parametrize("key,char_by_cohort", [("with", None), ("without", False)])
def test_character_within_cohort_agrees_with_lme4(key, char_by_cohort):
    data = pd.read_csv(Path(__file__).resolve().parent / "R" / "data_two_cohorts.csv").rename(
        columns={"rater": "rater_key", "character": "char_id"})
    result = fit_rating_model(data, ["case", "cohort", "case:cohort"], char_by_cohort=char_by_cohort)
    ref = CHAR_BY_COHORT[key]
    for term, values in ref["fixed"].items():
        row = result.fixed.loc[term]
        assert row["estimate"] == pytest.approx(values["estimate"], rel=1e-4, abs=1e-6)
        assert row["se"] == pytest.approx(values["se"], rel=1e-3)
        assert row["df"] == pytest.approx(values["df"], rel=1e-2)
    variance = result.variances
    assert variance["rater"] == pytest.approx(ref["variance"]["rater"], rel=1e-3)
    assert variance["character"] == pytest.approx(ref["variance"]["character"], rel=1e-3)
    assert variance["residual"] == pytest.approx(ref["variance"]["Residual"], rel=1e-3)
    if key == "with":
        assert variance["character:cohort"] == pytest.approx(ref["variance"]["character:cohort"], rel=1e-3)
        assert result.formula.endswith("(1 | rater) + (1 | character) + (1 | character:cohort)")
        assert result.model.ngroups == {"character:cohort": 104, "character": 52, "rater": 36}
    assert result.model.criterion == pytest.approx(ref["reml_criterion"], abs=1e-6)


def test_without_the_character_within_cohort_term_the_cohort_test_is_anti_conservative():
    data = pd.read_csv(Path(__file__).resolve().parent / "R" / "data_two_cohorts.csv").rename(
        columns={"rater": "rater_key", "character": "char_id"})
    terms = ["case", "cohort", "case:cohort"]
    assert fit_rating_model(data, terms, char_by_cohort=False).fixed.loc["caseUppercase:cohortlab-b", "df"] > 1000
    assert fit_rating_model(data, terms).fixed.loc["caseUppercase:cohortlab-b", "df"] < 60
    with pytest.raises(ModelError, match="at least two cohorts"):
        fit_rating_model(data[data["cohort"] == "lab-a"], ["case"], char_by_cohort=True)
