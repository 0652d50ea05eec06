"""The study's rating model: ``score ~ case [+ cohort] [+ covariates] + (1|rater) +
(1|character)``, its logit-scale sensitivity model and an optional parametric-bootstrap
test, with the study's rules for choosing and reducing terms (:func:`default_terms`,
:func:`fit_rating_model`).  Computation on frames only: no file is read or written.
"""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

from hlstudy.models.crossed import CrossedFit
from hlstudy.models.design import INTERCEPT, ModelError, design_matrix
from hlstudy.models.inference import parametric_bootstrap_lrt
from hlstudy.models.lmm import MixedModel, check_model_data, group_values, linear_mixed_model, logit_scores
from hlstudy.provenance import Provenance
from hlstudy.results import Result, json_ready
from hlstudy.scale import within_score_scale

__all__ = ["BOOTSTRAP_LRT_SEED", "ModelResult", "default_terms", "fit_rating_model"]

BOOTSTRAP_LRT_SEED = 1


def default_terms(ratings: pd.DataFrame, *, interaction: bool = False, covariates: list[str] | tuple[str, ...] = ()
                  ) -> list[str]:
    """The study's fixed terms: ``case``, plus ``cohort`` when the ratings hold several cohorts
    (and ``case:cohort`` with ``interaction``), plus the named covariate columns.

    >>> default_terms(pd.DataFrame({"cohort": ["a", "b"]}), interaction=True, covariates=["ldlj"])
    ['case', 'cohort', 'case:cohort', 'ldlj']
    """
    several = "cohort" in ratings and ratings["cohort"].nunique() > 1
    terms = ["case"] + (["cohort"] if several else [])
    if interaction:
        terms.append("case:cohort")
    return terms + [t for t in covariates if t]


@dataclass(frozen=True)
class ModelResult(Result):
    """The study's rating model: the score model, the same model on the logit scale
    (sensitivity), an optional bootstrap LRT; ``notes`` say how the model was reduced."""

    terms: tuple[str, ...]
    model: MixedModel
    logit_model: MixedModel | None  # None when scores leave 0-100 (the logit is undefined)
    bootstrap: dict | None
    notes: tuple[str, ...] = ()
    group_labels: tuple[str, ...] = ("rater", "character")

    @property
    def fit(self) -> CrossedFit:
        """The score model's engine fit."""
        return self.model.fit

    @property
    def fixed(self) -> pd.DataFrame:
        """The score model's fixed effects (see :class:`MixedModel`)."""
        return self.model.fixed

    @property
    def logit_fit(self) -> CrossedFit | None:
        """The logit model's engine fit (None without a logit model)."""
        return self.logit_model.fit if self.logit_model is not None else None

    @property
    def logit_fixed(self) -> pd.DataFrame | None:
        """The logit model's fixed effects (None without a logit model)."""
        return self.logit_model.fixed if self.logit_model is not None else None

    @property
    def provenance(self) -> Provenance:
        """The ratings' provenance."""
        return self.model.provenance

    @property
    def formula(self) -> str:
        """The model in lme4 notation."""
        rhs = " + ".join(self.terms) if self.terms else "1"
        return f"score ~ {rhs} + " + " + ".join(f"(1 | {g})" for g in self.group_labels)

    def to_dict(self) -> dict:
        """The fit as ``hlstudy model --json`` prints it (the intercept named ``Intercept``, as
        every earlier ``model.json``): formula, fixed effects, variance components of the score
        and logit models, REML criterion, singular, counts, simulated, notes (and the bootstrap)."""

        def fixed(table: pd.DataFrame) -> dict:
            return {("Intercept" if name == INTERCEPT else str(name)):
                    {k: float(r[k]) for k in ("estimate", "se", "df", "p", "p_z")} for name, r in table.iterrows()}

        payload = {
            "formula": self.formula,
            "fixed": fixed(self.fixed),
            "variance": self.fit.variances,
            "logit_fixed": fixed(self.logit_fixed) if self.logit_model is not None else None,
            "logit_variance": self.logit_fit.variances if self.logit_model is not None else None,
            "reml_criterion": self.fit.criterion,
            "singular": self.fit.singular,
            "n": self.fit.n,
            "n_raters": self.fit.levels[0],
            "n_characters": self.fit.levels[1],
            "simulated": self.provenance.simulated,
            "notes": list(self.notes),
        }
        if self.bootstrap:
            payload["bootstrap_lrt"] = self.bootstrap
        return json_ready(payload)

    def summary(self) -> str:
        """The score model laid out like lmerTest's ``summary()``, then the notes."""
        return "\n".join([self.model.summary(), *(f"Note: {n}" for n in self.notes)])


