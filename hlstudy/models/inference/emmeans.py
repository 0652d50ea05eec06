"""Estimated marginal means and their contrasts for a linear mixed model (emmeans' ``emmeans()``
and ``pairs()``; Searle, Speed & Milliken 1980, "Population marginal means in the linear model",
Am Stat 34(4); Lenth 2016, J Stat Softw 69(1)).

The reference grid crosses every factor of the fixed part at each of its levels with every
numeric covariate at its mean over the rows fitted (or at the values ``at`` gives).  The
marginal mean of a level of ``specs`` averages the grid's predictions over the other factors
with equal weights (emmeans' default); each mean and each contrast is a linear function
l'beta with SE sqrt(l'Cl) and Satterthwaite's (or Kenward-Roger's) df for that function.
Pairwise contrasts (``level_i - level_j``, i before j) are adjusted within each ``by`` group:
Tukey (the studentized range with as many means as the group has), Holm, Bonferroni or none.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import special  # t quantiles and tails without importing scipy.stats

from hlstudy.models.design import ModelError
from hlstudy.models.frame import fixed_design
from hlstudy.models.limits import check
from hlstudy.models.lmer import LinearMixedFit
from hlstudy.results import Result, json_ready

ADJUSTMENTS = ("tukey", "holm", "bonferroni", "none")


@dataclass(frozen=True)
class MarginalMeans(Result):
    """:func:`emmeans`'s result: ``means`` (the spec's columns, emmean, se, df, ci_low, ci_high)
    and ``contrasts`` (contrast, the ``by`` columns, estimate, se, df, t, p; empty unless asked)."""

    means: pd.DataFrame
    contrasts: pd.DataFrame
    adjust: str
    ddf: str
    simulated: bool = False

    def to_dict(self) -> dict:
        """Means and contrasts as a JSON-ready dict."""
        return json_ready({"means": self.means.to_dict(orient="records"),
                           "contrasts": self.contrasts.to_dict(orient="records"), "adjust": self.adjust,
                           "ddf": self.ddf, "simulated": self.simulated})


def reference_grid(fit: LinearMixedFit, at: dict | None = None) -> pd.DataFrame:
    """Every combination of the fixed part's factor levels, covariates at their means (or ``at``).

    >>> import pandas as pd, hlstudy as hl
    >>> d = pd.read_csv("tests/R/data_slopes.csv")
    >>> reference_grid(hl.lmer("score ~ case + feat + (1 | rater)", d)).round(4).to_dict("list")
    {'case': ['Lowercase', 'Uppercase'], 'feat': [0.1214, 0.1214]}
    """
    at = dict(at or {})
    variables = list(dict.fromkeys(v for term in fit.model.formula.fixed for v in term))
    unknown = [v for v in at if v not in variables]
    if unknown:
        raise ModelError(f"at= names {unknown}, not variables of the fixed part ({variables})")
    values = {}
    for v in variables:
        if v in fit.model.levels:
            chosen = at.get(v, fit.model.levels[v])
            chosen = [chosen] if isinstance(chosen, str) else list(chosen)
            bad = [c for c in chosen if str(c) not in fit.model.levels[v]]
            if bad:
                raise ModelError(f"at= gives {v!r} the level(s) {bad}, not among {fit.model.levels[v]}")
            values[v] = [str(c) for c in chosen]
        else:
            given = at.get(v, float(fit.model.frame[v].astype(float).mean()))
            values[v] = [float(x) for x in np.atleast_1d(given)]
    check("grid_rows", int(np.prod([len(v) for v in values.values()], dtype=float)),
          f"the reference grid of {fit.formula!r} (every combination of {', '.join(values)})",
          "give fewer levels with at=, or fewer factors in the fixed part")
    rows = list(itertools.product(*values.values())) if values else [()]
    return pd.DataFrame(rows, columns=list(values))


def _linear(fit: LinearMixedFit, rows: np.ndarray, cov: np.ndarray, ddf: str
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Estimate, SE and df of each linear function l'beta (a row of ``rows``)."""
    return rows @ fit.beta, np.sqrt(np.einsum("ci,ij,cj->c", rows, cov, rows)), fit.contrast_df(rows, ddf)


