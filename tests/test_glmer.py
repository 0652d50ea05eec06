"""hl.glmer against lme4's glmer (tests/R/glmer.R -> glmer.json): binomial with logit, probit and
cloglog links, cbind and weights responses, Poisson with an offset, crossed and slope terms, the
Laplace approximation and adaptive Gauss-Hermite quadrature, on data the study does not ship."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import hlstudy as hl
from hlstudy.models.design import ModelError
from hlstudy.models.glmer import GeneralizedLinearMixedFit

R_DIR = Path(__file__).resolve().parent / "R"
REFERENCE = json.loads((R_DIR / "glmer.json").read_text())
MODELS = REFERENCE["models"]
#: Each data set as glmer.R reads it (factors as text: R's factors sort their levels as text does).
TEXT = {"cbpp": {"period": str, "herd": str}, "grouseticks": {"YEAR": str, "BROOD": str, "LOCATION": str},
        "VerbAgg": {"item": str, "id": str}, "data_glmer_slopes": {"subject": str},
        "data_glmer_counts": {"site": str}}


def _data(name: str) -> pd.DataFrame:
    folder = R_DIR / "lme4_data" if name in ("cbpp", "grouseticks", "VerbAgg") else R_DIR
    return pd.read_csv(folder / f"{name}.csv", dtype=TEXT[name])


_FITS: dict[str, GeneralizedLinearMixedFit] = {}


def _fit(key: str):
    if key not in _FITS:
        ref = MODELS[key]
        _FITS[key] = hl.glmer(ref["formula"], _data(ref["data"]), family=ref["family"], link=ref["link"],
                              nagq=ref["nagq"], weights=ref.get("weights") or None)
    return _FITS[key]


TMB = REFERENCE["glmmTMB"]
LAPLACE = [k for k in MODELS if MODELS[k]["nagq"] == 1]
AGQ = [k for k in MODELS if MODELS[k]["nagq"] > 1]


def _objective_at(fit, beta, theta) -> float:
    """Our Laplace log-likelihood at someone else's estimates."""
    from hlstudy.models.laplace import LaplaceProblem

    problem = LaplaceProblem(fit.model.x.to_numpy(dtype=float), [g.block for g in fit.model.factors], fit.family,
                             fit.model.n_theta)
    return problem.loglik(np.concatenate([beta, np.atleast_1d(theta)]))


def _as_list(value) -> list:
    return value if isinstance(value, list) else [value]


@pytest.mark.parametrize("key", LAPLACE)
def test_the_objective_is_lme4_s_and_its_optimum_at_least_as_high(key):
    """At lme4's estimates our Laplace log-likelihood is lme4's (to its PIRLS tolerance: lme4 stops its
    inner iterations at a relative change of 1e-12, which leaves its log-determinant up to 8e-6 off;
    a tighter tolerance makes its PIRLS fail), and our optimum is no lower than lme4's."""
    ref, fit = MODELS[key], _fit(key)
    assert fit.fixed.index.tolist() == ref["names"]
    assert _objective_at(fit, np.array(ref["estimate"]), ref["theta"]) == pytest.approx(ref["loglik"], abs=1e-5)
    assert fit.loglik >= ref["loglik"] - 1e-9
    assert fit.fit.gradient < 1e-8 and fit.converged   # the exact gradient at the optimum
    assert fit.aic == pytest.approx(-2 * fit.loglik + 2 * len(ref["names"]) + 2 * len(_as_list(ref["theta"])))
    assert fit.deviance == pytest.approx(-2 * fit.loglik) and fit.df_resid == ref["df_resid"]
    assert fit.nobs == ref["nobs"] and fit.singular is ref["singular"]


