"""The study's rating model, a formula handed to :func:`hlstudy.lmer`:

    score ~ case [+ cohort] [+ covariates] + (1 | rater) + (1 | character) [+ (1 | character:cohort)]

(with ``slopes``: ``(1 + case | rater)``), its logit-scale sensitivity model (the same formula
for Smithson & Verkuilen's squeezed logit of score/100) and an optional parametric-bootstrap
test of each fixed term (:func:`hlstudy.compare` with ``method="bootstrap"``), with the study's
rules for choosing and reducing terms (:func:`default_terms`, :func:`fit_rating_model`).
The ratings enter as :func:`hlstudy.cohorts.study.model_data` lays them out (``rater`` unique
across cohorts, ``character``), so the formulas read as an R user writes them.  Computation on
frames only: no file is read or written.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import special  # the normal tail without importing scipy.stats

from hlstudy.cohorts.study import model_data
from hlstudy.display import agree, counted
from hlstudy.models.design import INTERCEPT, ModelError, quote_name
from hlstudy.models.inference.comparison import compare
from hlstudy.models.lmer import LinearMixedFit, lmer
from hlstudy.provenance import Provenance
from hlstudy.results import Result, json_ready
from hlstudy.scale import within_score_scale

__all__ = ["BOOTSTRAP_LRT_SEED", "LOGIT_RESPONSE", "ModelResult", "default_terms", "fit_rating_model",
           "logit_scores", "study_formula"]

BOOTSTRAP_LRT_SEED = 1
#: The logit model's response column.
LOGIT_RESPONSE = "score_logit"
#: The variance components' names in the study's own words (model.json, the methods note).
COMPONENT_NAMES = {"rater": "rater", "character": "character", "character:cohort": "character:cohort"}


def logit_scores(scores: np.ndarray) -> np.ndarray:
    """logit of score/100 after Smithson & Verkuilen's (2006) squeeze (s (n - 1) + 0.5) / n,
    n = number of ratings, so that 0 and 100 stay finite.

    >>> logit_scores(np.array([0.0, 50.0, 100.0])).round(3).tolist()
    [-1.609, 0.0, 1.609]
    """
    n = len(scores)
    p = (np.asarray(scores, float) / 100.0 * (n - 1) + 0.5) / n
    return np.log(p / (1 - p))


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


def _quoted(term: str) -> str:
    """A term of column names for a formula: each name back-quoted unless it is a plain name."""
    return ":".join(quote_name(p.strip()) for p in str(term).split(":"))


def study_formula(terms: list[str] | tuple[str, ...], *, response: str = "score", slopes: bool = False,
                  char_by_cohort: bool = False) -> str:
    """The study's model as an lme4 formula on :func:`~hlstudy.cohorts.study.model_data`'s columns.

    >>> study_formula(["case", "cohort"], char_by_cohort=True)
    'score ~ case + cohort + (1 | rater) + (1 | character) + (1 | character:cohort)'
    >>> study_formula(["case"], slopes=True)
    'score ~ case + (1 + case | rater) + (1 | character)'
    """
    rhs = " + ".join(_quoted(t) for t in terms) if terms else "1"
    rater = "(1 + case | rater)" if slopes else "(1 | rater)"
    nested = " + (1 | character:cohort)" if char_by_cohort else ""
    return f"{response} ~ {rhs} + {rater} + (1 | character){nested}"


def with_z_tests(fixed: pd.DataFrame) -> pd.DataFrame:
    """A fixed-effects table with ``p_z``, the normal approximation's p (what statsmodels' MixedLM
    reports; anti-conservative with few raters), beside Satterthwaite's.

    >>> with_z_tests(pd.DataFrame({"t": [1.959964]}))["p_z"].round(4).tolist()
    [0.05]
    """
    return fixed.assign(p_z=2.0 * special.ndtr(-np.abs(fixed["t"].to_numpy(dtype=float))))


@dataclass(frozen=True, repr=False)
class ModelResult(Result):
    """The study's rating model: the score model (a :class:`~hlstudy.models.lmer.LinearMixedFit`),
    the same model on the logit scale (sensitivity; None when scores leave 0-100), an optional
    bootstrap LRT per fixed term; ``notes`` say how the model was reduced."""

    terms: tuple[str, ...]
    model: LinearMixedFit
    logit_model: LinearMixedFit | None
    bootstrap: dict | None
    notes: tuple[str, ...] = ()

    @property
    def formula(self) -> str:
        """The model in lme4 notation."""
        return self.model.formula

    @property
    def fixed(self) -> pd.DataFrame:
        """The score model's fixed effects (lmerTest's table, 95 % CIs, and ``p_z``)."""
        return with_z_tests(self.model.fixed)

    @property
    def logit_fixed(self) -> pd.DataFrame | None:
        """The logit model's fixed effects (None without a logit model)."""
        return with_z_tests(self.logit_model.fixed) if self.logit_model is not None else None

    @property
    def variances(self) -> dict[str, float]:
        """The score model's variance components by the study's names (``rater``, ``character``,
        ``character:cohort``, a slope as ``rater caseUppercase``, ``residual``)."""
        return component_variances(self.model)

    @property
    def singular(self) -> bool:
        """lme4's ``isSingular`` of the score model."""
        return self.model.singular

    @property
    def provenance(self) -> Provenance:
        """The ratings' provenance."""
        return self.model.provenance

    def to_dict(self) -> dict:
        """The fit as ``hlstudy model --json`` prints it (the intercept named ``Intercept``, as
        every earlier ``model.json``): formula, fixed effects, variance components of the score
        and logit models, REML criterion, singular, counts, simulated, notes (and the bootstrap)."""

        def fixed(table: pd.DataFrame) -> dict:
            return {("Intercept" if name == INTERCEPT else str(name)):
                    {k: float(r[k]) for k in ("estimate", "se", "df", "p", "p_z")} for name, r in table.iterrows()}

        groups = self.model.ngroups
        payload = {
            "formula": self.formula,
            "fixed": fixed(self.fixed),
            "variance": self.variances,
            "logit_fixed": fixed(self.logit_fixed) if self.logit_model is not None else None,
            "logit_variance": component_variances(self.logit_model) if self.logit_model is not None else None,
            "reml_criterion": self.model.criterion,
            "singular": self.model.singular,
            "n": self.model.nobs,
            "n_raters": groups["rater"],
            "n_characters": groups["character"],
            "simulated": self.provenance.simulated,
            "notes": list(self.notes),
        }
        if self.bootstrap:
            payload["bootstrap_lrt"] = self.bootstrap
        return json_ready(payload)

    def summary(self) -> str:
        """The score model laid out like lmerTest's ``summary()``, then the notes."""
        return "\n".join([self.model.summary(), *(f"Note: {n}" for n in self.notes)])


