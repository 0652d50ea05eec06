"""Bounded-slider models (`make bench`, or `python benchmarks/bench_bounded_models.py [N]`).

1. A simulation study: N seeded cohorts (default 200) with the paper's design (21 raters x
   52 characters) drawn from the ordered beta model with piles at 0 and 100; each is fitted
   by the Gaussian model, the logit model after the squeeze and the ordered beta model, and
   each model's case effect in points is compared with the cohort's true average marginal
   effect (the expected-score difference at its true rater and character effects): bias,
   RMSE and the coverage of the 95 % intervals.
2. The time of one ordered beta fit of a 21-rater cohort (glmmTMB 1.1.5 takes 2.3-2.5 s on
   tests/R/data_ordbeta.csv on this machine: tests/R/ordbeta.json, "seconds").
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.analyses.bounded import compare_models, fit_ordered_beta
from hlstudy.analyses.rating_model import fit_rating_model
from hlstudy.characters import CHARACTERS
from hlstudy.models.ordbeta import expected_value, ordbeta, simulate_ordered_beta

SEED = 20261216
#: The generating model: logit-scale intercept, case effect, SDs, cutpoints and precision
#: chosen so that a cohort has a mean near the paper's 71.5 with piles at both ends.
TRUTH = {"intercept": 0.9, "case": 0.15, "sd_rater": 0.7, "sd_character": 0.35, "k1": -2.4, "k2": 2.2, "phi": 4.0}


def simulate_cohort(rng: np.random.Generator) -> tuple[pd.DataFrame, float]:
    """One cohort and its true case AME (points)."""
    chars = pd.DataFrame({"char_id": [c.char_id for c in CHARACTERS], "case": [c.case for c in CHARACTERS]})
    data = chars.merge(pd.DataFrame({"rater_key": [f"R{i:02d}" for i in range(1, 22)]}), how="cross")
    rater = dict(zip(data["rater_key"].unique(), rng.normal(0, TRUTH["sd_rater"], 21), strict=True))
    char = dict(zip(chars["char_id"], rng.normal(0, TRUTH["sd_character"], 52), strict=True))
    offset = (TRUTH["intercept"] + data["rater_key"].map(rater) + data["char_id"].map(char)).to_numpy()
    upper = (data["case"] == "Uppercase").to_numpy()
    eta = offset + TRUTH["case"] * upper
    data["score"] = 100 * simulate_ordered_beta(eta, TRUTH["k1"], TRUTH["k2"], TRUTH["phi"], rng)
    truth = 100 * np.mean(expected_value(offset + TRUTH["case"], TRUTH["k1"], TRUTH["k2"])
                          - expected_value(offset, TRUTH["k1"], TRUTH["k2"]))
    return data, float(truth)


def simulation_study(n_cohorts: int = 200, seed: int = SEED) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(per cohort and model: estimate, interval, truth; summary per model)."""
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n_cohorts):
        data, truth = simulate_cohort(rng)
        result = fit_rating_model(data, ["case"])
        table = compare_models(result.model, result.logit_model, fit_ordered_beta(data, result))
        for r in table.itertuples():
            rows.append({"cohort": i, "model": r.model, "estimate": r.estimate, "ci_low": r.ci_low,
                         "ci_high": r.ci_high, "truth": truth, "at_0": int((data.score == 0).sum()),
                         "at_100": int((data.score == 100).sum())})
    runs = pd.DataFrame(rows)
    runs["error"] = runs["estimate"] - runs["truth"]
    runs["covered"] = (runs["ci_low"] <= runs["truth"]) & (runs["truth"] <= runs["ci_high"])
    runs["ci_width"] = runs["ci_high"] - runs["ci_low"]
    summary = runs.groupby("model", sort=False).agg(
        bias=("error", "mean"), rmse=("error", lambda e: float(np.sqrt(np.mean(e ** 2)))),
        coverage=("covered", "mean"), mean_ci_width=("ci_width", "mean"), true_ame_mean=("truth", "mean"))
    summary["cohorts"] = n_cohorts
    return runs, summary


def test_simulation_study_of_the_three_models(benchmark):
    _, summary = benchmark.pedantic(simulation_study, kwargs={"n_cohorts": 200}, rounds=1, iterations=1)
    print("\n" + summary.round(3).to_string())
    assert summary.loc["ordered beta", "coverage"] > 0.9


def test_one_ordered_beta_fit_of_a_21_rater_cohort(benchmark):
    data = pd.read_csv(Path(__file__).resolve().parents[1] / "tests" / "R" / "data_ordbeta.csv")
    model = benchmark.pedantic(ordbeta, args=("score ~ case + (1 | rater) + (1 | character)", data), rounds=5,
                               iterations=1)
    assert model.n_at_bounds == (49, 361)


if __name__ == "__main__":
    runs, summary = simulation_study(int(sys.argv[1]) if len(sys.argv) > 1 else 200)
    print(f"piles per cohort: {runs.at_0.mean():.1f} at 0, {runs.at_100.mean():.1f} at 100 (of 1092)")
    print(summary.round(3).to_string())
