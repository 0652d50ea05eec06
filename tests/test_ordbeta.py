"""The ordered beta mixed model against glmmTMB 1.1.5 (tests/R/ordbeta.R -> ordbeta.json),
its exact Laplace gradient, its average marginal effects, and its edge cases."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hlstudy as hl
from conftest import shipped_root
from hlstudy.models import ModelError
from hlstudy.models.ordbeta import expected_value, simulate_ordered_beta

SHIPPED = shipped_root()  # the session's scratch project: only what the repository ships

R = Path(__file__).resolve().parent / "R"
REFERENCE = json.loads((R / "ordbeta.json").read_text())
DATA = pd.read_csv(R / "data_ordbeta.csv")


@pytest.fixture(scope="module")
def fits():
    return {key: hl.mixed_model(DATA, dv="score", fixed=terms, groups=("rater", "character"), family="ordbeta")
            for key, terms in (("case", ["case"]), ("covariate", ["case", "x"]))}


@pytest.mark.parametrize("key", ["case", "covariate"])
def test_agrees_with_glmmtmb(fits, key):
    model, ref = fits[key], REFERENCE[key]
    assert list(model.fixed.index) == list(ref["fixed"])
    for term, values in ref["fixed"].items():
        assert model.fixed.loc[term, "estimate"] == pytest.approx(values["estimate"], abs=1e-4)
        assert model.fixed.loc[term, "se"] == pytest.approx(values["se"], rel=1e-3)
        assert model.fixed.loc[term, "p"] == pytest.approx(values["p"], rel=1e-2, abs=1e-8)
    assert model.cutpoints == pytest.approx(tuple(ref["cutpoints"]), abs=1e-4)
    se = np.sqrt(np.diag(model.fit.cov))[-2:]
    assert se == pytest.approx(ref["cutpoints_se"], rel=1e-3)
    sd = model.varcorr.set_index("grp")["sdcor"]
    assert sd["rater"] == pytest.approx(ref["sd"]["rater"], rel=1e-3)
    assert sd["character"] == pytest.approx(ref["sd"]["character"], rel=1e-3)
    assert model.phi == pytest.approx(ref["phi"], rel=1e-3)
    assert model.loglik == pytest.approx(ref["loglik"], abs=1e-4)
    assert model.n_at_bounds == (int((DATA.score == 0).sum()), int((DATA.score == 100).sum())) == (49, 361)


@pytest.mark.parametrize("formula", ["score ~ case + x + (1 | rater) + (1 | character)",
                                     "score ~ case + x + (1 + x | rater) + (1 | character)"])
def test_the_laplace_gradient_is_exact(formula):
    """The engine's gradient (implicit derivative of the modes, third-derivative term of the log
    determinant) against central differences of its own likelihood, at a point away from the optimum."""
    from hlstudy.models.frame import model_frame
    from hlstudy.models.laplace import LaplaceProblem
    from hlstudy.models.ordbeta import OrderedBetaFamily

    mf = model_frame(formula, DATA, gaussian=False)
    family = OrderedBetaFamily(DATA["score"].to_numpy() / 100)
    problem = LaplaceProblem(mf.x.to_numpy(), [g.block for g in mf.factors], family, mf.n_theta)
    theta = np.full(mf.n_theta, 0.4)
    params = np.concatenate([[0.8, 0.3, 0.2], theta, [np.log(3.0), -2.0, 1.8]])
    _, gradient = problem.gradient(params)
    numeric = np.empty_like(params)
    for i in range(len(params)):
        step = np.zeros_like(params)
        step[i] = 1e-5
        numeric[i] = (problem.loglik(params + step) - problem.loglik(params - step)) / 2e-5
    assert gradient == pytest.approx(numeric, rel=1e-5, abs=1e-4)


def test_average_marginal_effects_are_expected_score_differences_in_points(fits):
    model = fits["covariate"]
    offset = model.random_part()
    k1, k2 = model.cutpoints
    beta = dict(zip(model.model.x.columns, model.fit.beta, strict=True))
    base = beta["(Intercept)"] + beta["x"] * DATA["x"].to_numpy() + offset
    by_hand = 100 * np.mean(expected_value(base + beta["caseUppercase"], k1, k2) - expected_value(base, k1, k2))
    assert model.ame.loc["caseUppercase", "estimate"] == pytest.approx(by_hand, rel=1e-9)
    eta = base + beta["caseUppercase"] * (DATA["case"] == "Uppercase").to_numpy()
    h = 1e-6
    slope = 100 * np.mean((expected_value(eta + h, k1, k2) - expected_value(eta - h, k1, k2)) / (2 * h)) * beta["x"]
    assert model.ame.loc["x", "estimate"] == pytest.approx(slope, rel=1e-5)
    ame = model.ame.loc["caseUppercase"]
    assert ame.ci_low < ame.estimate < ame.ci_high and ame.se > 0
    assert set(model.to_dict()) >= {"family", "fixed", "varcorr", "phi", "cutpoints", "loglik", "n_at_lower",
                                    "n_at_upper", "ame"}


def test_without_scores_at_the_bounds_the_cutpoints_are_left_out_and_said_so():
    ratings = hl.load_ratings()
    model = hl.mixed_model(ratings, dv="score", fixed=["case"], groups=("rater_key", "char_id"), family="ordbeta")
    assert model.n_at_bounds == (0, 0) and model.cutpoints == (-np.inf, np.inf)
    assert any("lower cutpoint is not identified" in n for n in model.notes())
    assert model.to_dict()["cutpoints"] == [None, None] and model.to_dict()["simulated"] is True
    assert "Average marginal effects" in model.summary()


def test_scores_outside_the_bounds_are_refused_with_the_row():
    bad = DATA.assign(score=DATA["score"].where(DATA.index != 7, 100.5))
    with pytest.raises(ModelError, match=r"outside the bounds 0-100 \(first: row 7, 100.5\)"):
        hl.mixed_model(bad, dv="score", fixed=["case"], groups=("rater", "character"), family="ordbeta")
    with pytest.raises(ModelError, match="unknown family 'beta'"):
        hl.mixed_model(DATA, family="beta", groups=("rater", "character"))


def test_other_bounds_give_the_same_fit_in_their_units():
    rescaled = DATA.assign(score=DATA["score"] / 100 * 6 + 1)  # a 1-7 slider
    model = hl.mixed_model(rescaled, dv="score", fixed=["case"], groups=("rater", "character"),
                           family="ordbeta", bounds=(1, 7))
    assert model.fixed.loc["caseUppercase", "estimate"] == pytest.approx(
        REFERENCE["case"]["fixed"]["caseUppercase"]["estimate"], abs=1e-3)
    points = hl.mixed_model(DATA, dv="score", fixed=["case"], groups=("rater", "character"), family="ordbeta")
    assert model.ame.loc["caseUppercase", "estimate"] == pytest.approx(
        points.ame.loc["caseUppercase", "estimate"] * 6 / 100, rel=1e-4)


@settings(max_examples=60, deadline=None)
@given(st.floats(-6, 6), st.floats(-4, 0), st.floats(0.01, 4), st.floats(0.5, 30))
def test_expected_value_is_the_mean_of_the_simulated_scores(eta, k1, gap, phi):
    k2 = k1 + gap
    e = expected_value(np.array([eta - 0.1, eta, eta + 0.1]), k1, k2)
    assert np.all((e >= 0) & (e <= 1)) and e[0] <= e[1] <= e[2]
    draws = simulate_ordered_beta(np.full(4000, eta), k1, k2, phi, np.random.default_rng(0))
    assert draws.mean() == pytest.approx(e[1], abs=0.03)


def test_the_gaussian_models_conditional_modes_are_lme4s():
    from hlstudy.analyses.rating_model import fit_rating_model

    data = DATA.rename(columns={"rater": "rater_key", "character": "char_id"})
    modes = fit_rating_model(data).model.ranef.set_index(["grpvar", "grp"])["condval"]
    ref = REFERENCE["gaussian_modes"]
    assert [modes["rater", r] for r in ref["rater"]] == pytest.approx(list(ref["rater"].values()), abs=1e-4)
    assert [modes["character", c] for c in ref["character"]] == pytest.approx(list(ref["character"].values()),
                                                                                abs=1e-4)


def test_the_three_models_compared_in_points(fits):
    from hlstudy.analyses.bounded import compare_models, fit_ordered_beta, implied_scores
    from hlstudy.analyses.rating_model import fit_rating_model

    data = DATA.rename(columns={"rater": "rater_key", "character": "char_id"})
    result = fit_rating_model(data)
    ordbeta = fit_ordered_beta(data, result)
    table = compare_models(result.model, result.logit_model, ordbeta).set_index("model")
    assert table.loc["Gaussian", "estimate"] == pytest.approx(result.fixed.loc["caseUppercase", "estimate"])
    assert table.loc["ordered beta", "estimate"] == pytest.approx(fits["case"].ame.loc["caseUppercase", "estimate"],
                                                                  rel=1e-3)
    assert 0 < table.loc["logit squeeze", "estimate"] < 15
    implied = implied_scores(result.model, result.logit_model, ordbeta, draws=10)
    share = implied.assign(top=implied["score"] >= 100).groupby("model")["top"].mean()
    # the piles: observed 33 % at 100; the ordered beta model reproduces them, the others cannot
    assert share["observed"] == pytest.approx(361 / 1092)
    assert share["ordered beta"] == pytest.approx(share["observed"], abs=0.03)
    assert (implied.query("model == 'logit squeeze'")["score"] == 100).mean() == 0


def test_model_cli_ordbeta_json_and_tables(tmp_path, capsys):
    from hlstudy.cli import main

    assert main(["--root", str(SHIPPED), "model", "--family", "ordbeta", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["family"] == "ordbeta"
    assert set(payload) >= {"fixed", "varcorr", "phi", "cutpoints", "loglik", "n_at_lower", "n_at_upper", "ame"}
    assert set(payload["fixed"]["caseUppercase"]) == {"estimate", "se", "z", "p", "estimable"}
    assert set(payload["ame"]["caseUppercase"]) == {"estimate", "se", "ci_low", "ci_high"}
    assert {r["grp"] for r in payload["varcorr"]} == {"rater", "character"} and payload["cutpoints"] == [None, None]
    assert payload["simulated"] is True
    assert main(["--root", str(SHIPPED), "model", "--family", "ordbeta", "--out", str(tmp_path)]) == 0
    text = (tmp_path / "model_ordered_beta.md").read_text()
    assert "SIMULATED" in text and "AME (points)" in text and "| Intercept |" in text
    assert main(["--root", str(SHIPPED), "model", "--family", "ordbeta", "--bootstrap", "10", "--json"]) == 2
    assert "--bootstrap is a test of the Gaussian model" in capsys.readouterr().err


def test_the_average_marginal_effects_do_not_depend_on_the_parameters_last_digits():
    """A slope's AME is exact (dE/deta times the design's derivative), not a difference in the
    covariate, and the delta method's gradient is Richardson-extrapolated: noise of 1e-14 in the
    parameters moves the AMEs and their intervals by far less than 1e-9 (nested differences
    moved them by ~2e-7)."""
    import dataclasses

    from hlstudy.models import ordbeta as engine

    m = hl.ordbeta("score ~ case + x + (1 | rater) + (1 | character)", DATA)
    family = engine.OrderedBetaFamily(engine.bounded_response(m.model.frame["score"], "score", (0, 100)))
    base = engine._formula_ames(m.model, m.fit, family, 100.0).to_numpy()
    rng = np.random.default_rng(0)
    for _ in range(3):
        noisy = dataclasses.replace(m.fit, beta=m.fit.beta * (1 + 1e-14 * rng.normal(size=len(m.fit.beta))),
                                    psi=m.fit.psi * (1 + 1e-14 * rng.normal(size=len(m.fit.psi))))
        np.testing.assert_allclose(engine._formula_ames(m.model, noisy, family, 100.0).to_numpy(), base, rtol=1e-9)
    h = 1e-6
    eta = np.linspace(-3, 3, 7)
    numeric = (engine.expected_value(eta + h, -1.5, 2.0) - engine.expected_value(eta - h, -1.5, 2.0)) / (2 * h)
    np.testing.assert_allclose(engine.expected_value_derivative(eta, -1.5, 2.0), numeric, rtol=1e-8)
