"""Crossed-REML engine at scale (`make bench`): 21 to 20,000 simulated raters x 52 characters.

Reference on this machine (REFERENCES.md): lme4 fits 104,000 ratings in 1.7 s and
1,040,000 in 24 s; statsmodels MixedLM did not finish 104,000 in 8 minutes.
"""

import resource
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from hlstudy.cohorts.simulate import SimulationParameters, simulate_scores
from hlstudy.models.crossed import fit_crossed


def _data(n_raters: int):
    s = simulate_scores(replace(SimulationParameters(), n_raters=n_raters, seed=1))
    a = pd.factorize(s["rater"])[0]
    b = pd.factorize(s["char_id"])[0]
    x = np.column_stack([np.ones(len(s)), s["char_id"].str.endswith("Uppercase").to_numpy(float)])
    return s["score"].to_numpy(), x, a, b


@pytest.mark.parametrize("n_raters", [21, 500, 2000, 20000])
def test_fit_crossed_scale(benchmark, n_raters):
    y, x, a, b = _data(n_raters)
    fit = benchmark.pedantic(fit_crossed, args=(y, x, a, b, ["Intercept", "caseUppercase"]),
                             rounds=3 if n_raters < 20000 else 1, iterations=1)
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    benchmark.extra_info["ratings"] = len(y)
    benchmark.extra_info["peak_rss_mib"] = round(peak_mib, 1)
    print(f"\n{n_raters} raters, {len(y)} ratings: peak RSS {peak_mib:.0f} MiB")
    assert fit.levels == (n_raters, 52)