@pytest.mark.parametrize("key", LAPLACE)
def test_estimates_are_lme4_s_within_its_convergence(key):
    """lme4's estimates to 2e-4 of their SE (lme4's optimiser stops short along the flattest
    direction: at most 5.4e-5 SE, on the counts' intercept); the SEs of the non-canonical links (where
    glmmTMB's Laplace is another approximation) to 2e-4 (measured 7.8e-5).  lme4's SEs of the canonical
    links come from a finite-difference Hessian of its PIRLS deviance, 3e-3 off on the counts: they are
    checked against glmmTMB's instead."""
    ref, fit = MODELS[key], _fit(key)
    np.testing.assert_array_less(np.abs(fit.fixed["estimate"] - ref["estimate"]), 2e-4 * np.array(ref["se"]))
    if ref["link"] in ("probit", "cloglog"):
        np.testing.assert_allclose(fit.fixed["se"], ref["se"], rtol=2e-4)


@pytest.mark.parametrize("key", list(TMB))
def test_estimates_ses_and_loglik_are_glmmtmb_s(key):
    """For the canonical links glmmTMB maximises the same Laplace likelihood with exact inner modes and an
    automatic-differentiation Hessian: log-likelihoods to 1e-8, SEs to 1e-5, estimates to 1e-4 of their SE
    (glmmTMB's nlminb stops 4.8e-5 SE short along VerbAgg's flattest direction, its log-likelihood 7e-9 lower)."""
    ref, fit = TMB[key], _fit(key)
    assert fit.fixed.index.tolist() == ref["names"]
    assert fit.loglik == pytest.approx(ref["loglik"], abs=1e-8)
    np.testing.assert_allclose(fit.fixed["se"], ref["se"], rtol=1e-5)
    np.testing.assert_array_less(np.abs(fit.fixed["estimate"] - ref["estimate"]), 1e-4 * np.array(ref["se"]))
    variances = fit.varcorr.query("var2 != var2")["vcov"].to_numpy()
    np.testing.assert_allclose(np.sort(variances), np.sort(_as_list(ref["variances"])), rtol=2e-5)


def _saturated_loglik(fit) -> float:
    """The log-likelihood of the saturated model (every row its own mean)."""
    from scipy import special

    fam = fit.family
    if fit.family_name == "poisson":
        y = fam.y
        return float(np.sum(special.xlogy(y, y) - y - special.gammaln(y + 1)))
    k, n = np.round(fam.y * fam.trials), fam.trials
    return float(np.sum(fam.log_choose + special.xlogy(k, fam.y) + special.xlogy(n - k, 1 - fam.y)))


@pytest.mark.parametrize("key", AGQ)
def test_adaptive_gauss_hermite_is_lme4_s(key):
    """nAGQ > 1: estimates to 1e-7, SEs to 1e-5 relative; lme4 reports that log-likelihood relative to
    the saturated model (its deviance residuals), hlstudy the full one, comparable with the Laplace fit's."""
    ref, fit = MODELS[key], _fit(key)
    np.testing.assert_allclose(fit.fixed["estimate"], ref["estimate"], rtol=1e-7, atol=1e-8)
    np.testing.assert_allclose(fit.fixed["se"], ref["se"], rtol=1e-5)
    assert fit.loglik - _saturated_loglik(fit) == pytest.approx(ref["loglik"], abs=1e-6)
    laplace = _fit(key.removesuffix("_agq"))
    assert abs(fit.loglik - laplace.loglik) < 1.0   # the same scale as the Laplace fit's


