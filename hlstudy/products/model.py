"""The study's rating models as tables, JSON and a figure (``hlstudy model`` and the report's
``model`` step): the rating model (:func:`hlstudy.lmer`: REML, Satterthwaite) with its logit
sensitivity model and the raters' ICC, the ordered beta model of the bounded slider on the
same formula, the three models' conclusions side by side in points.  The report's model step
reports one model throughout: the one the random-structure rule chose, with
``(1 | character:cohort)`` when several cohorts are compared.

The tables and ``model.json`` name the intercept ``Intercept`` (and keep their column
order), as every earlier version of them did; the fits themselves use R's ``(Intercept)``.
"""

from __future__ import annotations

import platform
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from hlstudy.analyses.random_structure import RULE_TEXT, RandomStructure, choose_random_structure
from hlstudy.analyses.rating_model import (
    BOOTSTRAP_LRT_SEED,
    ModelResult,
    default_terms,
    fit_rating_model,
    resolve_char_by_cohort,
    study_formula,
)
from hlstudy.cohorts.study import model_data
from hlstudy.models.design import INTERCEPT, ModelError
from hlstudy.models.fitted import FAMILIES
from hlstudy.models.reliability import rater_icc
from hlstudy.outputs import OutputFolder
from hlstudy.results import Result
from hlstudy.scale import within_score_scale
from hlstudy.tables import Table, interval, write_tables

if TYPE_CHECKING:
    from hlstudy.models.ordbeta import OrderedBetaMixedFit
    from hlstudy.products.results_section import ResultsSection

OUTPUT_COLUMNS = {"estimate": "estimate", "se": "se", "df": "df", "t": "t", "p": "p", "p_z": "p_z",
                  "ci_low": "ci95_low", "ci_high": "ci95_high"}


def output_fixed(table: pd.DataFrame) -> pd.DataFrame:
    """A fixed-effects table as the output files lay it out (``Intercept``; ci95_low, ci95_high).

    >>> t = pd.DataFrame({"estimate": [1.0], "se": [0.5], "df": [9.0], "t": [2.0], "p": [0.07],
    ...                   "ci_low": [-0.1], "ci_high": [2.1], "p_z": [0.05]}, index=["(Intercept)"])
    >>> output_fixed(t).reset_index().columns.tolist()
    ['term', 'estimate', 'se', 'df', 't', 'p', 'p_z', 'ci95_low', 'ci95_high']
    """
    out = table[list(OUTPUT_COLUMNS)].rename(columns=OUTPUT_COLUMNS)
    out.index = ["Intercept" if name == INTERCEPT else name for name in out.index]
    out.index.name = "term"
    return out


def model_json(result: ModelResult, icc: dict | None) -> dict:
    """The ``hlstudy model --json`` object and ``model.json``: :meth:`ModelResult.to_dict` with
    the raters' ICC after the variance components."""
    payload = result.to_dict()
    keys = list(payload)
    at = keys.index("variance") + 1
    return {**{k: payload[k] for k in keys[:at]}, "icc": icc, **{k: payload[k] for k in keys[at:]}}


def software_versions() -> str:
    """``Python x, numpy y, scipy z, pingouin w`` for the methods statement (pingouin's version read
    from its metadata: importing it would import matplotlib)."""
    from importlib.metadata import version

    import scipy

    return f"hlstudy lmer engine (exact-gradient REML); Python {platform.python_version()}, numpy {np.__version__}, " \
           f"scipy {scipy.__version__}, pingouin {version('pingouin')}"


