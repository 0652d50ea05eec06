"""hl.clmm against ordinal 2022.11 (tests/R/clmm.R -> clmm.json, on ordinal's wine and soup) and
hl.ordbeta with random slopes against glmmTMB 1.1.5 (tests/R/ordbeta_slopes.R ->
ordbeta_slopes.json), their bad inputs, separation, and the commands that fit them."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import hlstudy as hl
from conftest import shipped_root
from hlstudy.models import ModelError

R = Path(__file__).resolve().parent / "R"
CLMM = json.loads((R / "clmm.json").read_text())
ORDBETA = json.loads((R / "ordbeta_slopes.json").read_text())
SLOPES = pd.read_csv(R / "data_ordbeta_slopes.csv")
SHIPPED = shipped_root()
sys.path.insert(0, str(R))
from make_glmm_data import soup, wine  # noqa: E402 - ordinal's data sets as tests/R/clmm.R reads them

CLMM_CASES = {
    "wine_laplace": ("rating ~ temp + contact + (1 | judge)", wine, {}),
    "wine_agq": ("rating ~ temp + contact + (1 | judge)", wine, {"nagq": 10}),
    "wine_interaction": ("rating ~ temp * contact + (1 | judge)", wine, {}),
    "wine_probit": ("rating ~ temp + contact + (1 | judge)", wine, {"link": "probit"}),
    "wine_equidistant": ("rating ~ temp + contact + (1 | judge)", wine, {"threshold": "equidistant"}),
    "wine_symmetric": ("rating ~ temp + contact + (1 | judge)", wine, {"threshold": "symmetric"}),
    "wine_crossed": ("rating ~ temp + contact + (1 | judge) + (1 | bottle)", wine, {}),
    "soup_crossed": ("SURENESS ~ PROD + (1 | RESP) + (1 | PRODID)", soup, {}),
    "soup_nested": ("SURENESS ~ PROD + (1 | RESP) + (1 | RESP:DAY)", soup, {}),
    "soup_slope": ("SURENESS ~ PROD + (1 + PROD | RESP)", soup, {}),
    "soup_symmetric_even": ("SURENESS ~ PROD + (1 | RESP)", soup, {"threshold": "symmetric"}),
}


@pytest.fixture(scope="module")
def clmm_fits():
    return {key: hl.clmm(formula, data(), **options) for key, (formula, data, options) in CLMM_CASES.items()}


@pytest.mark.parametrize("key", list(CLMM_CASES))
def test_clmm_agrees_with_ordinal(clmm_fits, key):
    m, ref = clmm_fits[key], CLMM[key]
    assert list(m.coefficients.index) == list(ref["coefficients"])   # clmm's names and order
    for name, values in ref["coefficients"].items():
        row = m.coefficients.loc[name]
        assert row.estimate == pytest.approx(values["estimate"], abs=1e-4), name
        assert row.se == pytest.approx(values["se"], rel=1e-3), name
        assert row.z == pytest.approx(values["z"], rel=2e-3), name
    assert m.loglik == pytest.approx(ref["loglik"], abs=1e-4)
    assert m.aic == pytest.approx(ref["aic"], abs=2e-4)
    assert m.nobs == ref["nobs"]
    ours = {f"{r.grp}/{r.var1}": r.sdcor for r in m.varcorr.itertuples() if pd.isna(r.var2)}
    for name, sd in ref["sd"].items():
        # a variance at zero: clmm stops at an SD ~1e-5 where we reach the boundary
        assert ours[name] == pytest.approx(sd, rel=1e-3, abs=1e-4), name
    for name, corr in (ref["corr"] or {}).items():
        mine = m.varcorr[m.varcorr["var2"].notna()]["sdcor"].iloc[0]
        assert mine == pytest.approx(corr, abs=1e-3), name


def test_clmm_reads_like_clmm_and_predicts_probabilities(clmm_fits):
    m = clmm_fits["wine_laplace"]
    assert m.fixed.index.tolist() == ["tempwarm", "contactyes"]
    assert m.thresholds.index.tolist() == ["1|2", "2|3", "3|4", "4|5"]
    probs = m.predict(pd.DataFrame({"temp": ["cold", "warm"], "contact": ["no", "yes"]}))
    assert probs.columns.tolist() == ["1", "2", "3", "4", "5"]
    assert np.allclose(probs.sum(axis=1), 1.0)
    # P(Y <= 1 | cold, no, b = 0) = logistic(alpha_1)
    assert probs.iloc[0, 0] == pytest.approx(1 / (1 + np.exp(-m.alpha[0])), rel=1e-12)
    assert probs.iloc[1, 4] > probs.iloc[0, 4]           # warm + contact: higher ratings
    average = m.predict(pd.DataFrame({"temp": ["cold"], "contact": ["no"]}), random="average")
    assert average.iloc[0, 0] > probs.iloc[0, 0]         # the random intercept spreads the answers out
    assert m.predict(type="class").shape == (72,)
    assert "Threshold coefficients:" in m.summary() and set(m.to_dict()) >= {"coefficients", "varcorr", "loglik"}


def test_ordbeta_with_a_correlated_slope_agrees_with_glmmtmb():
    for key, formula in (("slope", "score ~ case + x + (1 + x | rater) + (1 | character)"),
                         ("uncorrelated", "score ~ case + x + (1 + x || rater) + (1 | character)")):
        m, ref = hl.ordbeta(formula, SLOPES), ORDBETA[key]
        assert m.nobs == ref["nobs"] == 2074                 # the 6 NA scores left out, and said so
        assert any("6 observations with a missing value" in n for n in m.notes())
        assert list(m.fixed.index) == list(ref["fixed"])
        for name, values in ref["fixed"].items():
            assert m.fixed.loc[name, "estimate"] == pytest.approx(values["estimate"], abs=1e-4)
            assert m.fixed.loc[name, "se"] == pytest.approx(values["se"], rel=1e-3)
        assert m.cutpoints == pytest.approx(tuple(ref["cutpoints"]), abs=1e-4)
        assert m.phi == pytest.approx(ref["phi"], rel=1e-3)
        assert m.loglik == pytest.approx(ref["loglik"], abs=1e-4)
        sds = {(r.grp.split(".")[0], r.var1): r.sdcor for r in m.varcorr.itertuples() if pd.isna(r.var2)}
        for name, sd in ref["sd"].items():
            group, column = name.split("/")
            assert sds[(group, column)] == pytest.approx(sd, rel=1e-3), name
        if key == "slope":
            corr = m.varcorr[m.varcorr["var2"].notna()]["sdcor"].iloc[0]
            assert corr == pytest.approx(ref["corr"]["rater/corr"], abs=1e-3)
    assert m.ame.index.tolist() == ["caseUppercase", "x"] and (m.ame["ci_low"] < m.ame["estimate"]).all()


def test_nan_in_a_covariate_is_dropped_and_counted_not_a_linalg_error():
    data = SLOPES.dropna().copy()
    data.loc[data.index[:4], "x"] = np.nan
    m = hl.ordbeta("score ~ case + x + (1 | rater) + (1 | character)", data)
    assert m.nobs == len(data) - 4 and m.to_dict()["dropped_rows"] == 4
    w = wine()
    w["temp"] = w["temp"].astype(object)
    w.loc[[0, 5], "temp"] = None
    assert hl.clmm("rating ~ temp + (1 | judge)", w).nobs == 70


def test_bounded_scores_are_checked_against_the_bounds():
    data = SLOPES.dropna().copy()
    with pytest.raises(ModelError, match=r"bounds=\(0, 1\)"):
        hl.ordbeta("y ~ case + (1 | rater)", data.assign(y=data["score"] / 100))
    m = hl.ordbeta("y ~ case + (1 | rater)", data.assign(y=data["score"] / 100), bounds=(0, 1))
    same = hl.ordbeta("score ~ case + (1 | rater)", data)
    assert m.fixed["estimate"].to_numpy() == pytest.approx(same.fixed["estimate"].to_numpy(), abs=1e-8)
    bad = data.copy()
    bad.loc[bad.index[7], "score"] = 104.0
    with pytest.raises(ModelError, match=r"outside the bounds 0-100 \(first: row 7, 104\)"):
        hl.ordbeta("score ~ case + (1 | rater)", bad)
    with pytest.raises(ModelError, match="no variation"):
        hl.ordbeta("score ~ case + (1 | rater)", data.assign(score=50.0))
    with pytest.raises(ModelError, match="not numeric"):
        hl.ordbeta("case ~ x + (1 | rater)", data)


def test_clmm_refuses_what_it_cannot_fit_with_the_reason():
    w = wine()
    with pytest.raises(ModelError, match="text: its order is not known"):
        hl.clmm("temp ~ contact + (1 | judge)", w)
    with pytest.raises(ModelError, match="that is a measurement"):
        hl.clmm("response ~ temp + (1 | judge)", w.assign(response=np.linspace(0, 1, 72)))
    with pytest.raises(ModelError, match="thresholds take its place"):
        hl.clmm("rating ~ 0 + temp + (1 | judge)", w)
    with pytest.raises(ModelError, match="single random intercept term"):
        hl.clmm("rating ~ temp + (1 | judge) + (1 | bottle)", w, nagq=5)
    with pytest.raises(ModelError, match="at least 3 levels"):
        hl.clmm("y ~ temp + (1 | judge)", w.assign(y=(w["temp"] == "warm")), threshold="equidistant")
    with pytest.raises(ModelError, match="categorical without an order"):
        hl.clmm("y ~ temp + (1 | judge)", w.assign(y=pd.Categorical(w["rating"].astype(str))))
    with pytest.raises(ModelError, match="no such column"):
        hl.clmm("rating ~ colour + (1 | judge)", w)


def test_complete_separation_is_flagged_not_reported_as_a_finding():
    w = wine()
    w["cellar"] = np.where(np.arange(72) % 9 == 0, "deep", "usual")
    w.loc[w["cellar"] == "deep", "rating"] = 5       # every wine from the deep cellar: the top answer
    m = hl.clmm("rating ~ temp + cellar + (1 | judge)", w)
    row = m.coefficients.loc["cellarusual"]
    assert np.isinf(row.estimate) and row.estimate < 0 and np.isnan(row.se) and not row.estimable
    assert m.coefficients.loc["tempwarm", "estimable"]
    assert any("cellarusual is not estimable" in n and "separation" in n for n in m.notes())
    payload = m.to_dict()
    assert payload["coefficients"]["cellarusual"]["estimate"] == -np.inf   # JSON: -Infinity, flagged
    assert payload["coefficients"]["cellarusual"]["estimable"] is False
    assert "not estimable" in m.summary()
    from hlstudy.products.formula_model import clmm_formula_model

    table = clmm_formula_model(w, "rating ~ temp + cellar + (1 | judge)").tables[0]
    assert table.display.set_index("Term").loc["cellarusual", "Estimate"] == "not estimable"
    data = SLOPES.dropna().copy()
    data["lab"] = np.where(data["rater"].isin(["R0001", "R0002"]), "a", "b")
    data.loc[data["lab"] == "a", "score"] = 0.0
    ob = hl.ordbeta("score ~ case + lab + (1 | character)", data)
    assert not ob.fixed.loc["labb", "estimable"] and np.isposinf(ob.fixed.loc["labb", "estimate"])


def test_the_likert_model_is_the_studys_use_of_clmm():
    q = hl.load_questionnaires(project=SHIPPED)
    answers = q[q["table"] == "collaboration"]
    from hlstudy.analyses.likert import predicted_shares

    study = hl.likert_model(answers, answer="score", item="item", rater="rater")
    items = pd.Categorical(answers["item"], categories=list(dict.fromkeys(answers["item"])))
    direct = hl.clmm("score ~ item + (1 | rater)", answers.assign(item=items))
    assert study.fixed["estimate"].to_numpy() == pytest.approx(direct.fixed["estimate"].to_numpy(), abs=1e-10)
    shares = predicted_shares(study)
    assert np.allclose(shares.sum(axis=1), 1.0) and shares.index.tolist() == list(dict.fromkeys(answers["item"]))


def test_likert_and_model_commands_fit_formulas(tmp_path, capsys):
    from hlstudy.cli import main

    assert main(["--root", str(SHIPPED), "likert", "--formula", "answer ~ item + (1 | rater)", "--table", "IV",
                 "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["simulated"] is True and list(payload["coefficients"])[:4] == ["1|2", "2|3", "3|4", "4|5"]
    path = tmp_path / "slider.csv"
    SLOPES.to_csv(path, index=False)
    assert main(["--root", str(SHIPPED), "model", "--family", "ordbeta", "--formula",
                 "score ~ case + x + (1 + x | rater) + (1 | character)", "--data", str(path), "--json"]) == 0
    out = capsys.readouterr()
    payload = json.loads(out.out)
    assert payload["nobs"] == 2074 and payload["fixed"]["x"]["estimate"] == pytest.approx(
        ORDBETA["slope"]["fixed"]["x"]["estimate"], abs=1e-4)
    assert "6 observations with a missing value" in out.err
    proportions = tmp_path / "proportions.csv"
    SLOPES.assign(score=SLOPES["score"] / 100).to_csv(proportions, index=False)
    assert main(["--root", str(SHIPPED), "model", "--family", "ordbeta", "--formula", "score ~ case + (1 | rater)",
                 "--data", str(proportions), "--json"]) == 2
    assert "bounds=(0, 1)" in capsys.readouterr().err
    assert main(["--root", str(SHIPPED), "model", "--family", "ordbeta", "--formula", "score ~ case + (1 | rater)",
                 "--data", str(proportions), "--bounds", "0,1", "--out", str(tmp_path / "out")]) == 0
    assert (tmp_path / "out" / "ordbeta_fixed_effects.csv").exists()
    assert main(["--root", str(SHIPPED), "likert", "--link", "probit"]) == 2


def test_the_docs_clmm_and_ordbeta_example_runs():
    from hlstudy.cohorts.study import model_data

    readme = (Path(__file__).resolve().parents[1] / "docs" / "models.md").read_text()
    block = readme.split("Ordinal answers and bounded sliders", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    q = hl.load_questionnaires(project=SHIPPED)
    answers = q.assign(answer=q["score"], rater=q["cohort"] + "/" + q["rater"])
    answers = answers[answers["table"] == "collaboration"]
    namespace = {"hl": hl, "answers": answers, "data": model_data(hl.load_ratings(project=SHIPPED)),
                 "new": pd.DataFrame({"item": ["q_trust"]})}
    exec(compile(block, "README.md", "exec"), namespace)  # noqa: S102 - the README's own example
    assert namespace["lik"].coefficients.index[0] == "1|2"
    assert namespace["ob"].fixed.index.tolist() == ["(Intercept)", "caseUppercase"]