@pytest.mark.parametrize("key", list(MODELS))
def test_variance_components_and_modes_are_lme4_s(key):
    ref, fit = MODELS[key], _fit(key)
    vc = fit.varcorr
    assert vc["grp"].tolist() == _as_list(ref["varcorr"]["grp"])
    np.testing.assert_allclose(vc["vcov"], _as_list(ref["varcorr"]["vcov"]), rtol=5e-5, atol=1e-7)
    modes = fit.ranef.set_index(["grpvar", "term", "grp"])["condval"]
    theirs = pd.Series(ref["ranef"]["condval"], index=pd.MultiIndex.from_arrays(
        [ref["ranef"]["grpvar"], ref["ranef"]["term"], ref["ranef"]["grp"]]))
    np.testing.assert_allclose(modes.loc[theirs.index], theirs, atol=1e-4)   # lme4 stops ~1e-5 short
    sds = fit.ranef.set_index(["grpvar", "term", "grp"])["condsd"]
    np.testing.assert_allclose(sds.loc[theirs.index], ref["ranef"]["condsd"], rtol=1e-4)
    np.testing.assert_allclose(fit.fitted[:10], ref["fitted"], rtol=1e-4)
    np.testing.assert_allclose(fit.predict(re_form="NA")[:10], ref["predict_link_population"], rtol=2e-5, atol=1e-5)


def test_the_summary_is_laid_out_as_lme4_s():
    fit, ref = _fit("cbpp"), MODELS["cbpp"]
    text = fit.summary()
    assert text.splitlines()[0] == ref["summary"][0] + " " + ref["summary"][1].strip()   # R wraps its first line
    for line in (" Family: binomial  ( logit )", "Formula: cbind(incidence, size - incidence) ~ period + (1 | herd)",
                 "Number of obs: 56, groups:  herd, 15"):
        assert line in text
    theirs = ref["summary"][ref["summary"].index("Fixed effects:"):][:6]
    ours = text.splitlines()[text.splitlines().index("Fixed effects:"):][:6]
    assert [line.rstrip() for line in ours] == [line.rstrip() for line in theirs]   # printCoefmat's layout


def test_a_binomial_response_as_r_reads_it():
    d = pd.DataFrame({"answer": ["robot", "human"] * 30, "g": np.repeat(list("abcdef"), 10),
                      "x": np.tile(np.arange(10.0), 6)})
    as_text = hl.glmer("answer ~ x + (1 | g)", d)
    as_bool = hl.glmer("answer ~ x + (1 | g)", d.assign(answer=d["answer"] == "robot"))  # 'human' < 'robot'
    np.testing.assert_allclose(as_text.fixed["estimate"], as_bool.fixed["estimate"], atol=1e-8)
    with pytest.raises(ModelError, match="holds proportions"):
        hl.glmer("p ~ x + (1 | g)", d.assign(p=0.5))
    with pytest.raises(ModelError, match="family 'gamma'"):
        hl.glmer("answer ~ x + (1 | g)", d, family="gamma")
    with pytest.raises(ModelError, match="link 'identity'"):
        hl.glmer("answer ~ x + (1 | g)", d, link="identity")


def test_simulate_draws_from_the_fitted_model():
    fit = _fit("counts")
    draws = np.array([fit.simulate(np.random.default_rng(k)) for k in range(200)])
    assert draws.shape == (200, fit.nobs) and np.all(draws == np.round(draws))
    # the mean count of a row over new random effects: exp(eta + sigma^2 / 2)
    sd = float(fit.varcorr["sdcor"].iloc[0])
    expected = np.exp(fit.predict(re_form="NA") + sd ** 2 / 2)
    assert draws.mean() == pytest.approx(expected.mean(), rel=0.1)


POSTHOC = REFERENCE["posthoc"]