def model_tables(result: ModelResult, icc: dict | None) -> list[Table]:
    """The fixed-effects tables (score and logit scale) with the methods statement as notes."""
    v = result.variances
    fit = result.model
    groups = fit.ngroups
    slopes = "; by-rater case slopes" if "(1 + case | rater)" in result.formula else ""
    nested = "; and for each character within each cohort" if "character:cohort" in v else ""
    components = ", ".join(f"{name} {value:.2f}" for name, value in v.items())
    methods = (f"Model: {result.formula}; REML; Satterthwaite df (lmerTest method) for t tests, z-test "
               f"p shown for comparison; random intercepts for rater and character (crossed{nested}){slopes}. "
               f"Variance components: {components}; n = {fit.nobs} ratings, {groups['rater']} raters, "
               f"{groups['character']} characters{'; SINGULAR FIT' if fit.singular else ''}. "
               f"Software: {software_versions()}.")
    notes = [methods, *result.notes]
    if icc:
        notes.append(f"ICC(2,1) = {icc['ICC2_1']['value']:.3f} [{icc['ICC2_1']['ci95'][0]:.3f}, "
                     f"{icc['ICC2_1']['ci95'][1]:.3f}], ICC(2,k) = {icc['ICC2_k']['value']:.3f} "
                     f"[{icc['ICC2_k']['ci95'][0]:.3f}, {icc['ICC2_k']['ci95'][1]:.3f}] ({icc['method_text']}).")
    cohorts = ", ".join(result.provenance.cohorts)
    tables = []
    scales = [("model_fixed_effects", result.fixed, "score points (0-100)")]
    if result.logit_model is not None:
        scales.append(("model_fixed_effects_logit", result.logit_fixed, "logit of score/100"))
    for name, table, scale in scales:
        values = output_fixed(table)
        display = pd.DataFrame({
            "Term": values.index,
            "Estimate": values["estimate"].map("{:.3f}".format),
            "SE": values["se"].map("{:.3f}".format),
            "df": values["df"].map("{:.1f}".format),
            "t": values["t"].map("{:.2f}".format),
            "p (Satterthwaite)": values["p"].map("{:.3g}".format),
            "p (z)": values["p_z"].map("{:.3g}".format),
            "95% CI": [interval(lo, hi) for lo, hi in zip(values["ci95_low"], values["ci95_high"], strict=True)],
        })
        tables.append(Table(name, f"Crossed mixed model of human-likeness, {scale} ({cohorts}).",
                            values, display.reset_index(drop=True), result.provenance.simulated, tuple(notes)))
    return tables


def ordbeta_tables(model: OrderedBetaMixedFit) -> list[Table]:
    """The ordered beta model's coefficients (logit scale) with each term's average marginal
    effect in points, and the fit's notes (cutpoints, piles)."""
    k1, k2 = model.cutpoints
    n0, n1 = model.n_at_bounds
    values = model.fixed.drop(columns="estimable").join(model.ame.add_prefix("ame_"), how="left")
    values.index = ["Intercept" if name == INTERCEPT else name for name in values.index]
    values.index.name = "term"
    display = pd.DataFrame({
        "Term": values.index,
        "Estimate (logit)": values["estimate"].map("{:.3f}".format),
        "SE": values["se"].map("{:.3f}".format),
        "z": values["z"].map("{:.2f}".format),
        "p": values["p"].map("{:.3g}".format),
        "AME (points)": values["ame_estimate"].map(lambda v: "" if pd.isna(v) else f"{v:.2f}"),
        "AME 95% CI": [("" if pd.isna(lo) else interval(lo, hi)) for lo, hi in
                       zip(values["ame_ci_low"], values["ame_ci_high"], strict=True)],
    })
    vc = model.varcorr
    sds = ", ".join(f"{r.grp}{'' if r.var1 == INTERCEPT else ' ' + r.var1} {r.sdcor:.3f}"
                    for r in vc[vc["var2"].isna()].itertuples())
    notes = (f"Model: {model.formula}; maximum likelihood, Laplace approximation over the random effects "
             f"(glmmTMB's ordbeta family). SD {sds} (logit scale); precision phi {model.phi:.3f}; cutpoints "
             f"{k1:.3f}, {k2:.3f}; {n0} ratings at 0 and {n1} at 100 of {model.nobs}; log-likelihood "
             f"{model.loglik:.2f}. "
             "AME: the average change in the expected score (0-100) for the term (per unit of a numeric "
             "term), at the fitted rater and character effects; delta-method 95% CI.", *model.notes())
    cohorts = ", ".join(model.provenance.cohorts)
    return [Table("model_ordered_beta", f"Ordered beta mixed model of human-likeness ({cohorts}).", values,
                  display.reset_index(drop=True), model.provenance.simulated, tuple(notes))]


