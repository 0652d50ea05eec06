"""hl.lmer at scale (`make bench`): the study's maximal model, by-rater case slopes,
``score ~ case + (1 + case | rater) + (1 | character)``, and the intercepts-only model, on
2,000 and 20,000 seeded raters x 52 characters (benchmarks/study_design.py).  lmerTest's times
for the same data are in the table benchmarks/speed_table.py prints."""

import pytest
from study_design import slope_ratings

import hlstudy as hl

MAXIMAL = "score ~ case + (1 + case | rater) + (1 | character)"
INTERCEPTS = "score ~ case + (1 | rater) + (1 | character)"


@pytest.mark.parametrize("n_raters", [2000, 20000])
@pytest.mark.parametrize("formula", [MAXIMAL, INTERCEPTS], ids=["slopes", "intercepts"])
def test_lmer_scale(benchmark, n_raters, formula):
    data = slope_ratings(n_raters)
    fit = benchmark.pedantic(hl.lmer, args=(formula, data), rounds=3 if n_raters < 20000 else 1, iterations=1)
    benchmark.extra_info["ratings"] = fit.nobs
    assert fit.ngroups["rater"] == n_raters and fit.converged


def test_icc_with_missing_cells(benchmark):
    """hl.icc on 52 characters x 21 raters with 10 % of the cells missing (psych's lmer=TRUE path)."""
    import numpy as np
    import pandas as pd

    data = pd.read_csv("tests/R/data_case.csv")
    data = data.loc[np.random.default_rng(1).random(len(data)) > 0.1]
    table = benchmark.pedantic(hl.icc, args=(data,), kwargs={"targets": "character", "raters": "rater"},
                               rounds=5, iterations=1)
    assert (table["method"] == "lmer").all()
