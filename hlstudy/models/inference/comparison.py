"""Comparisons of nested linear mixed model fits: lme4's ``anova(m0, m1, ...)`` (:func:`compare`),
with pbkrtest's parametric bootstrap (``PBmodcomp``) as an option."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import special  # chi2 tails without importing scipy.stats

from hlstudy.models.design import ModelError
from hlstudy.models.lmer import LinearMixedFit, lmer
from hlstudy.results import Result, json_ready


@dataclass(frozen=True)
class Comparison(Result):
    """Nested fits compared by likelihood ratio (:func:`compare`); ``table``: one row per model, in
    order of parameters, with npar, AIC, BIC, logLik, deviance, Chisq, Df, p (lme4's columns)."""

    table: pd.DataFrame
    refitted: bool

    def to_dict(self) -> dict:
        """The table as a JSON-ready dict."""
        rows = [{k: (None if isinstance(v, float) and np.isnan(v) else v) for k, v in row.items()}
                for row in self.table.reset_index().to_dict(orient="records")]
        return json_ready({"refitted_with_ml": self.refitted, "models": rows})


def _nested(small: LinearMixedFit, large: LinearMixedFit) -> bool:
    fixed = set(small.model.x.columns) <= set(large.model.x.columns)
    random = all(any(g.name == h.name and set(g.columns) <= set(h.columns) for h in large.model.factors)
                 for g in small.model.factors)
    return fixed and random and small.model.formula.response == large.model.formula.response


def compare(*fits: LinearMixedFit, data: pd.DataFrame | None = None, method: str = "lrt",
            n_boot: int = 1000, seed: int = 1) -> Comparison:
    """Likelihood-ratio tests of nested fits, as lme4's ``anova(m0, m1, ...)``: REML fits refitted
    by ML (on ``data``, default: each fit's own rows), models ordered by their number of
    parameters, each tested against the one before (chi-square on the difference in parameters).

    ``method="bootstrap"`` (two fits): the p of a parametric bootstrap instead (pbkrtest's
    ``PBmodcomp``): ``n_boot`` responses simulated from the smaller ML fit (seeded), both models
    refitted to each, p = (1 + #{LR* >= LR}) / (n_boot + 1) - for a variance tested on its
    boundary, where the chi-square p is conservative.

    >>> import pandas as pd, hlstudy as hl
    >>> d = pd.read_csv("tests/R/lme4_data/sleepstudy.csv")
    >>> c = compare(hl.lmer("Reaction ~ Days + (1 | Subject)", d), hl.lmer("Reaction ~ Days + (Days | Subject)", d))
    >>> c.table["Df"].tolist()[1], round(float(c.table["Chisq"].iloc[1]), 2)
    (2.0, 42.14)
    """
    if len(fits) < 2:
        raise ModelError("compare needs at least two fits of the same data")
    if len({f.nobs for f in fits}) > 1:
        raise ModelError(f"the fits use different numbers of observations ({', '.join(str(f.nobs) for f in fits)}): "
                         "models were not all fitted to the same data; drop the incomplete rows first")
    refitted = any(f.reml for f in fits)
    ml = [(f.refit(reml=False) if data is None else lmer(f.formula, data, reml=False, inference=False))
          if f.reml else f for f in fits]
    order = sorted(range(len(ml)), key=lambda i: ml[i].n_parameters)
    ml = [ml[i] for i in order]
    for small, large in zip(ml, ml[1:], strict=False):
        if not _nested(small, large):
            raise ModelError(f"{small.formula!r} is not nested in {large.formula!r} (fixed columns and random "
                             "terms of the smaller model must all be in the larger one): a likelihood-ratio "
                             "test needs nested models; compare AIC or BIC instead")
    loglik = np.array([f.loglik for f in ml])
    npar = np.array([f.n_parameters for f in ml], dtype=float)
    chisq = np.concatenate([[np.nan], 2 * np.maximum(0, np.diff(loglik))])
    df = np.concatenate([[np.nan], np.diff(npar)])
    with np.errstate(invalid="ignore"):
        p = np.where(np.isnan(df), np.nan, special.chdtrc(np.where(np.isnan(df), 1, df), chisq))
    table = pd.DataFrame({"npar": npar.astype(int), "AIC": [f.aic for f in ml], "BIC": [f.bic for f in ml],
                          "logLik": loglik, "deviance": [f.criterion for f in ml], "Chisq": chisq, "Df": df,
                          "p": p}, index=pd.Index([f.formula for f in ml], name="model"))
    if method == "bootstrap":
        if len(ml) != 2:
            raise ModelError("the parametric bootstrap compares two fits: pass the smaller and the larger")
        table["p_boot"] = [np.nan, _bootstrap_p(ml[0], ml[1], float(chisq[1]), n_boot, seed)]
        table.attrs.update(n_boot=int(n_boot), seed=int(seed))
    elif method != "lrt":
        raise ModelError(f"unknown method {method!r}: choose 'lrt' or 'bootstrap'")
    return Comparison(table, refitted)


def _bootstrap_p(small: LinearMixedFit, large: LinearMixedFit, observed: float, n_boot: int, seed: int) -> float:
    if small.model.frame.index.tolist() != large.model.frame.index.tolist():
        raise ModelError("the two fits use different rows: drop the incomplete rows first")
    rng = np.random.default_rng(seed)
    exceed = 0
    for _ in range(n_boot):
        y = small.simulate(rng)
        lr = 2 * (large.refit(y).loglik - small.refit(y).loglik)
        exceed += lr >= observed - 1e-9
    return float((1 + exceed) / (n_boot + 1))
