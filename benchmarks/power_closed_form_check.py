"""The power analysis's closed form against the general engine on every simulated cohort of
the report's two plans (3 rater counts x 200 cohorts x 2 effects = 1,200 cohorts), run on
demand: ``.venv/bin/python benchmarks/power_closed_form_check.py`` (about 5 minutes on 2 cores).

For each cohort: the closed form (:func:`hlstudy.models.balanced.fit_balanced_crossed`)
and the engine as the power analysis fitted it before (``fit_crossed`` from the true
relative SDs, both optimisers, then ``satterthwaite``).  Printed per effect: cohorts whose
significance at 0.05 differs in any coefficient, the significant counts of both, the largest
gap in the fixed effects, in the variances (relative to the residual variance), in the df
(relative) and in the p-values, and how much better the engine's optimum is than the closed
form's (negative or ~1e-11: never better).
"""

from __future__ import annotations

import json
import warnings

import numpy as np

from hlstudy.analyses.power import DEFAULT_RATERS, N_SIMS, POWER_SEED, Components, simulated_cohorts
from hlstudy.characters import CHARACTERS
from hlstudy.cohorts.study import load_ratings
from hlstudy.data.generated import load_generated
from hlstudy.models.balanced import fit_balanced_crossed
from hlstudy.models.crossed import fit_at, fit_crossed
from hlstudy.models.inference import satterthwaite
from hlstudy.products.power import REPORT_FEATURE, REPORT_FEATURE_EFFECT, feature_covariate


def main() -> None:
    from hlstudy.analyses.rating_model import fit_rating_model

    c = Components.from_model(fit_rating_model(load_ratings(), ["case"]))
    covariate = feature_covariate(load_generated(), REPORT_FEATURE).reindex(
        [ch.char_id for ch in CHARACTERS]).to_numpy(float)
    covariate = (covariate - covariate.mean()) / covariate.std(ddof=1)
    case = np.array([1.0 if ch.case == "Uppercase" else 0.0 for ch in CHARACTERS])
    plans = {"case": (np.column_stack([np.ones(52), case]), [c.intercept, 3.0], 1),
             "feature": (np.column_stack([np.ones(52), case, covariate]),
                         [c.intercept, c.case_effect, REPORT_FEATURE_EFFECT], 2)}
    out = {}
    for kind, (design, beta, tested) in plans.items():
        worst = {"cohorts": 0, "decisions_differ": 0, "significant_closed": 0, "significant_engine": 0,
                 "beta": 0.0, "variances": 0.0, "df_relative": 0.0, "p": 0.0, "engine_better_by": -np.inf}
        for raters in DEFAULT_RATERS:
            cohorts = simulated_cohorts(c, design @ np.array(beta), raters, N_SIMS, POWER_SEED)
            closed = fit_balanced_crossed(cohorts, design)
            a, b = np.repeat(np.arange(raters), 52), np.tile(np.arange(52), raters)
            x = np.tile(design, (raters, 1))
            names = [f"b{j}" for j in range(design.shape[1])]
            for k, scores in enumerate(cohorts):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    engine = fit_crossed(scores.ravel(), x, a, b, names,
                                         starts=[np.array([c.sd_rater, c.sd_character]) / c.sd_residual])
                    df, p = satterthwaite(engine)
                theta = np.sqrt(np.array([closed.var_rater[k], closed.var_character[k]]) / closed.var_residual[k])
                v, s2 = engine.variances, closed.var_residual[k]
                worst["cohorts"] += 1
                worst["decisions_differ"] += int(np.any((closed.p_values[k] < 0.05) != (p < 0.05)))
                worst["significant_closed"] += int(closed.p_values[k, tested] < 0.05)
                worst["significant_engine"] += int(p[tested] < 0.05)
                worst["beta"] = max(worst["beta"], float(np.max(np.abs(closed.beta[k] - engine.beta))))
                worst["variances"] = max(worst["variances"], abs(closed.var_rater[k] - v["rater"]) / s2,
                                         abs(closed.var_character[k] - v["character"]) / s2,
                                         abs(s2 - v["residual"]) / s2)
                worst["df_relative"] = max(worst["df_relative"], float(np.max(np.abs(closed.df[k] - df) / df)))
                worst["p"] = max(worst["p"], float(np.max(np.abs(closed.p_values[k] - p))))
                worst["engine_better_by"] = max(worst["engine_better_by"],
                                                fit_at(engine.data, theta, names).criterion - engine.criterion)
        out[kind] = worst
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