def test_marginal_means_on_both_scales_and_odds_ratios_are_emmeans():
    fit = _fit("cbpp")
    link = hl.emmeans(fit, "period")
    np.testing.assert_allclose(link.means["emmean"], POSTHOC["cbpp_link"]["emmean"], rtol=1e-5)
    np.testing.assert_allclose(link.means["se"], POSTHOC["cbpp_link"]["SE"], rtol=1e-5)
    response = hl.emmeans(fit, "period", type="response", pairwise=True)
    ref = POSTHOC["cbpp_response"]
    np.testing.assert_allclose(response.means["emmean"], ref["prob"], rtol=1e-5)
    np.testing.assert_allclose(response.means["se"], ref["SE"], rtol=1e-5)
    np.testing.assert_allclose(response.means["ci_low"], ref["asymp.LCL"], rtol=1e-5)
    np.testing.assert_allclose(response.means["ci_high"], ref["asymp.UCL"], rtol=1e-5)
    odds = POSTHOC["cbpp_odds_ratios"]
    assert response.contrasts["contrast"].tolist() == odds["contrast"]
    np.testing.assert_allclose(response.contrasts["estimate"], odds["odds.ratio"], rtol=1e-5)
    np.testing.assert_allclose(response.contrasts["se"], odds["SE"], rtol=1e-5)
    np.testing.assert_allclose(response.contrasts["t"], odds["z.ratio"], rtol=1e-5)
    np.testing.assert_allclose(response.contrasts["p"], odds["p.value"], rtol=1e-3)   # Tukey: a numerical integral
    text = repr(response)
    assert " prob " in text and "odds.ratio" in text and "Tests are performed on the log odds ratio scale" in text


def test_rate_ratios_of_a_poisson_fit_are_emmeans():
    """On glmmTMB's fit (exact SEs; emmeans gives glmmTMB t tests with the residual df, glmer z tests)."""
    fit = _fit("counts")
    result = hl.emmeans(fit, "treated", type="response", pairwise=True)
    np.testing.assert_allclose(result.means["emmean"], POSTHOC["counts_response"]["rate"], rtol=1e-6)
    np.testing.assert_allclose(result.means["se"], POSTHOC["counts_response"]["SE"], rtol=1e-5)
    assert result.contrasts["contrast"].tolist() == [POSTHOC["counts_ratios"]["contrast"]]
    assert result.contrasts["estimate"].iloc[0] == pytest.approx(POSTHOC["counts_ratios"]["ratio"], rel=1e-6)
    assert result.contrasts["se"].iloc[0] == pytest.approx(POSTHOC["counts_ratios"]["SE"], rel=1e-5)


def test_joint_tests_are_emmeans():
    table = hl.joint_tests(_fit("cbpp")).table
    ref = POSTHOC["cbpp_joint"]
    assert table["df1"].tolist() == [ref["df1"]] and np.isinf(table["df2"]).all()
    assert round(float(table["F"].iloc[0]), 3) == ref["F.ratio"]   # emmeans prints 3 decimals
    assert table["p"].iloc[0] == pytest.approx(ref["p.value"], rel=1e-4)


@pytest.mark.parametrize("key", list(POSTHOC["r2"]))
def test_r2_is_performance_s(key):
    shares, ref = hl.r2(_fit(key)), POSTHOC["r2"][key]
    assert shares["marginal"] == pytest.approx(ref["marginal"], rel=2e-5)   # measured: 1.1e-5 at most (probit)
    assert shares["conditional"] == pytest.approx(ref["conditional"], rel=2e-5)


def test_nested_fits_are_compared_by_likelihood_ratio():
    cbpp = _data("cbpp")
    small = hl.glmer("cbind(incidence, size - incidence) ~ 1 + (1 | herd)", cbpp)
    table = hl.compare(small, _fit("cbpp")).table
    assert table["Chisq"].iloc[1] == pytest.approx(2 * (_fit("cbpp").loglik - small.loglik))
    assert table["Df"].iloc[1] == 3


def test_simulated_residuals_are_uniform_under_the_model_and_find_overdispersion():
    from hlstudy.models.inference.quantile_residuals import simulated_residuals

    rng = np.random.default_rng(11)
    site = np.repeat(np.arange(30), 20)
    eta = 1.0 + rng.normal(0, 0.5, 30)[site]
    d = pd.DataFrame({"site": site.astype(str), "count": rng.poisson(np.exp(eta))})
    good = simulated_residuals(hl.glmer("count ~ 1 + (1 | site)", d, family="poisson"), seed=3)
    assert good.ks_p > 0.05 and good.dispersion_p > 0.05 and 0.9 < good.dispersion < 1.1
    assert np.all((good.residuals >= 0) & (good.residuals <= 1))
    again = simulated_residuals(hl.glmer("count ~ 1 + (1 | site)", d, family="poisson"), seed=3)
    np.testing.assert_array_equal(good.residuals, again.residuals)   # seeded
    # overdispersed: a gamma-Poisson mixture per row the model does not know of
    wide = d.assign(count=rng.poisson(np.exp(eta) * rng.gamma(1.0, 1.0, len(eta))))
    bad = simulated_residuals(hl.glmer("count ~ 1 + (1 | site)", wide, family="poisson"), seed=3)
    assert bad.dispersion > 1.3 and bad.dispersion_p < 0.05 and bad.ks_p < 1e-10


