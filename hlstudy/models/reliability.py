"""Inter-rater reliability of the human-likeness ratings: ICC(2,1) and ICC(2,k).

Characters are the targets, raters the judges (Shrout & Fleiss 1979; McGraw & Wong 1996:
two-way random effects, absolute agreement; pingouin's ``ICC(A,1)``, ``ICC(A,k)``).

* **Complete data** (every rater rated every character): the two-way ANOVA mean squares
  (targets MSB, raters MSJ, residual MSE) give ICC(2,1) = (MSB - MSE) / (MSB + (k - 1) MSE
  + k (MSJ - MSE) / n) and ICC(2,k) = (MSB - MSE) / (MSB + (MSJ - MSE) / n), with the
  F-based 95 % confidence intervals of McGraw & Wong (1996, Table 7), unrounded (pingouin
  rounds them to two decimals).  ``tests/R/icc.R`` checks both against ``psych::ICC``.
* **Missing cells**: the variance components of the crossed REML model ``score ~ 1 +
  (1|character) + (1|rater)`` (psych's ``ICC(lmer = TRUE)`` definition): ICC(2,1) =
  s_c^2 / (s_c^2 + s_r^2 + s_e^2), ICC(2,k) = s_c^2 / (s_c^2 + (s_r^2 + s_e^2) / k); the
  ANOVA F intervals do not hold without a complete table, so the 95 % interval is a seeded
  parametric bootstrap (percentile; the cohort's missing pattern kept in every draw).

Every result says which method it used.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from hlstudy.errors import HlstudyError

ALPHA = 0.05
BOOTSTRAP_DRAWS = 500
BOOTSTRAP_SEED = 20261216


class ReliabilityError(HlstudyError):
    """Ratings from which no ICC can be computed (one rater, one character, no variation)."""


def rating_matrix(ratings: pd.DataFrame, targets: str = "char_id", raters: str = "rater_key",
                  scores: str = "score") -> pd.DataFrame:
    """Targets x raters table of scores (NaN where a rater did not rate a target)."""
    frame = ratings.assign(**{targets: ratings[targets].astype(str), raters: ratings[raters].astype(str)})
    return frame.pivot_table(index=targets, columns=raters, values=scores, aggfunc="mean", sort=True)


def anova_mean_squares(matrix: np.ndarray) -> tuple[float, float, float]:
    """(MSB, MSJ, MSE) of a complete targets x raters matrix (two-way ANOVA, one rating per cell).

    >>> [round(v, 6) for v in anova_mean_squares(np.array([[1.0, 2.0], [3.0, 5.0], [5.0, 6.0]]))]
    [8.166667, 2.666667, 0.166667]
    """
    n, k = matrix.shape
    grand = matrix.mean()
    ss_b = k * ((matrix.mean(axis=1) - grand) ** 2).sum()
    ss_j = n * ((matrix.mean(axis=0) - grand) ** 2).sum()
    ss_e = ((matrix - grand) ** 2).sum() - ss_b - ss_j
    return float(ss_b / (n - 1)), float(ss_j / (k - 1)), float(ss_e / ((n - 1) * (k - 1)))


def icc_from_mean_squares(msb: float, msj: float, mse: float, n: int, k: int) -> tuple[float, float]:
    """ICC(2,1) and ICC(2,k) from the mean squares (Shrout & Fleiss 1979)."""
    icc1 = (msb - mse) / (msb + (k - 1) * mse + k * (msj - mse) / n)
    icck = (msb - mse) / (msb + (msj - mse) / n)
    return float(icc1), float(icck)


def f_interval(msb: float, msj: float, mse: float, n: int, k: int, alpha: float = ALPHA
               ) -> tuple[tuple[float, float], tuple[float, float]]:
    """McGraw & Wong's (1996) F-based intervals of ICC(A,1) and ICC(A,k) (as ``psych::ICC``).

    The degrees of freedom v of the approximating F follow Satterthwaite; the ICC(A,k)
    bounds are the ICC(A,1) bounds stepped up by Spearman-Brown.
    """
    icc1, _ = icc_from_mean_squares(msb, msj, mse, n, k)
    fj = msj / mse
    vn = (k - 1) * (n - 1) * (k * icc1 * fj + n * (1 + (k - 1) * icc1) - k * icc1) ** 2
    vd = (n - 1) * k ** 2 * icc1 ** 2 * fj ** 2 + (n * (1 + (k - 1) * icc1) - k * icc1) ** 2
    v = vn / vd
    f_low = stats.f.ppf(1 - alpha / 2, n - 1, v)
    f_high = stats.f.ppf(1 - alpha / 2, v, n - 1)
    low = n * (msb - f_low * mse) / (f_low * (k * msj + (k * n - k - n) * mse) + n * msb)
    high = n * (f_high * msb - mse) / (k * msj + (k * n - k - n) * mse + n * f_high * msb)
    def step_up(r: float) -> float:  # Spearman-Brown
        return float(r * k / (1 + r * (k - 1)))

    return (float(low), float(high)), (step_up(low), step_up(high))


def _variance_components(scores: np.ndarray, target: np.ndarray, rater: np.ndarray,
                         start: tuple[float, float, float] | None = None) -> tuple[float, float, float]:
    """(target, rater, residual) variances of ``score ~ 1 + (1|target) + (1|rater)`` by REML;
    a bootstrap refit starts at the fitted components (``start``) with one optimiser."""
    from hlstudy.models.crossed import fit_crossed

    starts = None if start is None else [np.sqrt(np.array([start[1], start[0]]) / start[2])]
    fit = fit_crossed(scores, np.ones((len(scores), 1)), rater, target, ["Intercept"],
                      factor_names=("rater", "target"), starts=starts, confirm=start is None)
    v = fit.variances
    return v["target"], v["rater"], v["residual"]


def _icc_from_components(s_t: float, s_r: float, s_e: float, k: int) -> tuple[float, float]:
    return s_t / (s_t + s_r + s_e), s_t / (s_t + (s_r + s_e) / k)


def rater_icc(ratings: pd.DataFrame, rater: str = "rater_key", target: str = "char_id", score: str = "score",
              draws: int = BOOTSTRAP_DRAWS, seed: int = BOOTSTRAP_SEED) -> dict:
    """ICC(2,1) and ICC(2,k) with 95 % intervals and the method used (module docstring).

    >>> from hlstudy.cohorts import load_study; from hlstudy.paths import ProjectPaths
    >>> icc = rater_icc(load_study(ProjectPaths.discover()).ratings)
    >>> icc["method"], round(icc["ICC2_1"]["value"], 4)
    ('anova', 0.0449)
    """
    matrix = rating_matrix(ratings, target, rater, score)
    n, k = matrix.shape
    if n < 2 or k < 2:
        raise ReliabilityError(f"an ICC needs at least 2 characters and 2 raters; these ratings have {n} and {k}")
    values = matrix.to_numpy(float)
    missing = int(np.isnan(values).sum())
    if np.nanstd(values) == 0:
        raise ReliabilityError("every rating is the same value: agreement is undefined (no variance)")
    out = {"n_targets": n, "n_raters": k, "n_missing_cells": missing}
    if missing == 0:
        msb, msj, mse = anova_mean_squares(values)
        if mse <= 0:
            raise ReliabilityError("the ratings have no residual variance: every rater's scores differ from "
                                   "another's by a constant")
        icc1, icck = icc_from_mean_squares(msb, msj, mse, n, k)
        ci1, cik = f_interval(msb, msj, mse, n, k)
        out.update(method="anova", method_text="two-way ANOVA mean squares (complete data); F-based 95% CI "
                                               "(McGraw & Wong 1996)")
    else:
        frame = ratings.dropna(subset=[score])
        t_codes = pd.factorize(frame[target].astype(str), sort=True)[0]
        r_codes = pd.factorize(frame[rater].astype(str), sort=True)[0]
        y = frame[score].to_numpy(float)
        s_t, s_r, s_e = _variance_components(y, t_codes, r_codes)
        icc1, icck = _icc_from_components(s_t, s_r, s_e, k)
        ci1, cik = _bootstrap_interval(y, t_codes, r_codes, (s_t, s_r, s_e), k, draws, seed)
        out.update(method="reml", method_text=f"crossed REML variance components ({missing} of {n * k} cells "
                                              f"missing; psych lmer=TRUE); parametric bootstrap 95% CI "
                                              f"({draws} draws, seed {seed})", bootstrap_draws=draws,
                   bootstrap_seed=seed)
    out["ICC2_1"] = {"value": icc1, "ci95": list(ci1)}
    out["ICC2_k"] = {"value": icck, "ci95": list(cik)}
    return out


def _bootstrap_interval(y: np.ndarray, target: np.ndarray, rater: np.ndarray, components: tuple[float, float, float],
                        k: int, draws: int, seed: int) -> tuple[tuple[float, float], tuple[float, float]]:
    """Percentile interval of the ICCs over cohorts simulated from the fitted variance
    components, each with the observed (target, rater) cells."""
    import warnings

    s_t, s_r, s_e = components
    rng = np.random.default_rng(seed)
    n_t, n_r = int(target.max()) + 1, int(rater.max()) + 1
    mean = float(y.mean())
    results = np.empty((draws, 2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a draw at the boundary is a valid draw
        for d in range(draws):
            sim = (mean + rng.normal(0, np.sqrt(s_t), n_t)[target] + rng.normal(0, np.sqrt(s_r), n_r)[rater]
                   + rng.normal(0, np.sqrt(s_e), len(y)))
            results[d] = _icc_from_components(*_variance_components(sim, target, rater, components), k)
    low, high = np.percentile(results, [2.5, 97.5], axis=0)
    return (float(low[0]), float(high[0])), (float(low[1]), float(high[1]))


def icc(data: pd.DataFrame, *, targets: str = "char_id", raters: str = "rater_key", ratings: str = "score",
        draws: int = BOOTSTRAP_DRAWS, seed: int = BOOTSTRAP_SEED) -> pd.DataFrame:
    """Two-way random-effects, absolute-agreement ICCs of long-format ratings, laid out like
    pingouin's ``intraclass_corr``.

    Parameters
    ----------
    data : DataFrame
        One row per rating.
    targets, raters, ratings : str
        The columns of the rated things (characters), the raters and the scores.
    draws, seed : int
        Parametric-bootstrap draws and seed of the interval when some cells are missing.

    Returns
    -------
    DataFrame
        Two rows, ``ICC(A,1)`` (one rater: Shrout & Fleiss's ICC(2,1)) and ``ICC(A,k)``
        (the mean of the k raters: ICC(2,k)), with pingouin's columns ``Type``, ``ICC``,
        ``F``, ``df1``, ``df2``, ``pval``, ``CI95`` (an array ``[low, high]``, unrounded)
        and ``method`` (``anova`` or ``reml``, see Notes).

    Notes
    -----
    Complete data: ANOVA mean squares and McGraw & Wong's F intervals (as ``psych::ICC``
    and pingouin).  Missing cells: crossed REML variance components (``psych::ICC(lmer =
    TRUE)``) with a seeded parametric-bootstrap interval; F, df and p are NaN, since the
    F test needs a complete table.  Unlike pingouin, a target with a missing cell is kept.

    References
    ----------
    Shrout & Fleiss (1979), Psychol Bull 86(2); McGraw & Wong (1996), Psychol Methods 1(1).

    Examples
    --------
    >>> import hlstudy as hl
    >>> table = hl.icc(hl.load_ratings())
    >>> table[["Type", "ICC", "df1", "df2", "method"]].round(4).values.tolist()
    [['ICC(A,1)', 0.0449, 51, 1020, 'anova'], ['ICC(A,k)', 0.4966, 51, 1020, 'anova']]
    """
    result = rater_icc(data, raters, targets, ratings, draws, seed)
    matrix = rating_matrix(data, targets, raters, ratings).to_numpy(float)
    n, k = matrix.shape
    if result["method"] == "anova":
        msb, _, mse = anova_mean_squares(matrix)
        f_value, df1, df2 = msb / mse, n - 1, (n - 1) * (k - 1)
        p_value = float(stats.f.sf(f_value, df1, df2))
    else:  # no F test without a complete table
        f_value, df1, df2, p_value = float("nan"), pd.NA, pd.NA, float("nan")
    rows = [{"Type": label, "ICC": result[key]["value"], "F": f_value, "df1": df1, "df2": df2, "pval": p_value,
             "CI95": np.array(result[key]["ci95"]), "method": result["method"]}
            for key, label in (("ICC2_1", "ICC(A,1)"), ("ICC2_k", "ICC(A,k)"))]
    table = pd.DataFrame(rows)
    if result["method"] != "anova":
        table[["df1", "df2"]] = table[["df1", "df2"]].astype("Int64")
    return table