def _reduced_terms(ratings: pd.DataFrame, terms: list[str]) -> tuple[list[str], list[str]]:
    """Drop a ``case`` term (and its interactions) when one case only was rated, with a note."""
    notes = []
    if "case" in terms and "case" in ratings and ratings["case"].nunique() == 1:
        only = ratings["case"].iloc[0]
        terms = [t for t in terms if t not in ("case", "case:cohort", "cohort:case")]
        notes.append(f"only {only} characters were rated: the case term is left out (reduced model)")
    return terms, notes


def fit_rating_model(ratings: pd.DataFrame, terms: list[str] | None = None, *, rater: str = "rater_key",
                     character: str = "char_id", score: str = "score", bootstrap: int = 0,
                     seed: int = BOOTSTRAP_LRT_SEED, bootstrap_terms: list[str] | None = None,
                     char_by_cohort: bool | None = None, sensitivity: bool = True) -> ModelResult:
    """The study's model: ``score ~ case [+ cohort] [+ covariates] + (1|rater) + (1|character)
    [+ (1|character:cohort)]`` by REML with Satterthwaite inference, the same model on the
    logit scale, and (with ``bootstrap`` draws) a parametric-bootstrap likelihood-ratio test
    of each term.

    ``terms`` default: ``["case"]`` plus ``"cohort"`` when there are several cohorts; one
    case only gives a stated reduced model without ``case``.  ``char_by_cohort`` adds the
    characters-within-cohorts intercept; by default it is there whenever ``cohort`` or
    ``case:cohort`` is tested, because without it a character-by-cohort variance makes those
    tests anti-conservative (their df would be those of the residual).  ``sensitivity=False``
    leaves the logit-scale model out (``logit_model`` None): the score model alone.

    >>> from hlstudy.cohorts.study import load_ratings
    >>> res = fit_rating_model(load_ratings())
    >>> res.fixed.loc["caseUppercase", ["estimate", "df"]].round(3).tolist()
    [1.035, 50.0]
    """
    if terms is None:
        terms = default_terms(ratings)
    check_model_data(ratings, score, (rater, character))
    terms, notes = _reduced_terms(ratings, list(terms))
    groups, labels = (rater, character), ("rater", "character")
    several = "cohort" in ratings and ratings["cohort"].nunique() > 1
    if char_by_cohort is None:
        char_by_cohort = several and any(t in terms for t in ("cohort", "case:cohort", "cohort:case"))
    if char_by_cohort:
        if not several:
            raise ModelError("(1 | character:cohort) needs ratings of at least two cohorts")
        groups, labels = (*groups, f"{character}:cohort"), (*labels, "character:cohort")
    model = linear_mixed_model(ratings, dv=score, fixed=terms, groups=groups, labels=labels)
    values = ratings[score].to_numpy(dtype=float)
    logit = None
    if sensitivity and not within_score_scale(values):
        notes.append(f"scores outside 0-100 ({values.min():g} to {values.max():g}): the logit-scale sensitivity "
                     "model is left out")
    elif sensitivity:
        squeezed = ratings.assign(**{f"{score}_logit": logit_scores(values)})
        logit = linear_mixed_model(squeezed, dv=f"{score}_logit", fixed=terms, groups=groups, labels=labels)
    boot = None
    if bootstrap:
        fit = model.fit
        design = design_matrix(ratings, terms)
        x = design.to_numpy()
        a = pd.factorize(group_values(ratings, rater))[0]
        dense = [pd.factorize(group_values(ratings, g))[0] for g in groups[1:]]
        b = dense[0] if len(dense) == 1 else dense
        tested = bootstrap_terms or [c for c in design.columns if c != INTERCEPT]
        y = ratings[score].to_numpy(dtype=float)
        boot = {name: parametric_bootstrap_lrt(y, x, a, b, [list(fit.names).index(name)], bootstrap, seed)
                for name in tested}
    return ModelResult(tuple(terms), model, logit, boot, tuple(notes), labels)
