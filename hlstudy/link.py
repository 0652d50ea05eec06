"""Which trajectory features explain the human-likeness ratings?

The raters scored the 52 generated trajectories, so each character's features are those of
its generated trajectory (:mod:`hlstudy.kinematics.features`, including the distance to
the human demonstrations of the same character).  For each feature:

* the crossed mixed model ``score ~ case + z(feature) + (1|rater) + (1|character)``
  (REML, :func:`hlstudy.models.fit_rating_model`): the estimate is the change in score
  points per standard deviation of the feature across characters, with its Satterthwaite
  95 % CI and p, the z-test p beside it, and Benjamini-Hochberg adjusted p across features;
  the same model on the logit scale is reported too (``estimate_logit``);
* the Spearman correlation of the feature with the per-character mean score, with a
  percentile bootstrap CI that resamples raters and characters (both with replacement,
  the same draws for every feature).

Features that are NaN for some characters (the power law on round letters) are analysed
on the characters that have them (``n_characters`` says how many).  A multi-feature model
takes the strongest few features that are not near-duplicates (|r| < 0.8 with those
already taken) and shows their variance inflation factors.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import rankdata

from hlstudy.kinematics.features import MOVEMENT_FEATURES
from hlstudy.models import attach_covariates, fit_rating_model

LINK_FEATURES = (*MOVEMENT_FEATURES, "humanlike_distance")
BOOTSTRAP_DRAWS = 2000
BOOTSTRAP_SEED = 20261214
MULTI_FEATURES = 3
MAX_ABS_CORRELATION = 0.8


@dataclass(frozen=True)
class LinkResult:
    """Per-feature effects (``table``), the multi-feature model and its VIFs."""

    table: pd.DataFrame
    multi: pd.DataFrame
    n_characters: int
    n_ratings: int
    simulated: bool
    cohorts: tuple[str, ...]


def standardise(values: pd.Series) -> pd.Series:
    """z-score across characters (mean 0, SD 1 with ddof 1), NaN kept.

    >>> standardise(pd.Series([1.0, 2.0, 3.0])).tolist()
    [-1.0, 0.0, 1.0]
    """
    return (values - values.mean()) / values.std(ddof=1)


def _rank_rows(a: np.ndarray) -> np.ndarray:
    return rankdata(a, axis=1)


def _spearman_rows(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Spearman rho of each row pair (ties averaged)."""
    rx, ry = _rank_rows(x), _rank_rows(y)
    rx = rx - rx.mean(axis=1, keepdims=True)
    ry = ry - ry.mean(axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return (rx * ry).sum(axis=1) / np.sqrt((rx ** 2).sum(axis=1) * (ry ** 2).sum(axis=1))


def bootstrap_spearman(scores: pd.DataFrame, feature: pd.Series, draws: int = BOOTSTRAP_DRAWS,
                       seed: int = BOOTSTRAP_SEED) -> tuple[float, tuple[float, float]]:
    """Spearman rho of ``feature`` with the per-character mean score and its 95 % bootstrap CI.

    ``scores`` is a raters x characters matrix (NaN where a rater did not rate); raters and
    characters are resampled with replacement, independently, in every draw.

    >>> m = pd.DataFrame(np.arange(12.0).reshape(3, 4), columns=list("abcd"))
    >>> bootstrap_spearman(m, pd.Series([1.0, 2, 3, 4], index=list("abcd")), draws=50)[0]
    1.0
    """
    feature = feature.reindex(scores.columns).astype(float)
    usable = feature.notna().to_numpy()
    matrix = scores.to_numpy(float)[:, usable]
    values = feature.to_numpy()[usable]
    means = np.nanmean(matrix, axis=0)
    rho = float(_spearman_rows(values[None, :], means[None, :])[0])
    rng = np.random.default_rng(seed)
    n_raters, n_chars = matrix.shape
    rater_draw = rng.integers(0, n_raters, size=(draws, n_raters))
    char_draw = rng.integers(0, n_chars, size=(draws, n_chars))
    boot_means = np.empty((draws, n_chars))
    for b in range(draws):
        boot_means[b] = np.nanmean(matrix[rater_draw[b]][:, char_draw[b]], axis=0)
    rhos = _spearman_rows(values[char_draw], boot_means)
    rhos = rhos[np.isfinite(rhos)]
    low, high = np.percentile(rhos, [2.5, 97.5])
    return rho, (float(low), float(high))


def _vif(design: pd.DataFrame) -> pd.Series:
    from statsmodels.stats.outliers_influence import variance_inflation_factor

    x = np.column_stack([np.ones(len(design)), design.to_numpy(float)])
    return pd.Series([variance_inflation_factor(x, i + 1) for i in range(design.shape[1])], index=design.columns)


def link_features(ratings: pd.DataFrame, features: pd.DataFrame, names: tuple[str, ...] = LINK_FEATURES,
                  simulated: bool = False, cohorts: tuple[str, ...] = (), draws: int = BOOTSTRAP_DRAWS,
                  seed: int = BOOTSTRAP_SEED, n_multi: int = MULTI_FEATURES) -> LinkResult:
    """Test each feature's link with the ratings (see the module docstring).

    ``features`` has one row per character: a ``char_id`` column and the feature columns.

    >>> result = link_features(study.ratings, generated_features)  # doctest: +SKIP
    >>> result.table.loc["ldlj", ["estimate", "p", "p_fdr", "spearman_rho"]]  # doctest: +SKIP
    """
    from statsmodels.stats.multitest import multipletests

    per_char = features.assign(char_id=features["char_id"].astype(str)).set_index("char_id")
    names = tuple(n for n in names if n in per_char.columns)
    rater_col = "rater_key" if "rater_key" in ratings.columns else "rater"
    matrix = ratings.assign(char_id=ratings["char_id"].astype(str)).pivot_table(
        index=rater_col, columns="char_id", values="score", aggfunc="mean")
    rows = []
    for name in names:
        values = per_char[name].astype(float)
        usable = values.notna() & values.index.isin(matrix.columns)
        row = {"feature": name, "n_characters": int(usable.sum())}
        if usable.sum() < 5 or values[usable].std(ddof=1) == 0:
            rows.append({**row, "reason": "fewer than 5 characters or no variation"})
            continue
        z = standardise(values[usable]).rename("feature_z").rename_axis("char_id").reset_index()
        subset = ratings[ratings["char_id"].astype(str).isin(z["char_id"])]
        model = fit_rating_model(attach_covariates(subset, z, source=name), ["case", "feature_z"], simulated=simulated)
        fixed, logit = model.fixed.loc["feature_z"], model.logit_fixed.loc["feature_z"]
        rho, (rho_low, rho_high) = bootstrap_spearman(matrix[list(z["char_id"])], values[usable], draws, seed)
        rows.append({**row, "estimate": fixed["estimate"], "se": fixed["se"], "df": fixed["df"],
                     "ci95_low": fixed["ci95_low"], "ci95_high": fixed["ci95_high"], "p": fixed["p"],
                     "p_z": fixed["p_z"], "estimate_logit": logit["estimate"], "ci95_low_logit": logit["ci95_low"],
                     "ci95_high_logit": logit["ci95_high"], "p_logit": logit["p"], "spearman_rho": rho,
                     "spearman_ci95_low": rho_low, "spearman_ci95_high": rho_high, "singular": model.fit.singular,
                     "reason": ""})
    table = pd.DataFrame(rows).set_index("feature")
    tested = table["p"].notna() if "p" in table else pd.Series(False, index=table.index)
    table["p_fdr"] = np.nan
    if tested.any():
        table.loc[tested, "p_fdr"] = multipletests(table.loc[tested, "p"], method="fdr_bh")[1]
    multi = _multi_feature_model(ratings, per_char, table, simulated, n_multi)
    return LinkResult(table, multi, int(matrix.shape[1]), int(len(ratings)), simulated, tuple(cohorts))


def _multi_feature_model(ratings: pd.DataFrame, per_char: pd.DataFrame, table: pd.DataFrame,
                         simulated: bool, n_multi: int) -> pd.DataFrame:
    complete = [f for f in table.index if "p" in table and np.isfinite(table.loc[f, "p"])
                and per_char[f].notna().all()]
    chosen: list[str] = []
    for name in sorted(complete, key=lambda f: table.loc[f, "p"]):
        if len(chosen) == n_multi:
            break
        if all(abs(per_char[name].corr(per_char[c])) < MAX_ABS_CORRELATION for c in chosen):
            chosen.append(name)
    if not chosen:
        return pd.DataFrame()
    z = pd.DataFrame({f"z_{f}": standardise(per_char[f].astype(float)) for f in chosen}).rename_axis("char_id")
    model = fit_rating_model(attach_covariates(ratings, z.reset_index(), source="features"),
                             ["case", *z.columns], simulated=simulated)
    fixed = model.fixed.loc[list(z.columns), ["estimate", "se", "df", "ci95_low", "ci95_high", "p", "p_z"]].copy()
    case = pd.Series(per_char.index.str.endswith("_Uppercase").astype(float), index=per_char.index, name="case")
    fixed["vif"] = _vif(pd.concat([case, z], axis=1)).loc[list(z.columns)].to_numpy()
    fixed.index = chosen
    return fixed.rename_axis("feature")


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
            "n_characters": int(row["n_characters"]),
        }
    multi = {name: {"estimate": float(r.estimate), "ci95": [float(r.ci95_low), float(r.ci95_high)],
                    "p": float(r.p), "vif": float(r.vif)} for name, r in result.multi.iterrows()}
    return {"features": features, "multi_feature_model": multi, "n_characters": result.n_characters,
            "n_ratings": result.n_ratings, "cohorts": list(result.cohorts), "simulated": result.simulated}


