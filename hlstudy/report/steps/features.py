"""Step ``features``: kinematic and force features of the generated and human trajectories,
their column dictionary and the power-law fit beside a noise baseline (``hlstudy
features`` writes the same files)."""

from __future__ import annotations

import pandas as pd

from hlstudy.kinematics.features import feature_tables, generated_feature_table
from hlstudy.products.features import write_feature_tables
from hlstudy.report.context import Block, ReportContext, Step, StepOutput, dataset_inputs

TITLE = "Two-thirds power law against a noise baseline"


def section(baseline: dict) -> list[Block]:
    """The report's power-law section, from :func:`hlstudy.kinematics.features.powerlaw_summary`."""
    rows = [{"trajectories": f"{kind} ({v['n_fitted']} of {v['n_trajectories']} fitted)",
             "median beta": f"{v['beta_median']:.3f}", "median R^2": f"{v['r2_median']:.2f}"}
            for kind, v in baseline["data"].items()]
    rows += [{"trajectories": f"noise baseline: {v['kind'].replace('_', ' ')} ({v['n_fitted']}, seed {v['seed']})",
              "median beta": f"{v['beta_median']:.3f}", "median R^2": f"{v['r2_median']:.2f}"}
             for v in baseline["noise"]]
    return [("p", "Smoothed noise obeys a power law too (Maoz et al. 2005): the data's exponent means "
                  "something only beside the same fit on noise trajectories (same filter, same exclusions)."),
            ("table", pd.DataFrame(rows))]


def human_features(ctx: ReportContext) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The human demonstrations' features (per trajectory, per stroke), computed once per run."""
    return ctx.once("human_features", lambda: feature_tables(ctx.demonstrations()))


def generated_features(ctx: ReportContext) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The generated trajectories' features beside the human ones (per trajectory, per
    stroke), computed once per run: the features and the link steps both need them."""
    return ctx.once("generated_features", lambda: generated_feature_table(ctx.generated(), human_features(ctx)[0]))


def run(ctx: ReportContext) -> StepOutput:
    """Compute and write the feature tables of both trajectory sets (what
    :func:`hlstudy.products.features.compute_features` gives, from the run's shared tables)."""
    tables = {"generated": generated_features(ctx), "human": human_features(ctx)}
    written, baseline = write_feature_tables(tables, ctx.folder)
    return StepOutput(written, section=section(baseline))


STEP = Step("features", "kinematic and force features of generated and human trajectories", run, dataset_inputs,
            title=TITLE, slot="analyses")
