"""Inter-rater reliability of the ratings: Shrout & Fleiss's (1979) six intraclass correlations,
with psych's names (``psych::ICC``): ICC1 (one-way random), ICC2 (two-way random, absolute
agreement), ICC3 (two-way mixed, consistency), each for one rater and for the mean of k
raters (ICC1k, ICC2k, ICC3k); McGraw & Wong (1996) call ICC2 ``ICC(A,1)``, pingouin does too.

Characters are the targets, raters the judges.  The forms come from mean squares: targets MSB,
raters MSJ, residual MSE, within targets MSW:

* **complete data** (every rater rated every character): the two-way ANOVA's mean squares
  (psych's ``lmer = FALSE``);
* **missing cells**: the REML variance components of ``score ~ 1 + (1 | target) + (1 | rater)``
  turned into mean squares as psych's ``lmer = TRUE`` turns them (MSB = k s_t^2 + s_e^2,
  MSJ = n s_r^2 + s_e^2, MSW = s_r^2 + s_e^2, MSE = s_e^2), n and k the numbers of targets
  and raters.

The F tests and the 95 % bounds are psych's: F-based for ICC1 and ICC3 (and their k forms),
McGraw & Wong's Satterthwaite-type F for ICC2 (stepped up by Spearman-Brown for ICC2k).
``tests/R/icc.R`` checks all six and their bounds against ``psych::ICC``.  A target rated twice
by one rater is an error naming the cell (never averaged).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import special  # F quantiles and tails without importing scipy.stats

from hlstudy.errors import HlstudyError

ALPHA = 0.05
BOOTSTRAP_DRAWS = 500
BOOTSTRAP_SEED = 20261216


class ReliabilityError(HlstudyError):
    """Ratings from which no ICC can be computed (one rater, one character, no variation)."""


def rating_matrix(ratings: pd.DataFrame, targets: str = "char_id", raters: str = "rater_key",
                  scores: str = "score") -> pd.DataFrame:
    """Targets x raters table of scores (NaN where a rater did not rate a target).

    A missing column, a score that is not a number and a cell rated twice are
    :class:`ReliabilityError`\\ s naming them.

    >>> rating_matrix(pd.DataFrame({"char_id": ["A", "A", "B"], "rater_key": ["r1", "r2", "r1"],
    ...                             "score": [1.0, 2.0, 3.0]})).to_numpy().tolist()
    [[1.0, 2.0], [3.0, nan]]
    """
    absent = [c for c in (targets, raters, scores) if c not in ratings.columns]
    if absent:
        raise ReliabilityError(f"no column {', '.join(map(repr, absent))} in the ratings (columns: "
                               f"{', '.join(map(str, ratings.columns))})")
    values = ratings[scores]
    if not pd.api.types.is_numeric_dtype(values) or pd.api.types.is_bool_dtype(values):
        numbers = pd.to_numeric(values, errors="coerce")
        bad = numbers.isna() & values.notna()
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0])
            raise ReliabilityError(f"the score column {scores!r} holds text: {values.iloc[row]!r} in row "
                                   f"{ratings.index[row]}")
        values = numbers
    frame = pd.DataFrame({"target": ratings[targets].astype(str), "rater": ratings[raters].astype(str),
                          "score": values.astype(float)}).dropna(subset=["score"])
    twice = frame.duplicated(["target", "rater"], keep=False)
    if twice.any():
        first = frame.loc[twice].iloc[0]
        times = int(((frame["target"] == first["target"]) & (frame["rater"] == first["rater"])).sum())
        raise ReliabilityError(f"{targets} {first['target']!r} was rated {times} times by {raters} "
                               f"{first['rater']!r} ({int(twice.sum())} ratings in such cells): an ICC needs one "
                               "rating per cell; keep one, or average them yourself and say so")
    return frame.pivot(index="target", columns="rater", values="score").sort_index().sort_index(axis=1)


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


FORMS = ("ICC1", "ICC2", "ICC3", "ICC1k", "ICC2k", "ICC3k")
DESCRIPTIONS = {"ICC1": "Single raters absolute", "ICC2": "Single random raters", "ICC3": "Single fixed raters",
                "ICC1k": "Average raters absolute", "ICC2k": "Average random raters",
                "ICC3k": "Average fixed raters"}


def mean_squares(values: np.ndarray) -> tuple[dict[str, float], str]:
    """(MSB, MSJ, MSE, MSW) of a targets x raters matrix and how they were found: the ANOVA's
    (complete) or psych's from the REML variance components (``lmer``, missing cells)."""
    n, k = values.shape
    if not np.isnan(values).any():
        msb, msj, mse = anova_mean_squares(values)
        msw = ((k - 1) * msj + (n - 1) * (k - 1) * mse) / (n * (k - 1))
        return {"MSB": msb, "MSJ": msj, "MSE": mse, "MSW": msw}, "anova"
    from hlstudy.models.lmer import lmer

    target, rater = np.nonzero(~np.isnan(values))
    frame = pd.DataFrame({"y": values[target, rater], "target": target, "rater": rater})
    vc = lmer("y ~ 1 + (1 | target) + (1 | rater)", frame).varcorr.set_index("grp")["vcov"]
    s_t, s_r, s_e = float(vc["target"]), float(vc["rater"]), float(vc["Residual"])
    return {"MSB": k * s_t + s_e, "MSJ": n * s_r + s_e, "MSE": s_e, "MSW": s_e + s_r}, "lmer"


