"""The power analysis's closed form against the general engine on every simulated cohort of
the report's two plans (3 rater counts x 200 cohorts x 2 effects = 1,200 cohorts), run on
demand: ``.venv/bin/python benchmarks/power_closed_form_check.py`` (about 5 minutes on 2 cores).

For each cohort: the closed form (:func:`hlstudy.models.balanced.fit_balanced_crossed`)
and the general engine (:func:`hlstudy.lmer`, its REML optimum and Satterthwaite df).  Printed per effect: cohorts whose
significance at 0.05 differs in any coefficient, the significant counts of both, the largest
gap in the fixed effects, in the variances (relative to the residual variance), in the df
(relative) and in the p-values, and how much better the engine's optimum is than the closed
form's (negative or ~1e-11: never better).
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from hlstudy.analyses.power import DEFAULT_RATERS, N_SIMS, POWER_SEED, Components, simulated_cohorts
from hlstudy.characters import CHARACTERS
from hlstudy.cohorts.study import load_ratings
from hlstudy.data.generated import load_generated
from hlstudy.models import pls
from hlstudy.models.balanced import fit_balanced_crossed
from hlstudy.models.lmer import lmer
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
            frame = pd.DataFrame({"rater": np.repeat(np.arange(raters), 52).astype(str),
                                  "character": np.tile(np.arange(52), raters).astype(str)})
            columns = [f"x{j}" for j in range(1, design.shape[1])]
            for j, name in enumerate(columns, start=1):
                frame[name] = np.tile(design[:, j], raters)
            formula = f"score ~ {' + '.join(columns)} + (1 | rater) + (1 | character)"
            for k, scores in enumerate(cohorts):
                engine = lmer(formula, frame.assign(score=scores.ravel()))
                df, p = engine.df, engine.fixed["p"].to_numpy()
                v = engine.varcorr.set_index("grp")["vcov"]
                s2 = closed.var_residual[k]
                # theta in lme4's order (characters: more levels, first)
                theta = np.sqrt(np.array([closed.var_character[k], closed.var_rater[k]]) / s2)
                mf = engine.model
                system = pls.System.build(mf.y, mf.x.to_numpy(float), [g.block for g in mf.factors])
                at_closed = pls.criterion(pls.solve(system, theta), system, True)
                worst["cohorts"] += 1
                worst["decisions_differ"] += int(np.any((closed.p_values[k] < 0.05) != (p < 0.05)))
                worst["significant_closed"] += int(closed.p_values[k, tested] < 0.05)
                worst["significant_engine"] += int(p[tested] < 0.05)
                worst["beta"] = max(worst["beta"], float(np.max(np.abs(closed.beta[k] - engine.beta))))
                worst["variances"] = max(worst["variances"], abs(closed.var_rater[k] - v["rater"]) / s2,
                                         abs(closed.var_character[k] - v["character"]) / s2,
                                         abs(s2 - v["Residual"]) / s2)
                worst["df_relative"] = max(worst["df_relative"], float(np.max(np.abs(closed.df[k] - df) / df)))
                worst["p"] = max(worst["p"], float(np.max(np.abs(closed.p_values[k] - p))))
                worst["engine_better_by"] = max(worst["engine_better_by"], at_closed - engine.criterion)
        out[kind] = worst
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