def link_tables(result: LinkResult) -> list:
    """The per-feature table and the multi-feature table for ``figures/``."""
    from hlstudy.tables import Table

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
    })
    notes = ("Each row: crossed model score ~ case + z(feature) + (1|rater) + (1|character), REML, "
             "Satterthwaite df; estimate = score points per SD of the feature across characters; "
             "p (BH) = Benjamini-Hochberg across features. Spearman rho of the feature with the "
             f"per-character mean score; CI from {BOOTSTRAP_DRAWS} bootstrap draws resampling raters and "
             f"characters. {result.n_ratings} ratings, {result.n_characters} characters.",)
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


def link_study(paths, cohorts: list[str] | None = None, allow_mixed: bool = False,
               generated_dir: str | Path | None = None, draws: int = BOOTSTRAP_DRAWS,
               seed: int = BOOTSTRAP_SEED) -> tuple[LinkResult, pd.DataFrame]:
    """Load the cohorts and the trajectories, compute the features and link them.

    Returns the result and the per-character frame (features and ``mean_score``) the
    figures draw.

    >>> result, per_char = link_study(ProjectPaths.at("."))  # doctest: +SKIP
    """
    from hlstudy.cohorts import load_study
    from hlstudy.data import load_demonstrations, load_generated
    from hlstudy.kinematics.features import feature_tables, generated_feature_table

    study = load_study(paths, cohorts, allow_mixed=allow_mixed)
    trajectories = load_generated(Path(generated_dir or paths.generated))  # a bad folder fails before any work
    human, _ = feature_tables(load_demonstrations(paths.human))
    generated, _ = generated_feature_table(trajectories, human)
    result = link_features(study.ratings, generated, simulated=study.simulated, cohorts=study.cohorts,
                           draws=draws, seed=seed)
    means = study.ratings.assign(char_id=study.ratings["char_id"].astype(str)).groupby("char_id")["score"].mean()
    per_char = generated.assign(char_id=generated["char_id"].astype(str)).set_index("char_id")
    per_char["mean_score"] = means.reindex(per_char.index)
    return result, per_char


def write_link_outputs(result: LinkResult, per_character: pd.DataFrame, out: str | Path) -> list[Path]:
    """Tables, ``link.json``, the forest plot and the scatter of the top features into ``out``."""
    from hlstudy.figures.link import forest_figure, scatter_figure
    from hlstudy.figures.style import save_figure
    from hlstudy.outputs import OutputFolder
    from hlstudy.tables import write_tables

    folder = OutputFolder.of(out)
    written = write_tables(link_tables(result), folder)
    written.append(folder.write_json("link.json", link_json(result)))
    written += save_figure(forest_figure(result.table, result.simulated), folder, "link_forest")
    top = list(result.table.dropna(subset=["p"]).sort_values("p").index[:3])
    written += save_figure(scatter_figure(per_character, top, result.table, result.simulated), folder,
                           "link_scatter")
    return written
