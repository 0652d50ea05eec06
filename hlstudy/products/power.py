"""The power analysis as tables, JSON and a figure (``hlstudy power`` and the report's ``power``
step)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from hlstudy.analyses.power import DEFAULT_CASE_DIFFERENCE, DEFAULT_RATERS, Components, PowerResult, power_analysis
from hlstudy.errors import HlstudyError
from hlstudy.figures.scores import power_figure
from hlstudy.figures.style import save_figure
from hlstudy.kinematics.features import FEATURE_DICTIONARY, trajectory_features
from hlstudy.outputs import OutputFolder
from hlstudy.parallel import map_in_order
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


def _analysis(job: tuple[pd.DataFrame, dict]) -> PowerResult:
    ratings, options = job
    return power_analysis(ratings, n_raters=DEFAULT_RATERS, **options)


def write_planned_power(ratings: pd.DataFrame, generated: pd.DataFrame, folder: OutputFolder, *, jobs: int = 1,
                        progress: bool = False) -> tuple[list[Path], list[dict]]:
    """The report's two plans: a case difference of :data:`DEFAULT_CASE_DIFFERENCE` points and an
    effect of :data:`REPORT_FEATURE_EFFECT` points per SD of :data:`REPORT_FEATURE` (the two in
    parallel: each is seeded on its own), their tables, one figure of both and ``power.json``;
    returns the files and the results' dicts."""
    from hlstudy.figures.scores import power_figure  # matplotlib only where a figure is drawn
    from hlstudy.figures.style import save_figure

    covariate = feature_covariate(generated, REPORT_FEATURE)
    plans = [(ratings, {"effect": DEFAULT_CASE_DIFFERENCE}),
             (ratings, {"effect": REPORT_FEATURE_EFFECT, "kind": "feature", "covariate": covariate,
                        "feature": REPORT_FEATURE})]
    results = map_in_order(_analysis, plans, jobs, "power" if progress else None)
    written: list[Path] = []
    for result, name in zip(results, ("power_case", "power_feature"), strict=True):
        written += write_power(result, folder, name, figure=False)  # one figure below shows both
    simulated = any(r.simulated for r in results)
    written += save_figure(power_figure({r.label: r.table for r in results}, simulated), folder, "power")
    payloads = [r.to_dict() for r in results]
    written.append(folder.write_json("power.json", payloads))
    return written, payloads