def comparison_table(frame: pd.DataFrame, simulated: bool, cohorts: str) -> Table:
    """The three models' conclusions on the same terms, in points (:func:`compare_models`)."""
    values = frame.set_index(["model", "term"])
    display = pd.DataFrame({
        "Model": frame["model"], "Term": frame["term"],
        "Effect (points)": frame["estimate"].map("{:.2f}".format),
        "95% CI": [interval(lo, hi) for lo, hi in zip(frame["ci_low"], frame["ci_high"], strict=True)],
        "p": frame["p"].map("{:.3g}".format),
    })
    notes = ("Gaussian: the coefficient (Satterthwaite t). Logit squeeze: the logit model's average marginal "
             "effect back-transformed to points at the fitted rater and character effects (delta-method CI, "
             "Satterthwaite p of the coefficient). Ordered beta: its average marginal effect (delta-method CI, "
             "Wald z p). Figure model_fit_distribution shows which model's implied scores match the data.",)
    return Table("model_comparison", f"The three rating models' conclusions, in points ({cohorts}).", values,
                 display, simulated, notes)


@dataclass(frozen=True)
class ModelProduct:
    """One fitted model of the ratings as the ``model`` command gives it: the result (the shared
    :class:`~hlstudy.results.Result` interface), its JSON object and its tables."""

    result: Result
    json: dict
    tables: list[Table]


def study_model(ratings: pd.DataFrame, terms: list[str], *, family: str = "gaussian", bootstrap: int = 0,
                seed: int = BOOTSTRAP_LRT_SEED, char_by_cohort: bool | None = None,
                sensitivity: bool = False, slopes: bool = False) -> ModelProduct:
    """Fit the study's model with ``terms`` in ``family``: ``"gaussian"`` (:func:`hlstudy.lmer`;
    ``bootstrap`` draws of a parametric-bootstrap LRT; with ``sensitivity`` also its logit-scale
    model and the raters' ICC, as the report has them) or ``"ordbeta"`` (the ordered beta model
    of the slider, the same formula); ``slopes``: by-rater case slopes.

    >>> from hlstudy.cohorts import load_ratings
    >>> product = study_model(load_ratings(), ["case"])
    >>> round(product.json["fixed"]["caseUppercase"]["df"], 3), [t.name for t in product.tables]
    (50.0, ['model_fixed_effects'])
    >>> [t.name for t in study_model(load_ratings(), ["case"], sensitivity=True).tables]
    ['model_fixed_effects', 'model_fixed_effects_logit']
    """
    if family not in FAMILIES:
        raise ModelError(f"unknown family {family!r}: choose one of {', '.join(FAMILIES)}")
    if family == "ordbeta":
        from hlstudy.models.ordbeta import ordbeta  # the Laplace engine only where it is used

        if bootstrap:
            raise ModelError("--bootstrap is a test of the Gaussian model: leave it out with --family ordbeta")
        data = model_data(ratings)
        formula = study_formula(terms, slopes=slopes, char_by_cohort=resolve_char_by_cohort(data, terms,
                                                                                            char_by_cohort))
        model = ordbeta(formula, data)
        return ModelProduct(model, model.to_dict(), ordbeta_tables(model))
    result = fit_rating_model(ratings, terms, bootstrap=bootstrap, seed=seed, char_by_cohort=char_by_cohort,
                              sensitivity=sensitivity, slopes=slopes)
    icc = rater_icc(ratings) if sensitivity else None
    return ModelProduct(result, model_json(result, icc), model_tables(result, icc))


def bounded_sensitivity(ratings: pd.DataFrame, gaussian: ModelProduct
                        ) -> tuple[OrderedBetaMixedFit, pd.DataFrame, list[Table]]:
    """The ordered beta model on the terms of ``gaussian`` (a :func:`study_model` with
    ``sensitivity``), the three models' comparison in points, and their tables (scores within
    0-100: the ordered beta model is of the bounded slider).

    >>> from hlstudy.cohorts import load_ratings
    >>> r = load_ratings()
    >>> ordbeta, comparison, tables = bounded_sensitivity(r, study_model(r, ["case"], sensitivity=True))
    >>> [t.name for t in tables], sorted(set(comparison["model"]))
    (['model_ordered_beta', 'model_comparison'], ['Gaussian', 'logit squeeze', 'ordered beta'])
    """
    from hlstudy.analyses.bounded import compare_models, fit_ordered_beta  # the Laplace engine only here

    result = gaussian.result
    ordbeta = fit_ordered_beta(ratings, result)
    comparison = compare_models(result.model, result.logit_model, ordbeta)
    cohorts = ", ".join(result.provenance.cohorts)
    tables = [*ordbeta_tables(ordbeta), comparison_table(comparison, result.provenance.simulated, cohorts)]
    return ordbeta, comparison, tables


