"""Features against ratings as tables, JSON and figures (``hlstudy link`` and the report's
``link`` step)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.analyses.link import BOOTSTRAP_DRAWS, LinkResult, link_features
from hlstudy.figures.link import forest_figure, scatter_figure
from hlstudy.figures.style import save_figures
from hlstudy.kinematics.features import feature_label, feature_tables, generated_feature_table
from hlstudy.outputs import OutputFolder
from hlstudy.tables import Table, write_tables


def link_tables(result: LinkResult) -> list:
    """The per-feature table and the multi-feature table for ``figures/``."""
    t = result.table
    fmt = lambda v, spec: "" if pd.isna(v) else format(v, spec)  # noqa: E731
    display = pd.DataFrame({
        "Feature": [feature_label(name) for name in t.index],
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
    }).reset_index(drop=True)   # the features are the first column: no second one from the index
    notes = ("Each row: crossed model score ~ case + z(feature) + (1|rater) + (1|character), REML, "
             "Satterthwaite df; estimate = score points per SD of the feature across characters; "
             "p (BH) = Benjamini-Hochberg across features. Spearman rho of the feature with the "
             f"per-character mean score; CI from {result.draws} bootstrap draws resampling raters and "
             f"characters. {result.n_ratings} ratings, {result.n_characters} characters. Ordered beta: the "
             "same terms in the ordered beta model of the bounded slider; its average marginal effect of one SD "
             "in points with a delta-method 95% CI (a sensitivity analysis).",
             "In R, per feature: lmerTest::lmer(score ~ case + scale(feature) + (1 | rater) + (1 | character), "
             "data = ratings, REML = TRUE); p.adjust(p, \"BH\"); glmmTMB::glmmTMB(score / 100 ~ case + "
             "scale(feature) + (1 | rater) + (1 | character), family = glmmTMB::ordbeta(), data = ratings, start = "
             "list(psi = c(-1, 1))).")
    tables = [Table("link_features", "Trajectory features and human-likeness", t.reset_index(), display,
                    result.simulated, notes)]
    if len(result.multi):
        m = result.multi
        mdisplay = pd.DataFrame({
            "Feature": [feature_label(name) for name in m.index],
            "Estimate (points/SD)": m["estimate"].map("{:.2f}".format),
            "95% CI": [f"[{lo:.2f}, {hi:.2f}]" for lo, hi in zip(m["ci95_low"], m["ci95_high"], strict=True)],
            "p": m["p"].map("{:.3g}".format), "VIF": m["vif"].map("{:.2f}".format)}).reset_index(drop=True)
        tables.append(Table("link_multi_feature", "Multi-feature model of human-likeness", m.reset_index(),
                            mdisplay, result.simulated,
                            ("score ~ case + the strongest features (|r| < 0.8 between them) + (1|rater) + "
                             "(1|character); VIF from the character-level design.",)))
    return tables


def write_link_outputs(result: LinkResult, folder: OutputFolder, jobs: int = 1) -> tuple[list[Path], dict]:
    """Tables, ``link.json``, the forest plot and the scatter of the top three features (the
    two figures drawn in ``jobs`` worker processes); returns the files and the JSON payload."""
    written = write_tables(link_tables(result), folder)
    payload = result.to_dict()
    written.append(folder.write_json("link.json", payload))
    top = list(result.table.dropna(subset=["p"]).sort_values("p").index[:3])
    written += save_figures([("link_forest", forest_figure, (result.table, result.simulated)),
                             ("link_scatter", scatter_figure, (result.per_character, top, result.table,
                                                               result.simulated))], folder, jobs)
    return written, payload


def link_ratings(ratings: pd.DataFrame, generated: pd.DataFrame, demonstrations: pd.DataFrame, *,
                 draws: int = BOOTSTRAP_DRAWS, jobs: int = 1,
                 human: tuple[pd.DataFrame, pd.DataFrame] | None = None,
                 features: pd.DataFrame | None = None) -> LinkResult:
    """The generated trajectories' features (beside the human demonstrations', or ``human``
    when already computed; or ``features``, that table itself) linked to the ratings
    (:func:`hlstudy.analyses.link.link_features`)."""
    if features is None:
        human = human or feature_tables(demonstrations)
        features, _ = generated_feature_table(generated, human[0])
    return link_features(ratings, features, draws=draws, jobs=jobs)
