"""hl.clmm and hl.ordbeta (`make bench`): the fits tests/R/clmm.R and tests/R/ordbeta_slopes.R time in R
(ordinal 2022.11, glmmTMB 1.1.5; their seconds are in the JSON beside the scripts and in the table
benchmarks/speed_table.py prints), and the ordered beta model with a correlated by-rater slope on
2,000 seeded raters x 52 characters (104,000 scores; tests/R/make_glmm_data.py's design)."""

import json
import sys
from pathlib import Path

import pytest

import hlstudy as hl

R = Path(__file__).resolve().parents[1] / "tests" / "R"
sys.path.insert(0, str(R))
from make_glmm_data import slope_cohort, soup, wine  # noqa: E402 - the test data's own generator and loaders

CLMM = json.loads((R / "clmm.json").read_text())


CASES = {"wine_laplace": (wine, {}), "wine_agq": (wine, {"nagq": 10}), "wine_crossed": (wine, {}),
         "soup_crossed": (soup, {}), "soup_nested": (soup, {}), "soup_slope": (soup, {})}


@pytest.mark.parametrize("key", list(CASES))
def test_clmm(benchmark, key):
    data, options = CASES[key]
    frame = data()
    fit = benchmark.pedantic(hl.clmm, args=(CLMM[key]["formula"], frame), kwargs=options, rounds=3, iterations=1)
    benchmark.extra_info["R_seconds"] = CLMM[key]["seconds"]
    assert fit.nobs == CLMM[key]["nobs"]


@pytest.mark.parametrize("n_raters", [40, 2000])
def test_ordbeta_with_slopes(benchmark, n_raters):
    data = slope_cohort(n_raters)
    formula = "score ~ case + x + (1 + x | rater) + (1 | character)"
    fit = benchmark.pedantic(hl.ordbeta, args=(formula, data), rounds=3 if n_raters < 2000 else 1, iterations=1)
    benchmark.extra_info["ratings"] = fit.nobs
    assert fit.ngroups["rater"] == n_raters
