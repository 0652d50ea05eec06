"""Step ``model``: the study's rating models (:mod:`hlstudy.products.model` fits them and
writes their files; ``hlstudy model`` writes the same tables) and their section of the report."""

from __future__ import annotations

import pandas as pd

from hlstudy.products.model import interval, write_study_models
from hlstudy.report.context import Block, ReportContext, Step, StepOutput, cohort_inputs

TITLE = "Crossed mixed model"


def section(payload: dict, comparison: pd.DataFrame | None = None, notes: list[str] | None = None) -> list[Block]:
    """The report's model section, from :func:`model_json` (and the three-model comparison)."""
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
    return blocks


def run(ctx: ReportContext) -> StepOutput:
    """Fit the models and the ICC to the selected cohorts and write their files
    (:func:`hlstudy.products.model.write_study_models`)."""
    models = write_study_models(ctx.study().ratings, ctx.folder)
    if models.comparison is None:
        return StepOutput(models.written, notes=["scores outside 0-100: no bounded-scale (ordered beta) model"],
                          section=section(models.payload))
    return StepOutput(models.written, section=section(models.payload, models.comparison, list(models.notes)))


STEP = Step("model", "crossed mixed model with Satterthwaite inference, logit and ordered beta models, ICC", run,
            cohort_inputs,
            title=TITLE, slot="analyses")
