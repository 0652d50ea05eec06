"""Comparisons of nested linear mixed model fits: lme4's ``anova(m0, m1, ...)`` (:func:`compare`),
with pbkrtest's parametric bootstrap (``PBmodcomp``) as an option."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import special  # chi2 tails without importing scipy.stats

from hlstudy.display import table_text
from hlstudy.models.design import ModelError
from hlstudy.models.fitted import MixedFit
from hlstudy.results import Result, json_ready


@dataclass(frozen=True, repr=False)
class Comparison(Result):
    """Nested fits compared by likelihood ratio (:func:`compare`); ``table``: one row per model, in
    order of parameters, with npar, AIC, BIC, logLik, deviance, Chisq, Df, p (lme4's columns)."""

    table: pd.DataFrame
    refitted: bool

    def display(self) -> str:
        """The comparison as lme4's ``anova(m0, m1)`` prints it (the models named m1, m2, ... in
        order of parameters).

        >>> import pandas as pd, hlstudy as hl
        >>> d = pd.read_csv("tests/R/lme4_data/sleepstudy.csv")
        >>> m0, m1 = hl.lmer("Reaction ~ Days + (1 | Subject)", d), hl.lmer("Reaction ~ Days + (Days | Subject)", d)
        >>> print(compare(m0, m1))
        refitting model(s) with ML (instead of REML)
        Models:
        m1: Reaction ~ Days + (1 | Subject)
        m2: Reaction ~ Days + (Days | Subject)
           npar    AIC    BIC  logLik deviance  Chisq Df Pr(>Chisq)
        m1    4 1802.1 1814.8 -897.04   1794.1
        m2    6 1763.9 1783.1 -875.97   1751.9 42.139  2  7.072e-10 ***
        ---
        Signif. codes:  0 '***' 0.001 '**' 0.01 '*' 0.05 '.' 0.1 ' ' 1
        """
        lines = ["refitting model(s) with ML (instead of REML)"] if self.refitted else []
        names = [f"m{i + 1}" for i in range(len(self.table))]
        lines += ["Models:", *(f"{n}: {f}" for n, f in zip(names, self.table.index, strict=True))]
        return "\n".join(lines + table_text(self.r_table(names), 5, p_column="Pr(>Chisq)", integers=["npar", "Df"],
                                             tests=["Chisq"]))

    def summary(self) -> str:
        """The comparison as text (:meth:`display`)."""
        return self.display()

    def r_table(self, names: list[str] | None = None) -> pd.DataFrame:
        """:attr:`table` with lme4's column names (and the models named ``names``)."""
        table = self.table.rename(columns={"p": "Pr(>Chisq)", "p_boot": "Pr(boot)"})
        return table.set_axis(names, axis=0) if names else table

    def html_tables(self) -> list[tuple[str, pd.DataFrame]]:
        return [("", self.r_table())]

    def to_dict(self) -> dict:
        """The table as a JSON-ready dict."""
        rows = [{k: (None if isinstance(v, float) and np.isnan(v) else v) for k, v in row.items()}
                for row in self.table.reset_index().to_dict(orient="records")]
        return json_ready({"refitted_with_ml": self.refitted, "models": rows})


def _nested(small: MixedFit, large: MixedFit) -> bool:
    fixed = set(small.model.x.columns) <= set(large.model.x.columns)
    random = all(any(g.name == h.name and set(g.columns) <= set(h.columns) for h in large.model.factors)
                 for g in small.model.factors)
    return fixed and random and small.model.formula.response == large.model.formula.response


def compare(*fits: MixedFit, data: pd.DataFrame | None = None, method: str = "lrt",
            n_boot: int = 1000, seed: int = 1) -> Comparison:
    """Likelihood-ratio tests of nested fits, as lme4's ``anova(m0, m1, ...)`` (and ordinal's and
    glmmTMB's for ``hl.clmm`` and ``hl.ordbeta`` fits): REML fits refitted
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
    kinds = {type(f).__name__ for f in fits}
    if len(kinds) > 1:
        raise ModelError(f"the fits are of different kinds ({', '.join(sorted(kinds))}): a likelihood-ratio test "
                         "compares models of one family")
    refitted = any(getattr(f, "reml", False) for f in fits)
    ml = [(f.refit(reml=False) if data is None else f.update(data, reml=False))
          if getattr(f, "reml", False) else f for f in fits]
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
                          "logLik": loglik, "deviance": -2 * loglik, "Chisq": chisq, "Df": df,
                          "p": p}, index=pd.Index([f.formula for f in ml], name="model"))
    if method == "bootstrap":
        if not all(hasattr(f, "simulate") for f in ml):
            raise ModelError("the parametric bootstrap refits linear mixed models (hl.lmer); use the "
                             "likelihood-ratio test for these fits")
        if len(ml) != 2:
            raise ModelError("the parametric bootstrap compares two fits: pass the smaller and the larger")
        table["p_boot"] = [np.nan, _bootstrap_p(ml[0], ml[1], float(chisq[1]), n_boot, seed)]
        table.attrs.update(n_boot=int(n_boot), seed=int(seed))
    elif method != "lrt":
        raise ModelError(f"unknown method {method!r}: choose 'lrt' or 'bootstrap'")
    return Comparison(table, refitted)


def _bootstrap_p(small: MixedFit, large: MixedFit, observed: float, n_boot: int, seed: int) -> float:
    if small.model.frame.index.tolist() != large.model.frame.index.tolist():
        raise ModelError("the two fits use different rows: drop the incomplete rows first")
    rng = np.random.default_rng(seed)
    exceed = 0
    for _ in range(n_boot):
        y = small.simulate(rng)
        lr = 2 * (large.refit(y).loglik - small.refit(y).loglik)
        exceed += lr >= observed - 1e-9
    return float((1 + exceed) / (n_boot + 1))
