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

import warnings
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.stats import rankdata

from hlstudy.analyses.rating_model import fit_rating_model
from hlstudy.cohorts.study import model_data
from hlstudy.data.covariates import attach_covariates
from hlstudy.kinematics.features import MOVEMENT_FEATURES
from hlstudy.models.design import ModelError
from hlstudy.models.ordbeta import ordbeta as fit_ordbeta
from hlstudy.parallel import map_in_order
from hlstudy.provenance import Provenance, provenance_of
from hlstudy.results import Result

LINK_FEATURES = (*MOVEMENT_FEATURES, "humanlike_distance")
BOOTSTRAP_DRAWS = 2000
BOOTSTRAP_SEED = 20261214
MULTI_FEATURES = 3
MAX_ABS_CORRELATION = 0.8
_NO_LOGIT = pd.Series({"estimate": np.nan, "ci_low": np.nan, "ci_high": np.nan, "p": np.nan})


@dataclass(frozen=True, repr=False)
class LinkResult(Result):
    """What :func:`link_features` found.

    Attributes
    ----------
    table : DataFrame
        One row per feature (index ``feature``): ``n_characters``; the crossed model's
        ``estimate`` (score points per SD of the feature), ``se``, ``df``, ``ci95_low``,
        ``ci95_high``, ``p``, ``p_z`` and ``p_fdr`` (Benjamini-Hochberg across features);
        the logit model's ``estimate_logit``, ``ci95_low_logit``, ``ci95_high_logit``,
        ``p_logit``; ``spearman_rho`` and its bootstrap ``spearman_ci95_low`` /
        ``spearman_ci95_high``; ``singular``; ``reason`` (why a feature was not tested).
    multi : DataFrame
        The multi-feature model: estimate, se, df, ci95_low, ci95_high, p, p_z, vif.
    per_character : DataFrame
        Index ``char_id``: the features and ``mean_score`` (what the scatter plots draw).
    n_characters, n_ratings : int
        Characters rated and ratings used.
    provenance : Provenance
        The ratings' (SIMULATED stays marked).
    """

    table: pd.DataFrame
    multi: pd.DataFrame
    per_character: pd.DataFrame
    n_characters: int
    n_ratings: int
    draws: int = BOOTSTRAP_DRAWS
    provenance: Provenance = Provenance()

    @property
    def simulated(self) -> bool:
        """True if the ratings are simulated."""
        return self.provenance.simulated

    @property
    def cohorts(self) -> tuple[str, ...]:
        """The cohorts whose ratings were linked."""
        return self.provenance.cohorts

    def to_dict(self) -> dict:
        """The ``hlstudy link --json`` object (None for a value that is not finite)."""
        def number(value) -> float | None:
            return float(value) if value is not None and np.isfinite(value) else None

        features = {}
        for name, row in self.table.iterrows():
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
                        "p": float(r.p), "vif": float(r.vif)} for name, r in self.multi.iterrows()}
        return {"features": features, "multi_feature_model": multi, "n_characters": self.n_characters,
                "n_ratings": self.n_ratings, "cohorts": list(self.cohorts), "simulated": self.simulated}

    def summary(self) -> str:
        """Each feature's effect (points per SD) with its CI, p and BH-adjusted p, as text."""
        mark = "SIMULATED DATA. " if self.simulated else ""
        columns = [c for c in ("estimate", "ci95_low", "ci95_high", "p", "p_fdr", "spearman_rho") if c in self.table]
        return (f"{mark}Features and human-likeness ({self.n_characters} characters, {self.n_ratings} ratings):\n"
                + self.table[columns].to_string(float_format=lambda v: f"{v:.3g}"))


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
    # Draws in blocks of about 2 million cells: the drawn raters' mean of every character, then
    # the drawn characters' columns of it (the mean of a column does not depend on which other
    # columns are drawn; each is summed over the drawn raters in their order: the same bits as
    # one draw at a time).
    block = max(1, 2_000_000 // max(1, n_raters * n_chars))
    for start in range(0, draws, block):
        drawn = matrix[rater_draw[start:start + block]]  # (block, raters, characters)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a character nobody rated in a draw: NaN
            means = np.nanmean(drawn, axis=1)
        boot_means[start:start + block] = np.take_along_axis(means, char_draw[start:start + block], axis=1)
    rhos = _spearman_rows(values[char_draw], boot_means)
    rhos = rhos[np.isfinite(rhos)]
    low, high = np.percentile(rhos, [2.5, 97.5])
    return rho, (float(low), float(high))


def _vif(design: pd.DataFrame) -> pd.Series:
    from statsmodels.stats.outliers_influence import variance_inflation_factor

    x = np.column_stack([np.ones(len(design)), design.to_numpy(float)])
    return pd.Series([variance_inflation_factor(x, i + 1) for i in range(design.shape[1])], index=design.columns)


def link_features(ratings: pd.DataFrame, features: pd.DataFrame, *, score: str = "score",
                  rater: str = "rater_key", character: str = "char_id", names: tuple[str, ...] = LINK_FEATURES,
                  draws: int = BOOTSTRAP_DRAWS, seed: int = BOOTSTRAP_SEED, n_multi: int = MULTI_FEATURES,
                  ordbeta: bool = True, jobs: int = 1) -> LinkResult:
    """Test each trajectory feature's link with the human-likeness ratings.

    Parameters
    ----------
    ratings : DataFrame
        One row per rating: the ``score``, ``rater`` and ``character`` columns and ``case``.
    features : DataFrame
        One row per character: a ``char_id`` column (any registry spelling is not enough:
        the registry ids) and the feature columns (e.g. :func:`trajectory_features` of the
        generated trajectories).
    score, rater, character : str
        The ratings' columns.
    names : tuple of str
        Features to test (those missing from ``features`` are skipped).
    draws, seed : int
        Bootstrap draws and seed of the Spearman intervals.
    n_multi : int
        Features in the multi-feature model.
    ordbeta : bool
        Also fit each feature's model as an ordered beta model of the bounded slider and
        report its per-SD average marginal effect in points (``estimate_ordbeta``,
        ``ci95_low_ordbeta``, ``ci95_high_ordbeta``, ``p_ordbeta``): a sensitivity column.
    jobs : int
        Worker processes for the features (the same results with any number).

    Returns
    -------
    LinkResult
        ``.table`` (one row per feature), ``.multi``, ``.per_character``.

    Notes
    -----
    See the module docstring: one crossed model ``score ~ case + z(feature) + (1|rater) +
    (1|character)`` per feature, Benjamini-Hochberg across features, and a Spearman
    correlation with the per-character mean score whose bootstrap resamples raters and
    characters.

    References
    ----------
    Benjamini & Hochberg (1995), J R Stat Soc B 57(1).

    Examples
    --------
    >>> import hlstudy as hl
    >>> features = hl.trajectory_features(hl.load_generated())
    >>> result = hl.link_features(hl.load_ratings(), features, names=("ldlj", "duration_s"), draws=200)
    >>> result.table[["n_characters", "estimate"]].round(2).values.tolist()
    [[52.0, -2.35], [52.0, 0.03]]
    """
    from statsmodels.stats.multitest import multipletests

    per_char = features.assign(char_id=features["char_id"].astype(str)).set_index("char_id")
    names = tuple(n for n in names if n in per_char.columns)
    for column in (score, rater, character):
        if column not in ratings.columns:
            raise ModelError(f"no column {column!r} in the ratings (columns: {list(ratings.columns)})")
    ratings = ratings.assign(char_id=ratings[character].astype(str)) if character != "char_id" else ratings
    matrix = ratings.assign(char_id=ratings["char_id"].astype(str)).pivot_table(
        index=rater, columns="char_id", values=score, aggfunc="mean")
    columns = {"rater": rater, "character": "char_id", "score": score}
    tasks = [(name, per_char[name].astype(float), ratings, matrix, columns, draws, seed, ordbeta) for name in names]
    rows = map_in_order(_feature_row, tasks, jobs)
    table = pd.DataFrame(rows).set_index("feature")
    tested = table["p"].notna() if "p" in table else pd.Series(False, index=table.index)
    table["p_fdr"] = np.nan
    if tested.any():
        table.loc[tested, "p_fdr"] = multipletests(table.loc[tested, "p"], method="fdr_bh")[1]
    multi = _multi_feature_model(ratings, per_char, table, n_multi, columns)
    means = ratings.groupby(ratings["char_id"].astype(str))[score].mean()
    per_character = per_char.copy()
    per_character["mean_score"] = means.reindex(per_character.index)
    return LinkResult(table, multi, per_character, int(matrix.shape[1]), int(len(ratings)), draws,
                      provenance_of(ratings))


def _feature_row(task: tuple) -> dict:
    """One feature's row of the link table (a task of its own: each is seeded alike)."""
    name, values, ratings, matrix, columns, draws, seed, ordbeta = task
    usable = values.notna() & values.index.isin(matrix.columns)
    row = {"feature": name, "n_characters": int(usable.sum())}
    if usable.sum() < 5 or values[usable].std(ddof=1) == 0:
        return {**row, "reason": "fewer than 5 characters or no variation"}
    z = standardise(values[usable]).rename("feature_z").rename_axis("char_id").reset_index()
    subset = ratings[ratings["char_id"].astype(str).isin(z["char_id"])]
    data = attach_covariates(subset, z, source=name)
    model = fit_rating_model(data, ["case", "feature_z"], **columns)
    fixed = model.fixed.loc["feature_z"]
    logit = model.logit_fixed.loc["feature_z"] if model.logit_model is not None else _NO_LOGIT
    rho, (rho_low, rho_high) = bootstrap_spearman(matrix[list(z["char_id"])], values[usable], draws, seed)
    bounded = _ordbeta_effect(data, model.formula, columns) if ordbeta else _NO_ORDBETA
    return {**row, "estimate": fixed["estimate"], "se": fixed["se"], "df": fixed["df"],
            "ci95_low": fixed["ci_low"], "ci95_high": fixed["ci_high"], "p": fixed["p"],
            "p_z": fixed["p_z"], "estimate_logit": logit["estimate"], "ci95_low_logit": logit["ci_low"],
            "ci95_high_logit": logit["ci_high"], "p_logit": logit["p"], "spearman_rho": rho,
            "spearman_ci95_low": rho_low, "spearman_ci95_high": rho_high, "singular": model.singular,
            "reason": "", **bounded}


_NO_ORDBETA = {"estimate_ordbeta": np.nan, "ci95_low_ordbeta": np.nan, "ci95_high_ordbeta": np.nan,
               "p_ordbeta": np.nan}


def _ordbeta_effect(data: pd.DataFrame, formula: str, columns: dict[str, str]) -> dict[str, float]:
    """The feature's per-SD average marginal effect in points under the ordered beta model of the
    Gaussian model's formula (a sensitivity analysis: the slider is bounded and may pile at its
    ends)."""
    scores = data[columns["score"]]
    if scores.min() < 0 or scores.max() > 100:
        return _NO_ORDBETA
    model = fit_ordbeta(formula, model_data(data, **columns))
    ame = model.ame.loc["feature_z"]
    return {"estimate_ordbeta": ame["estimate"], "ci95_low_ordbeta": ame["ci_low"],
            "ci95_high_ordbeta": ame["ci_high"], "p_ordbeta": model.fixed.loc["feature_z", "p"]}


def _multi_feature_model(ratings: pd.DataFrame, per_char: pd.DataFrame, table: pd.DataFrame, n_multi: int,
                         columns: dict[str, str]) -> pd.DataFrame:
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
                             ["case", *z.columns], **columns)
    fixed = model.fixed.loc[list(z.columns), ["estimate", "se", "df", "ci_low", "ci_high", "p", "p_z"]]
    fixed = fixed.rename(columns={"ci_low": "ci95_low", "ci_high": "ci95_high"})
    case = pd.Series(per_char.index.str.endswith("_Uppercase").astype(float), index=per_char.index, name="case")
    fixed["vif"] = _vif(pd.concat([case, z], axis=1)).loc[list(z.columns)].to_numpy()
    fixed.index = chosen
    return fixed.rename_axis("feature")