@dataclass(frozen=True)
class StudyModels:
    """What :func:`write_study_models` fitted and wrote: the files, ``model.json``'s payload,
    the three-model comparison (None when scores leave 0-100) and the ordered beta model's notes."""

    written: list[Path]
    payload: dict
    comparison: pd.DataFrame | None = None
    notes: tuple[str, ...] = ()
    structure: RandomStructure | None = None
    results: ResultsSection | None = None


def random_structure_display(choice: RandomStructure) -> pd.DataFrame:
    """:attr:`RandomStructure.table` as printed text, one row per model."""
    values = choice.table
    return pd.DataFrame({
        "Model": values.index, "Formula": values["formula"],
        "Singular": values["singular"].map({True: "yes", False: "no"}),
        "ML deviance": values["ml_deviance"].map("{:.2f}".format), "AIC (ML)": values["ml_aic"].map("{:.1f}".format),
        "Case effect": values["case_estimate"].map("{:.3f}".format), "SE": values["case_se"].map("{:.3f}".format),
        "df": values["case_df"].map("{:.1f}".format), "p": values["case_p"].map("{:.3g}".format),
        "Reported": values["chosen"].map({True: "yes", False: ""})}).reset_index(drop=True)


def random_structure_table(choice: RandomStructure, simulated: bool, cohorts: str) -> Table:
    """The intercepts-only and the maximal (by-rater case slopes) models side by side: fit checks,
    criteria, the case effect's test, which one is reported and why."""
    t = choice
    notes = (f"Likelihood ratio on ML refits: chi2({t.df}) = {t.chisq:.3f}, p = {t.p:.3g} (a variance tested on "
             "its boundary: conservative).", f"Rule: {RULE_TEXT}.", f"Reported: the {choice.chosen} model, because "
             f"{choice.reason}.")
    return Table("model_random_structure", f"Random-effects structure of the rating model ({cohorts}).",
                 choice.table, random_structure_display(choice), simulated, notes)


def write_study_models(ratings: pd.DataFrame, folder: OutputFolder) -> StudyModels:
    """Fit the study's models and the ICC, write their tables, ``model.json``,
    ``model_ordered_beta.json``, ``model_random_structure.json`` (intercepts-only beside by-rater
    case slopes, :mod:`hlstudy.analyses.random_structure`) and the ``model_fit_distribution``
    figure into ``folder``.

    One model throughout: the random-structure rule chooses the structure (intercepts only, or
    by-rater case slopes; with several cohorts both have ``(1 | character:cohort)``), and the
    headline tables, the sensitivity models, the F tests, marginal means, R², diagnostics,
    paragraph and R calls all report that model.  Scores outside 0-100 (stated in the model's
    notes) leave the bounded-scale models out.
    """
    terms = default_terms(ratings)
    structure = choose_random_structure(ratings, tuple(terms))
    gaussian = study_model(ratings, terms, sensitivity=True,  # `hlstudy model --sensitivity`
                           slopes=structure.chosen == "maximal")
    result, payload = gaussian.result, gaussian.json
    simulated = result.provenance.simulated
    cohorts = ", ".join(result.provenance.cohorts)
    structure_json = {"simulated": simulated, **structure.to_dict()}
    from hlstudy.products.results_section import write_results_section

    results = write_results_section(ratings, result, structure, folder)
    if not within_score_scale(ratings["score"]):
        written = write_tables([*gaussian.tables, random_structure_table(structure, simulated, cohorts)], folder)
        written.append(folder.write_json("model.json", payload))
        written.append(folder.write_json("model_random_structure.json", structure_json))
        return StudyModels(written + results.written, payload, structure=structure, results=results)
    from hlstudy.figures.models import model_fit_figure  # matplotlib only where a figure is drawn
    from hlstudy.figures.style import save_figure

    ordbeta, comparison, bounded_tables = bounded_sensitivity(ratings, gaussian)
    tables = [*gaussian.tables, *bounded_tables, random_structure_table(structure, simulated, cohorts)]
    written = write_tables(tables, folder)
    written.append(folder.write_json("model.json", payload))
    written.append(folder.write_json("model_ordered_beta.json", ordbeta.to_dict()))
    written.append(folder.write_json("model_random_structure.json", structure_json))
    from hlstudy.analyses.bounded import implied_scores

    implied = implied_scores(result.model, result.logit_model, ordbeta)
    written += save_figure(model_fit_figure(implied, simulated=simulated), folder, "model_fit_distribution")
    return StudyModels(written + results.written, payload, comparison, tuple(ordbeta.notes()), structure, results)