def test_the_diagnostics_figure_of_a_glmer_fit_shows_dharma_s_panels():
    fig = hl.diagnostics_figure(_fit("slopes"))
    titles = [ax.get_title() for ax in fig.axes if ax.get_visible()]
    assert titles[0].startswith("Q-Q: simulated residuals (KS p = ") and titles[1] == "Residuals vs predicted"
    assert titles[2].startswith("Dispersion ") and "Normal Q-Q: subject (Intercept)" in titles
    assert "image/png" in fig._repr_mimebundle_() if hasattr(fig, "_repr_mimebundle_") else fig._repr_png_()


def test_complete_separation_is_marked_not_estimable_without_a_raw_warning():
    import warnings

    rng = np.random.default_rng(2)
    group = np.where(np.arange(200) < 40, "a", "b")
    d = pd.DataFrame({"y": np.where(group == "a", 1, (rng.random(200) < 0.4).astype(int)), "grp": group,
                      "g": np.repeat(np.arange(10), 20).astype(str)})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fit = hl.glmer("y ~ grp + (1 | g)", d)
    row = fit.fixed.loc["grpb"]
    assert row["estimate"] == -np.inf and not row["estimable"] and np.isnan(row["se"])
    assert any("grpb is not estimable" in n and "separation" in n for n in fit.notes())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert "not estimable" in fit.summary()


def test_the_command_line_fits_a_glmer_formula_on_a_file(capsys, tmp_path):
    import json as json_module

    from conftest import wording_slips
    from hlstudy.cli import main

    cbpp = str(R_DIR / "lme4_data" / "cbpp.csv")
    formula = "cbind(incidence, size - incidence) ~ period + (1 | herd)"
    assert main(["model", "--family", "binomial", "--formula", formula, "--data", cbpp, "--factor", "period,herd",
                 "--out", str(tmp_path / "out")]) == 0
    out, err = capsys.readouterr()
    assert "Generalized linear mixed model fit by maximum likelihood (Laplace Approximation) [glmerMod]" in out
    assert "period2      -0.9923     0.3066  -3.236 0.001212 **" in out
    assert wording_slips(out + err) == []
    assert (tmp_path / "out" / "glmer_fixed_effects.csv").is_file()
    assert main(["model", "--family", "binomial", "--formula", formula, "--data", cbpp, "--factor", "period,herd",
                 "--nagq", "10", "--json"]) == 0
    payload = json_module.loads(capsys.readouterr().out)
    assert payload["nagq"] == 10 and payload["fixed"]["period2"]["estimate"] == pytest.approx(
        MODELS["cbpp_agq"]["estimate"][1], rel=1e-6)
    counts = str(R_DIR / "data_glmer_counts.csv")
    assert main(["model", "--family", "poisson", "--formula", MODELS["counts"]["formula"], "--data", counts]) == 0
    assert " Family: poisson  ( log )" in capsys.readouterr().out
    assert main(["model", "--family", "binomial"]) == 2
    assert "pass the formula too" in capsys.readouterr().err
    assert main(["model", "--formula", "count ~ treated + (1 | site)", "--data", counts, "--link", "probit"]) == 2
    assert "--link (an option of --family binomial or poisson)" in capsys.readouterr().err
