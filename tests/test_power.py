"""Simulation-based power against the analytic power of the balanced design, and its CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats
from statsmodels.stats.proportion import proportion_confint

import hlstudy as hl
from conftest import shipped_root
from hlstudy.analyses.power import POWER_SEED, Components, simulate_power, simulated_cohorts, wilson_interval
from hlstudy.characters import CHARACTERS
from hlstudy.models.balanced import fit_balanced_crossed
from hlstudy.models.design import ModelError

SHIPPED = shipped_root()  # the session's scratch project: only what the repository ships

REPO = Path(__file__).resolve().parents[1]
COMPONENTS = Components(intercept=71.5, case_effect=1.0, sd_rater=12.8, sd_character=4.9, sd_residual=18.1)


def _analytic_case_power(c: Components, raters: int, effect: float, alpha: float = 0.05) -> float:
    # Every rater rates all 26 + 26 characters: the case contrast is a between-character
    # comparison, var = (sd_char^2 + sd_res^2 / R) (1/26 + 1/26), with 52 - 2 = 50 df.
    se = np.sqrt((c.sd_character ** 2 + c.sd_residual ** 2 / raters) * (2 / 26))
    crit = stats.t.ppf(1 - alpha / 2, 50)
    nc = effect / se
    return float(stats.nct.sf(crit, 50, nc) + stats.nct.cdf(-crit, 50, nc))


@pytest.mark.parametrize("raters, effect", [(10, 4.0), (30, 3.0)])
def test_simulated_power_agrees_with_the_analytic_power(raters, effect):
    table = simulate_power(COMPONENTS, [raters], effect, n_sims=4000, seed=11)
    row = table.iloc[0]
    expected = _analytic_case_power(COMPONENTS, raters, effect)
    assert abs(row["power"] - expected) < 3.5 * np.sqrt(expected * (1 - expected) / 4000)
    assert row["median_df"] == pytest.approx(50, abs=0.5)
    assert row["mean_estimate"] == pytest.approx(effect, abs=0.6)


def test_power_is_seeded_and_each_rater_count_has_its_own_stream():
    one = simulate_power(COMPONENTS, [10], 3.0, n_sims=40, seed=5)
    two = simulate_power(COMPONENTS, [10, 20], 3.0, n_sims=40, seed=5)
    assert one.iloc[0].equals(two.iloc[0])
    assert simulate_power(COMPONENTS, [10], 3.0, n_sims=40, seed=5).equals(one)


def test_feature_effect_power_grows_with_the_effect():
    small = simulate_power(COMPONENTS, [21], 1.0, kind="feature", n_sims=60, seed=2)["power"].item()
    large = simulate_power(COMPONENTS, [21], 6.0, kind="feature", n_sims=60, seed=2)["power"].item()
    assert small < 0.5 < large
    with pytest.raises(ValueError, match="52 finite values"):
        simulate_power(COMPONENTS, [21], 1.0, kind="feature", covariate=np.ones(3), n_sims=2)


@pytest.mark.parametrize("k, n", [(0, 20), (8, 10), (57, 200), (200, 200)])
def test_wilson_interval_matches_statsmodels(k, n):
    assert wilson_interval(k, n) == pytest.approx(proportion_confint(k, n, method="wilson"), abs=1e-12)


def test_cli_power_json(dataset_dir, capsys):
    from hlstudy.cli import main

    base = ["--root", str(SHIPPED), "--data-dir", str(dataset_dir)]
    assert main([*base, "power", "--raters", "8,16", "--sims", "20", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["simulated"] is True and [r["n_raters"] for r in payload["rows"]] == [8, 16]
    assert all(0 <= r["power"] <= 1 for r in payload["rows"])
    assert main([*base, "power", "--raters", "1", "--sims", "2"]) == 2


CASE = np.array([1.0 if c.case == "Uppercase" else 0.0 for c in CHARACTERS])
NEAR_BOUNDARY = Components(intercept=71.5, case_effect=1.0, sd_rater=0.5, sd_character=0.5, sd_residual=18.1)


@pytest.mark.parametrize("components, kind", [(COMPONENTS, "case"), (COMPONENTS, "feature"), (NEAR_BOUNDARY, "case")])
def test_the_closed_form_agrees_with_the_general_engine_on_every_cohort_of_a_seed(components, kind):
    # The power analysis's closed form against hl.lmer, cohort by cohort: the same decisions at
    # 0.05, the same REML criterion, estimates, variances, SEs and Satterthwaite df.
    # NEAR_BOUNDARY puts about half the cohorts' variances at zero.
    covariate = np.random.default_rng(3).standard_normal(52)
    columns = [np.ones(52), CASE] + ([(covariate - covariate.mean()) / covariate.std(ddof=1)] if kind == "feature"
                                     else [])
    design = np.column_stack(columns)
    beta = np.array([components.intercept, 3.0, 2.0][: design.shape[1]])
    formula = "score ~ case" + (" + feature" if kind == "feature" else "") + " + (1 | rater) + (1 | character)"
    boundary = 0
    for raters in (3, 10, 21):
        cohorts = simulated_cohorts(components, design @ beta, raters, 12, POWER_SEED)
        closed = fit_balanced_crossed(cohorts, design)
        frame = pd.DataFrame({"rater": np.repeat(np.arange(raters), 52).astype(str),
                              "character": np.tile(np.arange(52), raters).astype(str),
                              "case": np.tile(CASE, raters)})
        if kind == "feature":
            frame["feature"] = np.tile(design[:, 2], raters)
        for k, scores in enumerate(cohorts):
            engine = hl.lmer(formula, frame.assign(score=scores.ravel()))
            np.testing.assert_array_equal(closed.p_values[k] < 0.05, engine.fixed["p"].to_numpy() < 0.05)
            np.testing.assert_allclose(closed.beta[k], engine.beta, rtol=0, atol=1e-8)
            variances = engine.varcorr.set_index("grp")["vcov"]
            np.testing.assert_allclose([closed.var_rater[k], closed.var_character[k], closed.var_residual[k]],
                                       [variances["rater"], variances["character"], variances["Residual"]],
                                       rtol=0, atol=1e-8 * closed.var_residual[k])
            np.testing.assert_allclose(closed.se[k], engine.fixed["se"], rtol=1e-8)
            # lmerTest differentiates the deviance numerically; hlstudy its exact gradient: 1e-7 inside,
            # looser where a variance is at zero and the deviance's curvature in its theta vanishes
            smallest = min(closed.var_rater[k], closed.var_character[k]) / closed.var_residual[k]
            np.testing.assert_allclose(closed.df[k], engine.df, rtol=1e-7 if smallest > 0.01 else 1e-4)
            boundary += smallest == 0
    assert (boundary > 10) == (components is NEAR_BOUNDARY)


def test_the_closed_form_has_the_textbook_df_and_refuses_what_it_cannot_fit():
    cohorts = simulated_cohorts(COMPONENTS, np.full(52, 70.0), 21, 50, 1)
    fit = fit_balanced_crossed(cohorts, np.column_stack([np.ones(52), CASE]))
    inside = (fit.var_character > 0) & (fit.var_rater > 0)
    assert inside.all()
    np.testing.assert_allclose(fit.df[:, 1], 50.0)  # c - p: a between-character contrast
    # the ANOVA estimators, by hand for one cohort
    y = cohorts[0]
    ms_error = np.sum((y - y.mean(1, keepdims=True) - y.mean(0) + y.mean()) ** 2) / (20 * 51)
    ms_rater = 52 * np.sum((y.mean(1) - y.mean()) ** 2) / 20
    assert fit.var_residual[0] == pytest.approx(ms_error, rel=1e-12)
    assert fit.var_rater[0] == pytest.approx((ms_rater - ms_error) / 52, rel=1e-12)
    with pytest.raises(ModelError, match="no missing value"):
        fit_balanced_crossed(np.where(np.eye(21, 52, dtype=bool), np.nan, cohorts[0]), np.ones((52, 1)))
    with pytest.raises(ModelError, match="intercept"):
        fit_balanced_crossed(cohorts[0], CASE[:, None])
    with pytest.raises(ModelError, match="at least 2 raters"):
        fit_balanced_crossed(cohorts[0][:1], np.ones((52, 1)))
