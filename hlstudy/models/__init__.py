"""Mixed-effects models of the ratings: the crossed-LMM engine, small-sample inference,
reliability, power.

:func:`mixed_model` fits any ``dv ~ fixed + (1|a) + (1|b)`` by REML with the package's
engine (:mod:`hlstudy.models.crossed`) and Satterthwaite df (:mod:`hlstudy.models.inference`);
:func:`fit_rating_model` is the study's model on a ratings frame (and the same model on the
logit scale as a sensitivity analysis).  Everything here is computation on frames: no file
is read or written.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from hlstudy.characters import CHAR_IDS, parse_character
from hlstudy.errors import HlstudyError, InputFileError
from hlstudy.models.bounded import OrderedBetaModel, ordered_beta_model
from hlstudy.models.crossed import CrossedFit
from hlstudy.models.design import INTERCEPT, ModelError, design_matrix
from hlstudy.models.inference import parametric_bootstrap_lrt
from hlstudy.models.lmm import MixedModel, _check_model_data, group_values, linear_mixed_model, logit_scores
from hlstudy.models.ordinal import LikertModel, likert_model
from hlstudy.provenance import Provenance, provenance_of, with_provenance

__all__ = ["FAMILIES", "LikertModel", "MixedModel", "ModelError", "ModelResult", "OrderedBetaModel",
           "attach_covariates", "fit_rating_model", "likert_model", "logit_scores", "mixed_model"]

#: The response families :func:`mixed_model` fits.
FAMILIES = ("gaussian", "ordbeta")


def mixed_model(data: pd.DataFrame, *, dv: str = "score", fixed: list[str] | tuple[str, ...] = ("case",),
                groups: tuple[str, str] = ("rater", "character"), reml: bool = True,
                labels: tuple[str, str] | None = None, family: str = "gaussian",
                bounds: tuple[float, float] = (0.0, 100.0)) -> MixedModel | OrderedBetaModel:
    """Fit ``dv ~ fixed + (1 | groups[0]) + (1 | groups[1])``, crossed random intercepts.

    ``family="gaussian"`` (default): a linear mixed model by REML (``reml``) with lmerTest's
    Satterthwaite inference, :func:`hlstudy.models.lmm.linear_mixed_model` (R:
    ``lmerTest::lmer``).  ``family="ordbeta"``: the ordered beta model for a bounded slider
    with piles at its ``bounds``, by ML with the Laplace approximation,
    :func:`hlstudy.models.bounded.ordered_beta_model` (R: ``glmmTMB(..., family = ordbeta)``).

    Parameters
    ----------
    data : DataFrame
        One row per observation.
    dv : str
        The response column.
    fixed : list of str
        Fixed-effect terms: columns (numeric as is, others as factors in treatment coding,
        named as R names them) or interactions ``a:b``; an intercept is always included.
    groups : (str, str)
        The two crossed grouping columns (e.g. raters and characters).
    reml : bool
        REML (default) or maximum likelihood (Gaussian family; ordbeta is always ML).
    labels : (str, str), optional
        Names of the two variance components in the fit (default: ``groups``).
    family : {"gaussian", "ordbeta"}
    bounds : (float, float)
        The scale's ends for ``family="ordbeta"`` (default 0-100).

    Returns
    -------
    MixedModel or OrderedBetaModel
        ``.fixed``, ``.summary()`` and the family's own parts (``.variances`` and
        ``.criterion``; ``.ame``, ``.cutpoints``, ``.phi``, ``.loglik``).

    Raises
    ------
    ModelError
        No variation, fewer than two levels of a group, a term that does not vary, a missing
        column or covariate value, a score outside the bounds (ordbeta), an unknown family.

    Examples
    --------
    >>> import hlstudy as hl
    >>> m = hl.mixed_model(hl.load_ratings(), dv="score", fixed=["case"], groups=("rater", "char_id"))
    >>> m.fixed.loc["caseUppercase", ["estimate", "df"]].round(3).tolist()
    [1.035, 50.0]
    """
    if family == "gaussian":
        return linear_mixed_model(data, dv=dv, fixed=fixed, groups=groups, reml=reml, labels=labels)
    if family == "ordbeta":
        return ordered_beta_model(data, dv=dv, fixed=fixed, groups=groups, bounds=bounds)
    raise ModelError(f"unknown family {family!r}: choose one of {', '.join(FAMILIES)}")


@dataclass(frozen=True)
class ModelResult:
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


REGISTRY_COLUMNS = ("case", "letter", "glyph")
BOOTSTRAP_LRT_SEED = 1


def attach_covariates(ratings: pd.DataFrame, covariates: pd.DataFrame, source: str = "covariates") -> pd.DataFrame:
    """Join per-character covariates (a ``character`` column in any registry spelling).

    The registry's own columns win: a ``case``, ``letter`` or ``glyph`` column (as a
    features table has) is checked against the registry and dropped; one that contradicts
    it is an error naming the row.  A covariate named like a column of the ratings
    (``score``, ``rater``, ...) is an error.

    >>> from hlstudy.characters import registry_frame
    >>> r = pd.DataFrame({"char_id": pd.Categorical(["A_Uppercase"]), "case": ["Uppercase"], "score": [50.0]})
    >>> list(attach_covariates(r, registry_frame().assign(x=1.0)).columns)
    ['char_id', 'case', 'score', 'order', 'x']
    """
    from hlstudy.characters import get_character, normalise_case

    column = next((c for c in covariates.columns if str(c).lower() in ("character", "char_id", "char")), None)
    if column is None:
        raise InputFileError(source, f"no character column; found {list(covariates.columns)}")
    table = covariates.copy()
    try:
        table["char_id"] = [parse_character(v) for v in table[column]]
    except HlstudyError as exc:
        raise InputFileError(source, str(exc), column=column) from None
    if table["char_id"].duplicated().any():
        first = int(np.flatnonzero(table["char_id"].duplicated())[0]) + 1
        raise InputFileError(source, "a character appears twice", row=first, column=column)
    registry = {c: get_character(c) for c in table["char_id"]}
    for name in REGISTRY_COLUMNS:
        own = next((c for c in table.columns if c != column and str(c).lower() == name), None)
        if own is None:
            continue
        for i, (char_id, value) in enumerate(zip(table["char_id"], table[own], strict=True)):
            expected = {"case": registry[char_id].case, "letter": registry[char_id].letter,
                        "glyph": registry[char_id].glyph}[name]
            given = str(value).strip()
            try:
                given = normalise_case(given) if name == "case" else given
            except HlstudyError:
                pass
            if given != expected and not (name == "letter" and given.upper() == expected):
                raise InputFileError(source, f"{name} {str(value)!r} contradicts the registry ({char_id} is "
                                             f"{expected!r})", row=i + 1, column=own)
        table = table.drop(columns=own)
    table = table.drop(columns=[column] if column != "char_id" else [])
    clashes = [c for c in table.columns if c != "char_id" and c in ratings.columns]
    if clashes:
        raise InputFileError(source, f"covariate column(s) {clashes} have the names of the ratings' own columns; "
                                     "rename them", column=clashes[0])
    merged = ratings.assign(char_id=ratings["char_id"].astype(str)).merge(table, on="char_id", how="left")
    merged["char_id"] = pd.Categorical(merged["char_id"], categories=list(CHAR_IDS), ordered=True)
    return with_provenance(merged, provenance_of(ratings))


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
                     char_by_cohort: bool | None = None) -> ModelResult:
    """The study's model: ``score ~ case [+ cohort] [+ covariates] + (1|rater) + (1|character)
    [+ (1|character:cohort)]`` by REML with Satterthwaite inference, the same model on the
    logit scale, and (with ``bootstrap`` draws) a parametric-bootstrap likelihood-ratio test
    of each term.

    ``terms`` default: ``["case"]`` plus ``"cohort"`` when there are several cohorts; one
    case only gives a stated reduced model without ``case``.  ``char_by_cohort`` adds the
    characters-within-cohorts intercept; by default it is there whenever ``cohort`` or
    ``case:cohort`` is tested, because without it a character-by-cohort variance makes those
    tests anti-conservative (their df would be those of the residual).

    >>> from hlstudy.cohorts import load_ratings
    >>> res = fit_rating_model(load_ratings())
    >>> res.fixed.loc["caseUppercase", ["estimate", "df"]].round(3).tolist()
    [1.035, 50.0]
    """
    if terms is None:
        terms = ["case"] + (["cohort"] if "cohort" in ratings and ratings["cohort"].nunique() > 1 else [])
    _check_model_data(ratings, score, (rater, character))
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
    if values.min() < 0 or values.max() > 100:
        notes.append(f"scores outside 0-100 ({values.min():g} to {values.max():g}): the logit-scale sensitivity "
                     "model is left out")
    else:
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
