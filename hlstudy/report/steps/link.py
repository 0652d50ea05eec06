"""Step ``link``: which trajectory features explain the ratings (:func:`hlstudy.link_features`
on the generated trajectories' features), its tables, ``link.json``, the forest plot and the
scatter of the top features (``hlstudy link`` writes the same files)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.figures.link import forest_figure, scatter_figure
from hlstudy.figures.style import save_figure
from hlstudy.kinematics.features import generated_feature_table
from hlstudy.link import LinkResult, link_features
from hlstudy.outputs import OutputFolder
from hlstudy.parallel import default_jobs
from hlstudy.report.context import Block, ReportContext, Step, StepOutput, all_inputs
from hlstudy.report.steps.features import human_features
from hlstudy.tables import Table, write_tables


def link_json(result: LinkResult) -> dict:
    """The ``hlstudy link --json`` object."""
    def number(value) -> float | None:
        return float(value) if value is not None and np.isfinite(value) else None

    features = {}
    for name, row in result.table.iterrows():
        features[name] = {
            "estimate": number(row.get("estimate")),
            "ci95": [number(row.get("ci95_low")), number(row.get("ci95_high"))],
            "p": number(row.get("p")),
            "p_fdr": number(row.get("p_fdr")),
            "spearman_rho": number(row.get("spearman_rho")),
            "spearman_ci95": [number(row.get("spearman_ci95_low")), number(row.get("spearman_ci95_high"))],
            "p_z": number(row.get("p_z")),
            "estimate_logit": number(row.get("estimate_logit")),
            "estimate_ordbeta": number(row.get("estimate_ordbeta")),
            "ordbeta_ci95": [number(row.get("ci95_low_ordbeta")), number(row.get("ci95_high_ordbeta"))],
            "n_characters": int(row["n_characters"]),
        }
    multi = {name: {"estimate": float(r.estimate), "ci95": [float(r.ci95_low), float(r.ci95_high)],
                    "p": float(r.p), "vif": float(r.vif)} for name, r in result.multi.iterrows()}
    return {"features": features, "multi_feature_model": multi, "n_characters": result.n_characters,
            "n_ratings": result.n_ratings, "cohorts": list(result.cohorts), "simulated": result.simulated}


def link_tables(result: LinkResult) -> list:
    """The per-feature table and the multi-feature table for ``figures/``."""
    t = result.table
    fmt = lambda v, spec: "" if pd.isna(v) else format(v, spec)  # noqa: E731
    display = pd.DataFrame({
        "Feature": t.index,
        "n chars": t["n_characters"].astype(int).astype(str),
        "Estimate (points/SD)": [fmt(v, ".2f") for v in t.get("estimate", pd.Series(np.nan, index=t.index))],
        "95% CI": [f"[{lo:.2f}, {hi:.2f}]" if pd.notna(lo) else "" for lo, hi in
                   zip(t.get("ci95_low", np.nan), t.get("ci95_high", np.nan), strict=False)],
        "p": [fmt(v, ".3g") for v in t.get("p", pd.Series(np.nan, index=t.index))],
        "p (BH)": [fmt(v, ".3g") for v in t["p_fdr"]],
        "Spearman rho": [fmt(v, ".2f") for v in t.get("spearman_rho", pd.Series(np.nan, index=t.index))],
        "rho 95% CI": [f"[{lo:.2f}, {hi:.2f}]" if pd.notna(lo) else "" for lo, hi in
                       zip(t.get("spearman_ci95_low", np.nan), t.get("spearman_ci95_high", np.nan), strict=False)],
        "Ordered beta (points/SD)": [f"{v:.2f} [{lo:.2f}, {hi:.2f}]" if pd.notna(v) else "" for v, lo, hi in
                                     zip(t.get("estimate_ordbeta", np.nan), t.get("ci95_low_ordbeta", np.nan),
                                         t.get("ci95_high_ordbeta", np.nan), strict=False)],
    })
    notes = ("Each row: crossed model score ~ case + z(feature) + (1|rater) + (1|character), REML, "
             "Satterthwaite df; estimate = score points per SD of the feature across characters; "
             "p (BH) = Benjamini-Hochberg across features. Spearman rho of the feature with the "
             f"per-character mean score; CI from {result.draws} bootstrap draws resampling raters and "
             f"characters. {result.n_ratings} ratings, {result.n_characters} characters. Ordered beta: the "
             "same terms in the ordered beta model of the bounded slider; its average marginal effect of one SD "
             "in points with a delta-method 95% CI (a sensitivity analysis).",)
    tables = [Table("link_features", "Trajectory features and human-likeness", t.reset_index(), display,
                    result.simulated, notes)]
    if len(result.multi):
        m = result.multi
        mdisplay = pd.DataFrame({
            "Feature": m.index, "Estimate (points/SD)": m["estimate"].map("{:.2f}".format),
            "95% CI": [f"[{lo:.2f}, {hi:.2f}]" for lo, hi in zip(m["ci95_low"], m["ci95_high"], strict=True)],
            "p": m["p"].map("{:.3g}".format), "VIF": m["vif"].map("{:.2f}".format)})
        tables.append(Table("link_multi_feature", "Multi-feature model of human-likeness", m.reset_index(),
                            mdisplay, result.simulated,
                            ("score ~ case + the strongest features (|r| < 0.8 between them) + (1|rater) + "
                             "(1|character); VIF from the character-level design.",)))
    return tables


def write_link_outputs(result: LinkResult, folder: OutputFolder) -> tuple[list[Path], dict]:
    """Tables, ``link.json``, the forest plot and the scatter of the top three features;
    returns the files and the JSON payload."""
    written = write_tables(link_tables(result), folder)
    payload = link_json(result)
    written.append(folder.write_json("link.json", payload))
    written += save_figure(forest_figure(result.table, result.simulated), folder, "link_forest")
    top = list(result.table.dropna(subset=["p"]).sort_values("p").index[:3])
    written += save_figure(scatter_figure(result.per_character, top, result.table, result.simulated), folder,
                           "link_scatter")
    return written, payload


TITLE = "Trajectory features and human-likeness"


def section(payload: dict) -> list[Block]:
    """The report's link section, from :func:`link_json`."""
    ranked = sorted(((name, v) for name, v in payload["features"].items() if v["p"] is not None),
                    key=lambda item: item[1]["p"])
    rows = [{"feature": name, "points per SD": f"{v['estimate']:.2f}",
             "95% CI": f"[{v['ci95'][0]:.2f}, {v['ci95'][1]:.2f}]", "p": f"{v['p']:.3g}",
             "p (BH)": f"{v['p_fdr']:.3g}", "Spearman rho": f"{v['spearman_rho']:.2f}"} for name, v in ranked]
    return [("table", pd.DataFrame(rows)), ("image", ("link_forest.png", "forest plot of feature effects"))]


def run(ctx: ReportContext) -> StepOutput:
    """Link the generated trajectories' features to the selected cohorts' ratings."""
    ratings = ctx.study().ratings
    features, _ = generated_feature_table(ctx.generated(), human_features(ctx)[0])
    written, payload = write_link_outputs(link_features(ratings, features, jobs=default_jobs()), ctx.folder)
    return StepOutput(written, section=section(payload))


STEP = Step("link", "features against ratings: crossed models, BH, Spearman, forest and scatter", run, all_inputs,
            title=TITLE, slot="analyses")
