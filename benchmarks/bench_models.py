"""The rating model by hl.lmer at scale (`make bench`): 21 to 20,000 simulated raters x 52 characters.

Reference on this machine (REFERENCES.md): lme4 fits 104,000 ratings in 1.7 s and
1,040,000 in 24 s; statsmodels MixedLM did not finish 104,000 in 8 minutes.
"""

import resource
from dataclasses import replace

import numpy as np
import pytest

import hlstudy as hl
from hlstudy.cohorts.simulate import SimulationParameters, simulate_scores

FORMULA = "score ~ case + (1 | rater) + (1 | char_id)"


def _data(n_raters: int):
    s = simulate_scores(replace(SimulationParameters(), n_raters=n_raters, seed=1))
    return s.assign(case=np.where(s["char_id"].str.endswith("Uppercase"), "Uppercase", "Lowercase"))


@pytest.mark.parametrize("n_raters", [21, 500, 2000, 20000])
def test_lmer_scale(benchmark, n_raters):
    data = _data(n_raters)
    fit = benchmark.pedantic(hl.lmer, args=(FORMULA, data), rounds=3 if n_raters < 20000 else 1, iterations=1)
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    benchmark.extra_info["ratings"] = len(data)
    benchmark.extra_info["peak_rss_mib"] = round(peak_mib, 1)
    print(f"\n{n_raters} raters, {len(data)} ratings: peak RSS {peak_mib:.0f} MiB, {fit.evaluations} evaluations")
    assert fit.ngroups["rater"] == n_raters