def _adjusted(p_raw: np.ndarray, t: np.ndarray, df: np.ndarray, n_means: int, adjust: str) -> np.ndarray:
    if adjust == "none" or len(p_raw) <= 1 and adjust != "tukey":
        return p_raw
    if adjust == "tukey":
        if n_means < 2:
            return p_raw
        from scipy import stats  # the studentized range is only there (importing scipy.stats costs 1-2 s)

        return np.array([stats.studentized_range.sf(np.sqrt(2) * abs(ti), n_means, d) for ti, d in zip(t, df,
                                                                                                      strict=True)])
    m = len(p_raw)
    if adjust == "bonferroni":
        return np.minimum(1.0, p_raw * m)
    order = np.argsort(p_raw)   # Holm: step-down, made monotone
    stepped = np.maximum.accumulate((m - np.arange(m)) * p_raw[order])
    out = np.empty(m)
    out[order] = np.minimum(1.0, stepped)
    return out


def emmeans(fit: LinearMixedFit, specs: str | list[str], *, by: str | list[str] | None = None,
            at: dict | None = None, pairwise: bool = False, adjust: str = "tukey",
            ddf: str = "satterthwaite", level: float = 0.95) -> MarginalMeans:
    """Marginal means of ``specs`` (a factor or several), within ``by``, with pairwise contrasts.

    >>> import pandas as pd, hlstudy as hl
    >>> d = pd.read_csv("tests/R/data_slopes.csv")
    >>> e = emmeans(hl.lmer("score ~ case + (1 + case | rater) + (1 | character)", d), "case", pairwise=True)
    >>> e.means["case"].tolist(), e.contrasts["contrast"].tolist()
    (['Lowercase', 'Uppercase'], ['Lowercase - Uppercase'])
    """
    specs = [specs] if isinstance(specs, str) else list(specs)
    by = [] if by is None else ([by] if isinstance(by, str) else list(by))
    if adjust not in ADJUSTMENTS:
        raise ModelError(f"unknown adjust {adjust!r}: choose one of {', '.join(ADJUSTMENTS)}")
    factors = [v for v in specs + by if v not in fit.model.levels]
    if factors:
        raise ModelError(f"{factors} are not factors of the fixed part of {fit.formula!r} (factors: "
                         f"{sorted(fit.model.levels)}); give a numeric variable's values with at=")
    grid = reference_grid(fit, at)
    x = fixed_design(fit.model, grid)
    cov = fit.covariance(ddf)
    keys = grid[by + specs].astype(str).agg("\x1f".join, axis=1) if by + specs else pd.Series("", index=grid.index)
    cells = list(dict.fromkeys(keys))
    rows = np.array([x[(keys == cell).to_numpy()].mean(axis=0) for cell in cells])
    labels = pd.DataFrame([c.split("\x1f") for c in cells], columns=by + specs)
    estimate, se, df = _linear(fit, rows, cov, ddf)
    half = special.stdtrit(df, 0.5 + level / 2) * se
    means = labels[specs + by].assign(emmean=estimate, se=se, df=df, ci_low=estimate - half, ci_high=estimate + half)
    contrasts = pd.DataFrame(columns=["contrast", *by, "estimate", "se", "df", "t", "p"])
    if pairwise:
        frames = []
        groups = labels.groupby(by, sort=False).indices if by else {(): np.arange(len(labels))}
        for group, index in groups.items():
            pairs = list(itertools.combinations(index, 2))
            if not pairs:
                continue
            diff = np.array([rows[i] - rows[j] for i, j in pairs])
            est, c_se, c_df = _linear(fit, diff, cov, ddf)
            t = est / c_se
            p = _adjusted(2 * special.stdtr(c_df, -np.abs(t)), t, c_df, len(index), adjust)
            name = [" ".join(labels.loc[i, specs]) + " - " + " ".join(labels.loc[j, specs]) for i, j in pairs]
            frame = pd.DataFrame({"contrast": name, "estimate": est, "se": c_se, "df": c_df, "t": t, "p": p})
            for k, column in enumerate(by):
                frame.insert(1 + k, column, (group if isinstance(group, tuple) else (group,))[k])
            frames.append(frame)
        if frames:
            contrasts = pd.concat(frames, ignore_index=True)
    return MarginalMeans(means, contrasts, adjust, ddf, fit.provenance.simulated)