def component_variances(fit: LinearMixedFit) -> dict[str, float]:
    """Each variance of ``fit``'s random part by the study's names, the residual last.

    >>> import hlstudy as hl
    >>> from hlstudy.cohorts.study import model_data
    >>> fit = hl.lmer("score ~ case + (1 | rater) + (1 | character)", model_data(hl.load_ratings()))
    >>> list(component_variances(fit))
    ['rater', 'character', 'residual']
    """
    out = {}
    rows = fit.varcorr
    variances = rows[rows["var2"].isna() & (rows["grp"] != "Residual")]
    # rater first, then characters, then characters within cohorts (the study's reading order)
    order = {"rater": 0, "character": 1, "character:cohort": 2}
    for r in sorted(variances.itertuples(), key=lambda r: (order.get(str(r.grp).split(".")[0], 3), r.Index)):
        group = COMPONENT_NAMES.get(str(r.grp), str(r.grp))
        out[group if r.var1 == INTERCEPT else f"{group} {r.var1}"] = float(r.vcov)
    out["residual"] = float(fit.sigma**2)
    return out


def _reduced_terms(ratings: pd.DataFrame, terms: list[str]) -> tuple[list[str], list[str]]:
    """Drop a ``case`` term (and its interactions) when one case only was rated, with a note."""
    notes = []
    if "case" in terms and "case" in ratings and ratings["case"].nunique() == 1:
        only = ratings["case"].iloc[0]
        terms = [t for t in terms if t not in ("case", "case:cohort", "cohort:case")]
        notes.append(f"only {only} characters were rated: the case term is left out (reduced model)")
    return terms, notes


def check_ratings(data: pd.DataFrame) -> None:
    """Refuse, in the study's words, ratings no rating model can be fitted to (``data`` as
    :func:`~hlstudy.cohorts.study.model_data` lays them out)."""
    if data.empty:
        raise ModelError("no ratings to model")
    scores = pd.to_numeric(data["score"], errors="coerce").to_numpy(dtype=float)
    if not np.isfinite(scores).all():
        raise ModelError("some scores are missing or not finite; drop them first")
    if np.ptp(scores) == 0:
        raise ModelError(f"every score is {scores[0]:g}: there is no variation to model")
    for column, what in (("rater", "rater"), ("character", "character")):
        empty = data[column].isna().to_numpy() | (data[column].astype(str) == "nan").to_numpy()
        if empty.any():
            rows = ", ".join(str(r + 1) for r in np.flatnonzero(empty)[:5]) + (", ..." if empty.sum() > 5 else "")
            raise ModelError(f"the {what} is missing in {counted(int(empty.sum()), 'rating')} "
                             f"({agree(int(empty.sum()), 'row')} {rows}): drop them first")
        levels = data[column].nunique()
        if levels < 2:
            raise ModelError(f"{levels} {what}: a crossed model needs at least 2 {what}s to separate their variance "
                             "from the residual")


