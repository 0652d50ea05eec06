"""Which random-effects structure the study's rating model reports, and why.

Case varies within raters, so the structure a reviewer asks for is the maximal one, by-rater
intercepts and case slopes, correlated (Barr, Levy, Scheepers & Tily 2013, "Random effects
structure for confirmatory hypothesis testing: Keep it maximal", J Mem Lang 68(3)):

    score ~ case + (1 + case | rater) + (1 | character)

beside the intercepts-only model ``score ~ case + (1 | rater) + (1 | character)``.  The
reduction rule (Matuschek, Kliegl, Vasishth, Baayen & Bates 2017, "Balancing Type I error
and power in linear mixed models", J Mem Lang 94; Bates, Kliegl, Vasishth & Baayen 2015,
"Parsimonious mixed models", arXiv:1506.04967):

1. the maximal model is reported unless its fit is singular (a variance at zero or a
   correlation at +-1: the data do not support the structure) or has not converged;
2. otherwise, or when the likelihood-ratio test of the slopes on ML refits gives
   p of 0.2 or more (Matuschek et al.'s alpha for selecting random effects), the intercepts-only
   model is reported.

Both fits, the test and the decision are kept, so the report can show what the slopes
change (with them the case test is not anti-conservative).
"""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

from hlstudy.analyses.rating_model import check_ratings, resolve_char_by_cohort, study_formula
from hlstudy.cohorts.study import model_data
from hlstudy.models.design import ModelError
from hlstudy.models.inference.comparison import Comparison, compare
from hlstudy.models.lmer import LinearMixedFit, lmer
from hlstudy.results import Result, json_ready

#: Matuschek et al.'s (2017) alpha for keeping a random-effect term by likelihood ratio.
SELECTION_ALPHA = 0.2


@dataclass(frozen=True, repr=False)
class RandomStructure(Result):
    """The intercepts-only and maximal fits, their likelihood-ratio test, the one reported and why."""

    intercepts: LinearMixedFit
    maximal: LinearMixedFit
    test: Comparison   # the two fits refitted by ML, lme4's anova(m0, m1)
    chosen: str      # "maximal" or "intercepts-only"
    reason: str

    @property
    def chisq(self) -> float:
        """The likelihood-ratio statistic of the slopes."""
        return float(self.test.table["Chisq"].iloc[1])

    @property
    def df(self) -> int:
        """Its degrees of freedom (the slopes' variance and correlation parameters)."""
        return int(self.test.table["Df"].iloc[1])

    @property
    def p(self) -> float:
        """Its chi-square p (conservative for a variance tested on its boundary)."""
        return float(self.test.table["p"].iloc[1])

    @property
    def reported(self) -> LinearMixedFit:
        """The fit the rule chose."""
        return self.maximal if self.chosen == "maximal" else self.intercepts

    @property
    def table(self) -> pd.DataFrame:
        """One row per model: formula, fit checks, the REML criterion, the ML refit's AIC, BIC and
        deviance (the criteria the likelihood-ratio test compares, so side by side they agree), the
        case effect's test, chosen."""
        rows = []
        ml = self.test.table
        for position, (label, fit) in enumerate((("intercepts-only", self.intercepts), ("maximal", self.maximal))):
            case = fit.fixed.loc[[t for t in fit.fixed.index if t.startswith("case")][0]]
            rows.append({"model": label, "formula": fit.formula, "singular": fit.singular,
                         "converged": fit.converged, "reml_criterion": fit.criterion,
                         "ml_aic": float(ml["AIC"].iloc[position]), "ml_bic": float(ml["BIC"].iloc[position]),
                         "parameters": fit.n_parameters, "ml_deviance": float(ml["deviance"].iloc[position]),
                         "case_estimate": case["estimate"], "case_se": case["se"], "case_df": case["df"],
                         "case_p": case["p"], "chosen": label == self.chosen})
        return pd.DataFrame(rows).set_index("model")

    def to_dict(self) -> dict:
        """The comparison as a JSON-ready dict."""
        return json_ready({"chosen": self.chosen, "reason": self.reason, "rule": RULE_TEXT,
                           "likelihood_ratio": {"smaller": self.intercepts.formula, "larger": self.maximal.formula,
                                                "deviance_smaller": float(self.test.table["deviance"].iloc[0]),
                                                "deviance_larger": float(self.test.table["deviance"].iloc[1]),
                                                "df": self.df, "chisq": self.chisq, "p": self.p},
                           "models": {k: v for k, v in self.table.to_dict(orient="index").items()}})


RULE_TEXT = ("report the maximal model (1 + case | rater) + (1 | character) unless it is singular or has not "
             "converged, or the likelihood-ratio test of its slopes on ML refits gives a p of "
             f"{SELECTION_ALPHA:g} or more (Matuschek et al. 2017); then the intercepts-only model")


def choose_random_structure(ratings: pd.DataFrame, fixed: tuple[str, ...] = ("case",), *,
                            char_by_cohort: bool | None = None) -> RandomStructure:
    """Fit both structures to the ratings and apply the reduction rule (module docstring); both
    have the rating model's other terms (with several cohorts and a cohort term, ``(1 |
    character:cohort)``, as :func:`~hlstudy.analyses.rating_model.fit_rating_model` decides it).

    >>> import hlstudy as hl
    >>> choice = choose_random_structure(hl.load_ratings())
    >>> choice.chosen, choice.maximal.singular
    ('intercepts-only', True)
    """
    data = model_data(ratings)
    check_ratings(data)
    if "case" not in data or data["case"].nunique() < 2:
        raise ModelError("the maximal model has by-rater case slopes: the ratings need both cases")
    char_by_cohort = resolve_char_by_cohort(data, fixed, char_by_cohort)
    small = study_formula(tuple(fixed), char_by_cohort=char_by_cohort)
    large = study_formula(tuple(fixed), slopes=True, char_by_cohort=char_by_cohort)
    intercepts, maximal = lmer(small, data), lmer(large, data)
    comparison = compare(intercepts, maximal)
    test = RandomStructure(intercepts, maximal, comparison, "", "")   # its chisq, df and p
    if maximal.singular:
        chosen, reason = "intercepts-only", ("the maximal model's fit is singular (" + _boundary(maximal) +
                                        "): the data do not support by-rater case slopes")
    elif not maximal.converged:
        chosen, reason = "intercepts-only", "the maximal model has not converged"
    elif test.p >= SELECTION_ALPHA:
        chosen, reason = "intercepts-only", (f"the by-rater case slopes do not improve the fit (LR chi2({test.df}) = "
                                        f"{test.chisq:.2f}, p = {test.p:.3g}, not below {SELECTION_ALPHA:g})")
    else:
        chosen, reason = "maximal", (f"the maximal model is not singular and its slopes improve the fit "
                                     f"(LR chi2({test.df}) = {test.chisq:.2f}, p = {test.p:.3g})")
    return RandomStructure(intercepts, maximal, comparison, chosen, reason)


def _boundary(fit: LinearMixedFit) -> str:
    vc = fit.varcorr
    at_zero = [f"{r.grp} {r.var1} variance 0" for r in vc.itertuples()
               if r.grp != "Residual" and not isinstance(r.var2, str) and r.vcov < 1e-8]
    at_one = [f"{r.grp} correlation {r.sdcor:+.2f}" for r in vc.itertuples()
              if isinstance(r.var2, str) and abs(r.sdcor) > 0.999]
    return "; ".join(at_zero + at_one) or "a parameter on its boundary"
