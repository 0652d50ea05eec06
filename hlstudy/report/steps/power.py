"""Step ``power``: simulation-based power of the next cohort for a case difference and for
a feature effect, from the crossed model fitted to the selected cohorts (``hlstudy power``
writes the same tables)."""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

from hlstudy.errors import HlstudyError
from hlstudy.figures.scores import power_figure
from hlstudy.figures.style import save_figure
from hlstudy.kinematics.features import FEATURE_DICTIONARY, trajectory_features
from hlstudy.models.power import DEFAULT_CASE_DIFFERENCE, DEFAULT_RATERS, Components, PowerResult, power_analysis
from hlstudy.outputs import OutputFolder
from hlstudy.parallel import default_jobs, map_in_order
from hlstudy.report.context import Block, ReportContext, Step, StepOutput, all_inputs
from hlstudy.tables import Table, write_tables

REPORT_FEATURE = "ldlj"
REPORT_FEATURE_EFFECT = 3.0


def power_tables(table: pd.DataFrame, components: Components, effect: float, kind: str, alpha: float,
                 seed: int, simulated: bool, name: str = "power") -> list:
    """The power table with the simulation's assumptions as notes."""
    unit = "points (uppercase - lowercase)" if kind == "case" else "points per SD of the feature"
    display = pd.DataFrame({
        "Raters": table["n_raters"].astype(str),
        "Ratings": table["n_ratings"].astype(str),
        "Power": table["power"].map("{:.3f}".format),
        "MC SE": table["mc_se"].map("{:.3f}".format),
        "95% CI (Wilson)": [f"[{lo:.2f}, {hi:.2f}]" for lo, hi in zip(table["ci95_low"], table["ci95_high"],
                                                                      strict=True)],
        "Median df": table["median_df"].map("{:.1f}".format),
    })
    note = (f"Effect {effect:g} {unit}; alpha {alpha:g}, Satterthwaite t test; {int(table['n_sims'].iloc[0])} "
            f"simulated cohorts per row (seed {seed}), all 52 characters rated by every rater. Drawn from the "
            f"fitted model: intercept {components.intercept:.2f}, case {components.case_effect:.2f}, SD rater "
            f"{components.sd_rater:.2f}, SD character {components.sd_character:.2f}, SD residual "
            f"{components.sd_residual:.2f}.")
    caption = f"Simulation-based power for a {'case difference' if kind == 'case' else 'feature effect'}"
    return [Table(name, caption, table, display, simulated, (note,))]


def feature_covariate(generated: pd.DataFrame, feature: str) -> pd.Series:
    """The values of ``feature`` across the generated trajectories (index: character id)."""
    if feature not in FEATURE_DICTIONARY:
        raise HlstudyError(f"unknown feature {feature!r}; see features_dictionary.csv")
    table = trajectory_features(generated)
    if feature not in table.columns:
        raise HlstudyError(f"unknown feature {feature!r}; see features_dictionary.csv")
    return table.set_index(table["char_id"].astype(str))[feature]


def write_power(result: PowerResult, folder: OutputFolder, name: str = "power", figure: bool = True) -> list[Path]:
    """Table (CSV, Markdown, LaTeX) and, unless ``figure=False``, the power-against-raters figure."""
    written = write_tables(power_tables(result.table, result.components, result.effect, result.kind, result.alpha,
                                        result.seed, result.simulated, name), folder)
    if figure:
        written += save_figure(power_figure({result.label: result.table}, result.simulated), folder, name)
    return written


TITLE = "Power of the next cohort"


def section(payloads: list[dict]) -> list[Block]:
    """The report's power section, from the results' ``as_json()``."""
    rows = [{"effect": f"{p['kind']} {p['effect']:g}" + (f" ({p['feature']})" if p["feature"] else ""),
             "raters": r["n_raters"], "power": f"{r['power']:.3f}", "MC SE": f"{r['mc_se']:.3f}"}
            for p in payloads for r in p["rows"]]
    return [("table", pd.DataFrame(rows)), ("image", ("power.png", "power against raters"))]


def _analysis(job: tuple[pd.DataFrame, dict]) -> PowerResult:
    ratings, options = job
    return power_analysis(ratings, n_raters=DEFAULT_RATERS, **options)


def run(ctx: ReportContext) -> StepOutput:
    """Plan a case difference and an ldlj effect (the two in parallel: each is seeded on its
    own); one figure shows both."""
    ratings = ctx.study().ratings
    covariate = feature_covariate(ctx.generated(), REPORT_FEATURE)
    jobs = [(ratings, {"effect": DEFAULT_CASE_DIFFERENCE}),
            (ratings, {"effect": REPORT_FEATURE_EFFECT, "kind": "feature", "covariate": covariate,
                       "feature": REPORT_FEATURE})]
    results = map_in_order(_analysis, jobs, default_jobs(), "power" if sys.stderr.isatty() else None)
    written: list[Path] = []
    for result, name in zip(results, ("power_case", "power_feature"), strict=True):
        written += write_power(result, ctx.folder, name, figure=False)  # one figure below shows both
    simulated = any(r.simulated for r in results)
    written += save_figure(power_figure({r.label: r.table for r in results}, simulated), ctx.folder, "power")
    payloads = [r.as_json() for r in results]
    written.append(ctx.folder.write_json("power.json", payloads))
    return StepOutput(written, section=section(payloads))


STEP = Step("power", "simulation-based power of the next cohort (case difference, feature effect)", run, all_inputs,
            title=TITLE, slot="analyses")