def icc_forms(values: np.ndarray, alpha: float = ALPHA) -> pd.DataFrame:
    """The six Shrout & Fleiss ICCs of a targets x raters matrix (NaN: not rated), psych's values,
    F tests and bounds (module docstring); one row per form.

    >>> m = np.array([[9.0, 2, 5, 8], [6, 1, 3, 2], [8, 4, 6, 8], [7, 1, 2, 6], [10, 5, 6, 9], [6, 2, 4, 7]])
    >>> icc_forms(m)["ICC"].round(2).tolist()   # Shrout & Fleiss's (1979) Table 2 example
    [0.17, 0.29, 0.71, 0.44, 0.62, 0.91]
    """
    n, k = values.shape
    ms, method = mean_squares(values)
    msb, msj, mse, msw = ms["MSB"], ms["MSJ"], ms["MSE"], ms["MSW"]
    icc = {"ICC1": (msb - msw) / (msb + (k - 1) * msw),
           "ICC2": (msb - mse) / (msb + (k - 1) * mse + k * (msj - mse) / n),
           "ICC3": (msb - mse) / (msb + (k - 1) * mse),
           "ICC1k": (msb - msw) / msb, "ICC2k": (msb - mse) / (msb + (msj - mse) / n), "ICC3k": (msb - mse) / msb}
    f1, df1n, df1d = msb / msw, n - 1, n * (k - 1)
    f2, df2n, df2d = msb / mse, n - 1, (n - 1) * (k - 1)
    q = 1 - alpha / 2
    f1_low, f1_high = f1 / special.fdtri(df1n, df1d, q), f1 * special.fdtri(df1d, df1n, q)
    f3_low, f3_high = f2 / special.fdtri(df2n, df2d, q), f2 * special.fdtri(df2d, df2n, q)
    fj = msj / mse
    r2 = icc["ICC2"]
    vn = (k - 1) * (n - 1) * (k * r2 * fj + n * (1 + (k - 1) * r2) - k * r2) ** 2
    vd = (n - 1) * k**2 * r2**2 * fj**2 + (n * (1 + (k - 1) * r2) - k * r2) ** 2
    v = vn / vd
    fu, fl = special.fdtri(n - 1, v, q), special.fdtri(v, n - 1, q)
    low2 = n * (msb - fu * mse) / (fu * (k * msj + (k * n - k - n) * mse) + n * msb)
    high2 = n * (fl * msb - mse) / (k * msj + (k * n - k - n) * mse + n * fl * msb)
    bounds = {"ICC1": ((f1_low - 1) / (f1_low + k - 1), (f1_high - 1) / (f1_high + k - 1)),
              "ICC2": (low2, high2),
              "ICC3": ((f3_low - 1) / (f3_low + k - 1), (f3_high - 1) / (f3_high + k - 1)),
              "ICC1k": (1 - 1 / f1_low, 1 - 1 / f1_high),
              "ICC2k": (low2 * k / (1 + low2 * (k - 1)), high2 * k / (1 + high2 * (k - 1))),
              "ICC3k": (1 - 1 / f3_low, 1 - 1 / f3_high)}
    one_way = {"F": f1, "df1": df1n, "df2": df1d, "pval": float(special.fdtrc(df1n, df1d, f1))}
    two_way = {"F": f2, "df1": df2n, "df2": df2d, "pval": float(special.fdtrc(df2n, df2d, f2))}
    rows = [{"Type": form, "Description": DESCRIPTIONS[form], "ICC": float(icc[form]),
             **(one_way if form.startswith("ICC1") else two_way),
             "CI95": np.array([float(b) for b in bounds[form]]), "method": method} for form in FORMS]
    return pd.DataFrame(rows)


