"""Simulation-based power against the analytic power of the balanced design, and its CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy import stats
from statsmodels.stats.proportion import proportion_confint

from conftest import shipped_root
from hlstudy.analyses.power import Components, simulate_power, wilson_interval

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
    table = simulate_power(COMPONENTS, [raters], effect, n_sims=300, seed=11)
    row = table.iloc[0]
    expected = _analytic_case_power(COMPONENTS, raters, effect)
    assert abs(row["power"] - expected) < 3.5 * np.sqrt(expected * (1 - expected) / 300)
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