def resolve_char_by_cohort(data: pd.DataFrame, terms: list[str] | tuple[str, ...], char_by_cohort: bool | None
                           ) -> bool:
    """Whether the study's model has ``(1 | character:cohort)``: as asked, or by default whenever
    ``cohort`` or ``case:cohort`` is tested (several cohorts); refused with one cohort.

    >>> resolve_char_by_cohort(pd.DataFrame({"cohort": ["a", "b"]}), ["case", "cohort"], None)
    True
    """
    several = "cohort" in data and data["cohort"].nunique() > 1
    if char_by_cohort is None:
        char_by_cohort = several and any(t in terms for t in ("cohort", "case:cohort", "cohort:case"))
    if char_by_cohort and not several:
        raise ModelError("(1 | character:cohort) needs ratings of at least two cohorts")
    return bool(char_by_cohort)


def fit_rating_model(ratings: pd.DataFrame, terms: list[str] | None = None, *, rater: str = "rater_key",
                     character: str = "char_id", score: str = "score", bootstrap: int = 0,
                     seed: int = BOOTSTRAP_LRT_SEED, char_by_cohort: bool | None = None, slopes: bool = False,
                     sensitivity: bool = True) -> ModelResult:
    """The study's model: ``score ~ case [+ cohort] [+ covariates] + (1|rater) + (1|character)
    [+ (1|character:cohort)]`` by REML with Satterthwaite inference (:func:`hlstudy.lmer`), the
    same model on the logit scale, and (with ``bootstrap`` draws) a parametric-bootstrap
    likelihood-ratio test of each fixed term.

    ``terms`` default: ``["case"]`` plus ``"cohort"`` when there are several cohorts; one
    case only gives a stated reduced model without ``case``.  ``char_by_cohort`` adds the
    characters-within-cohorts intercept; by default it is there whenever ``cohort`` or
    ``case:cohort`` is tested, because without it a character-by-cohort variance makes those
    tests anti-conservative (their df would be those of the residual).  ``slopes``: by-rater
    case slopes, ``(1 + case | rater)``.  ``sensitivity=False`` leaves the logit-scale model out
    (``logit_model`` None): the score model alone.

    >>> from hlstudy.cohorts.study import load_ratings
    >>> res = fit_rating_model(load_ratings())
    >>> res.formula
    'score ~ case + (1 | rater) + (1 | character)'
    >>> res.fixed.loc["caseUppercase", ["estimate", "df"]].round(3).tolist()
    [1.035, 50.0]
    """
    data = model_data(ratings, score=score, rater=rater, character=character)
    check_ratings(data)
    if terms is None:
        terms = default_terms(data)
    terms, notes = _reduced_terms(data, list(terms))
    char_by_cohort = resolve_char_by_cohort(data, terms, char_by_cohort)
    if slopes and "case" not in terms:
        raise ModelError("by-rater case slopes need the case term (ratings of both cases)")
    formula = study_formula(terms, slopes=slopes, char_by_cohort=char_by_cohort)
    model = lmer(formula, data)
    values = data["score"].to_numpy(dtype=float)
    logit = None
    if sensitivity and not within_score_scale(values):
        notes.append(f"scores outside 0-100 ({values.min():g} to {values.max():g}): the logit-scale sensitivity "
                     "model is left out")
    elif sensitivity:
        squeezed = data.assign(**{LOGIT_RESPONSE: logit_scores(values)})
        logit = lmer(study_formula(terms, response=LOGIT_RESPONSE, slopes=slopes, char_by_cohort=char_by_cohort),
                     squeezed)
    boot = None
    if bootstrap:
        boot = {}
        for term in terms:
            smaller = study_formula([t for t in terms if t != term], slopes=slopes, char_by_cohort=char_by_cohort)
            table = compare(lmer(smaller, data, reml=False, inference=False), model, method="bootstrap",
                            n_boot=bootstrap, seed=seed).table
            boot[term] = {"lr": float(table["Chisq"].iloc[1]), "p_boot": float(table["p_boot"].iloc[1]),
                          "p_chi2": float(table["p"].iloc[1]), "df": int(table["Df"].iloc[1]),
                          "n_boot": int(bootstrap), "seed": int(seed)}
    return ModelResult(tuple(terms), model, logit, boot, tuple(notes))
