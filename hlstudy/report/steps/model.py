"""Step ``model``: the study's rating models (:mod:`hlstudy.products.model` fits them and
writes their files; ``hlstudy model`` writes the same tables) and their section of the report."""

from __future__ import annotations

import pandas as pd

from hlstudy.analyses.random_structure import RULE_TEXT, RandomStructure
from hlstudy.products.model import random_structure_display, write_study_models
from hlstudy.products.results_section import ResultsSection
from hlstudy.report.context import Block, ReportContext, Step, StepOutput, cohort_inputs
from hlstudy.tables import interval

TITLE = "Crossed mixed model"


def structure_blocks(structure: RandomStructure) -> list[Block]:
    """The random-effects structure paragraph: both models' case test, the reported one and why."""
    t = structure
    text = (f"Random-effects structure (model_random_structure): case varies within raters, so the maximal model "
            f"adds by-rater case slopes. Likelihood ratio on ML refits: chi2({t.df}) = {t.chisq:.2f}, "
            f"p = {t.p:.3g}. Reported: the {structure.chosen} model, because {structure.reason}. "
            f"Rule: {RULE_TEXT}.")
    return [("p", text), ("table", random_structure_display(structure))]


def section(payload: dict, comparison: pd.DataFrame | None = None, notes: list[str] | None = None,
            structure: RandomStructure | None = None, results: ResultsSection | None = None) -> list[Block]:
    """The report's model section, from :func:`model_json` (the three-model comparison and the
    random-effects structure where fitted)."""
    rows = [{"term": k, "estimate": f"{v['estimate']:.3f}", "SE": f"{v['se']:.3f}", "df": f"{v['df']:.1f}",
             "p (Satterthwaite)": f"{v['p']:.3g}", "p (z)": f"{v['p_z']:.3g}"} for k, v in payload["fixed"].items()]
    variance = ", ".join(f"{k} {v:.2f}" for k, v in payload["variance"].items())
    blocks: list[Block] = [("p", f"`{payload['formula']}`, REML; variance components: {variance}; "
                                 f"n = {payload['n']}."), ("table", pd.DataFrame(rows))]
    if comparison is not None:
        text = ("The same terms in three models, in points: the Gaussian model, the logit model after the "
                "squeeze, and the ordered beta model of the bounded slider (model_comparison; their implied "
                "score distributions: model_fit_distribution).")
        if notes:
            text += " Ordered beta: " + "; ".join(notes) + "."
        shown = comparison.assign(estimate=comparison["estimate"].map("{:.2f}".format),
                                  ci=[interval(lo, hi) for lo, hi in zip(comparison["ci_low"], comparison["ci_high"],
                                                                          strict=True)],
                                  p=comparison["p"].map("{:.3g}".format))
        blocks += [("p", text), ("table", shown[["model", "term", "estimate", "ci", "p"]].rename(
            columns={"estimate": "effect (points)", "ci": "95% CI"}))]
    if structure is not None:
        blocks += structure_blocks(structure)
    if results is not None:
        blocks += [("p", "Results paragraph (APA style; every number is in model_f_tests, model_marginal_means, "
                         "model_icc or the tables above; diagnostics: model_diagnostics): " + results.paragraph),
                   ("image", ("model_diagnostics.png", "diagnostics of the reported model: residuals, Q-Q plots, "
                                                        "conditional modes with 95% intervals")),
                   ("p", "The same models in R (a data frame `ratings` with the columns the formulas name, `rater` "
                         "unique across cohorts; `wide`: characters x raters):"),
                   ("list", [f"`{call}`" for call in results.calls])]
    return blocks


def run(ctx: ReportContext) -> StepOutput:
    """Fit the models and the ICC to the selected cohorts and write their files
    (:func:`hlstudy.products.model.write_study_models`)."""
    models = write_study_models(ctx.study().ratings, ctx.folder)
    if models.comparison is None:
        return StepOutput(models.written, notes=["scores outside 0-100: no bounded-scale (ordered beta) model"],
                          section=section(models.payload, structure=models.structure, results=models.results))
    return StepOutput(models.written, section=section(models.payload, models.comparison, list(models.notes),
                                                      models.structure, models.results))


STEP = Step("model", "crossed mixed model with Satterthwaite inference, by-rater slopes beside it, logit and "
                     "ordered beta models, ICC", run,
            cohort_inputs,
            title=TITLE, slot="analyses", side=True)
