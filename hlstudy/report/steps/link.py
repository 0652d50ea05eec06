"""Step ``link``: which trajectory features explain the ratings (:func:`hlstudy.link_features`
on the generated trajectories' features), its tables, ``link.json``, the forest plot and the
scatter of the top features (``hlstudy link`` writes the same files)."""

from __future__ import annotations

import pandas as pd

from hlstudy.kinematics.features import feature_label
from hlstudy.parallel import default_jobs
from hlstudy.products.link import link_ratings, write_link_outputs
from hlstudy.report.context import Block, ReportContext, Step, StepOutput, all_inputs
from hlstudy.report.steps.features import generated_features, human_features

TITLE = "Trajectory features and human-likeness"


def section(payload: dict) -> list[Block]:
    """The report's link section, from :meth:`hlstudy.analyses.link.LinkResult.to_dict`."""
    ranked = sorted(((name, v) for name, v in payload["features"].items() if v["p"] is not None),
                    key=lambda item: item[1]["p"])
    def interval(bounds: list | None) -> str:
        return "" if not bounds or bounds[0] is None else f"[{bounds[0]:.2f}, {bounds[1]:.2f}]"

    rows = [{"Feature": feature_label(name), "points per SD": f"{v['estimate']:.2f}", "95% CI": interval(v["ci95"]),
             "p": f"{v['p']:.3g}", "p (BH)": f"{v['p_fdr']:.3g}", "Spearman rho": f"{v['spearman_rho']:.2f}",
             "rho 95% CI": interval(v.get("spearman_ci95"))} for name, v in ranked]
    return [("table", pd.DataFrame(rows)), ("image", ("link_forest.png", "forest plot of feature effects")),
            ("p", "In R, per feature: `lmerTest::lmer(score ~ case + scale(feature) + (1 | rater) + (1 | character), "
                  "data = ratings, REML = TRUE)`, then `p.adjust(p, \"BH\")` across features.")]


def run(ctx: ReportContext) -> StepOutput:
    """Link the generated trajectories' features to the selected cohorts' ratings."""
    result = link_ratings(ctx.study().ratings, ctx.generated(), ctx.demonstrations(), jobs=default_jobs(),
                          human=human_features(ctx), features=generated_features(ctx)[0])
    written, payload = write_link_outputs(result, ctx.folder, jobs=default_jobs())
    return StepOutput(written, section=section(payload))


STEP = Step("link", "features against ratings: crossed models, BH, Spearman, forest and scatter", run, all_inputs,
            title=TITLE, slot="analyses")