def rater_icc(ratings: pd.DataFrame, rater: str = "rater_key", target: str = "char_id", score: str = "score") -> dict:
    """ICC(2,1) and ICC(2,k) (psych's ICC2, ICC2k) with their 95 % bounds and the method used, as
    the model outputs report them.

    >>> from hlstudy.cohorts import load_study; from hlstudy.paths import ProjectPaths
    >>> icc = rater_icc(load_study(ProjectPaths.discover()).ratings)
    >>> icc["method"], round(icc["ICC2_1"]["value"], 4)
    ('anova', 0.0449)
    """
    values = _rated_values(ratings, target, rater, score)
    n, k = values.shape
    missing = int(np.isnan(values).sum())
    if missing == 0 and anova_mean_squares(values)[2] <= 0:
        raise ReliabilityError("the ratings have no residual variance: every rater's scores differ from "
                               "another's by a constant")
    table = icc_forms(values).set_index("Type")
    out = {"n_targets": n, "n_raters": k, "n_missing_cells": missing}
    if missing == 0:
        out.update(method="anova", method_text="two-way ANOVA mean squares (complete data); F-based 95% CI "
                                               "(McGraw & Wong 1996)")
    else:
        out.update(method="reml", method_text=f"mean squares from the crossed REML variance components ({missing} "
                                              f"of {n * k} cells missing; psych's lmer=TRUE); F-based 95% CI "
                                              "(McGraw & Wong 1996)")
    out["ICC2_1"] = {"value": float(table.loc["ICC2", "ICC"]), "ci95": table.loc["ICC2", "CI95"].tolist()}
    out["ICC2_k"] = {"value": float(table.loc["ICC2k", "ICC"]), "ci95": table.loc["ICC2k", "CI95"].tolist()}
    return out


def icc(data: pd.DataFrame, *, targets: str = "char_id", raters: str = "rater_key", ratings: str = "score"
        ) -> pd.DataFrame:
    """All six intraclass correlations of long-format ratings, psych's values with pingouin's
    layout (``intraclass_corr``).

    Parameters
    ----------
    data : DataFrame
        One row per rating (one per target and rater).
    targets, raters, ratings : str
        The columns of the rated things (characters), the raters and the scores.

    Returns
    -------
    DataFrame
        Six rows, ``Type`` ICC1, ICC2, ICC3, ICC1k, ICC2k, ICC3k (psych's names; ICC2 is
        McGraw & Wong's ICC(A,1)), with ``Description``, ``ICC``, ``F``, ``df1``, ``df2``, ``pval``,
        ``CI95`` (an array ``[low, high]``, unrounded) and ``method`` (``anova``: complete data;
        ``lmer``: missing cells, psych's ``lmer = TRUE``).

    Raises
    ------
    ReliabilityError
        A missing column, text scores, a cell rated twice, fewer than 2 targets or raters.

    References
    ----------
    Shrout & Fleiss (1979), Psychol Bull 86(2); McGraw & Wong (1996), Psychol Methods 1(1).

    Examples
    --------
    >>> import hlstudy as hl
    >>> table = hl.icc(hl.load_ratings())
    >>> table[["Type", "ICC", "df1", "df2"]].round(4).values.tolist()[:2]
    [['ICC1', 0.0302, 51, 1040], ['ICC2', 0.0449, 51, 1020]]
    """
    return icc_forms(_rated_values(data, targets, raters, ratings))


def _rated_values(ratings: pd.DataFrame, targets: str, raters: str, scores: str) -> np.ndarray:
    """The targets x raters matrix as numbers, refused when no ICC can come of it."""
    values = rating_matrix(ratings, targets, raters, scores).to_numpy(float)
    n, k = values.shape
    if n < 2 or k < 2:
        raise ReliabilityError(f"an ICC needs at least 2 targets and 2 raters; these ratings have {n} and {k}")
    if np.nanstd(values) == 0:
        raise ReliabilityError("every rating is the same value: agreement is undefined (no variance)")
    return values
