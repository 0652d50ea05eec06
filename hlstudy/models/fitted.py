"""The one interface every fitted mixed model shares, with lme4's and lmerTest's names (lme4's
``merMod`` generics, MixedModels.jl's ``MixedModel`` interface):

==============  =========================================  ======================
attribute       what                                       R
==============  =========================================  ======================
``formula``     the formula as given                       ``formula(m)``
``nobs``        observations used                          ``nobs(m)``
``ngroups``     levels of each grouping factor             ``ngrps(m)``
``loglik``      the (REML) log-likelihood at the optimum   ``logLik(m)``
``aic``/``bic`` -2 logLik + 2 (log n) x parameters          ``AIC(m)``, ``BIC(m)``
``fixed``       the fixed effects with their tests         ``summary(m)$coefficients``
``varcorr``     the random effects' (co)variances          ``as.data.frame(VarCorr(m))``
``ranef``       the conditional modes                      ``as.data.frame(ranef(m))``
``notes()``     what a reader must know (singular, ...)    lme4's messages
``to_dict()``   the fit as JSON                            -
``summary()``   the fit as R's ``summary()`` prints it      ``summary(m)``
==============  =========================================  ======================

:class:`hlstudy.models.lmer.LinearMixedFit`, :class:`hlstudy.models.clmm.CumulativeLinkMixedFit`
and :class:`hlstudy.models.ordbeta.OrderedBetaMixedFit` are its three kinds.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from hlstudy.results import Result

#: The response families a study model is fitted in (``hl.mixed_model``, ``hlstudy model --family``).
FAMILIES = ("gaussian", "ordbeta")
#: R's significance codes line, under every coefficient table.
SIGNIF_CODES = "Signif. codes:  0 '***' 0.001 '**' 0.01 '*' 0.05 '.' 0.1 ' ' 1"


def p_text(p: float) -> str:
    """A p-value as R's ``format.pval`` prints it in a coefficient table.

    >>> p_text(0.01234), p_text(1e-20)
    ('0.0123', '< 2e-16')
    """
    if not np.isfinite(p):
        return "NA"
    return "< 2e-16" if p < 2e-16 else f"{p:.3g}"


def stars(p: float) -> str:
    """R's significance stars.

    >>> stars(0.0004), stars(0.03), stars(0.2)
    ('***', '*', '')
    """
    if not np.isfinite(p):
        return ""
    return "***" if p < 0.001 else "**" if p < 0.01 else "*" if p < 0.05 else "." if p < 0.1 else ""


class MixedFit(Result):
    """The shared interface of a fitted mixed model (see the module docstring); a subclass holds
    ``model`` (its :class:`~hlstudy.models.frame.ModelFrame`) and ``provenance`` and gives
    ``loglik``, ``n_parameters``, ``fixed``, ``varcorr``, ``ranef`` and ``notes()``."""

    @property
    def formula(self) -> str:
        """The formula as given."""
        return self.model.formula.text

    @property
    def nobs(self) -> int:
        """Observations used (after dropping incomplete rows)."""
        return int(len(self.model.frame))

    @property
    def ngroups(self) -> dict[str, int]:
        """Levels of each grouping factor (lme4's ``ngrps``)."""
        return {g.name: len(g.levels) for g in self.model.factors}

    @property
    def n_parameters(self) -> int:
        """Parameters counted by ``logLik``'s df."""
        raise NotImplementedError

    @property
    def loglik(self) -> float:
        """The log-likelihood at the optimum."""
        raise NotImplementedError

    @property
    def aic(self) -> float:
        """Akaike's criterion, -2 logLik + 2 parameters."""
        return -2.0 * self.loglik + 2.0 * self.n_parameters

    @property
    def bic(self) -> float:
        """Schwarz's criterion, -2 logLik + log(n) parameters."""
        return -2.0 * self.loglik + np.log(self.nobs) * self.n_parameters

    @property
    def simulated(self) -> bool:
        """True when the data came from hlstudy's simulator (every display says so)."""
        return bool(self.provenance.simulated)

    def notes(self) -> list[str]:
        """What a reader must know about this fit."""
        return []

    def random_effects_lines(self, varcorr: pd.DataFrame, residual: bool) -> list[str]:
        """R's ``print(VarCorr(m))`` block: groups, names, variance, SD and correlations."""
        terms = varcorr[varcorr["grp"] != "Residual"]
        width = max([len("Groups"), *(len(str(g)) for g in varcorr["grp"])])
        names = [str(v) for v in terms["var1"].dropna()]
        name_width = max([len("Name"), *(len(v) for v in names)])
        lines = [f" {'Groups':<{width}} {'Name':<{name_width}} {'Variance':>10} {'Std.Dev.':>9}  Corr"]
        for group, rows in terms.groupby("grp", sort=False):
            variances = rows[rows["var2"].isna()]
            columns = list(variances["var1"])
            corr = {(r.var1, r.var2): r.sdcor for r in rows[rows["var2"].notna()].itertuples()}
            for i, r in enumerate(variances.itertuples()):
                cells = []
                for j in range(i):
                    value = corr.get((columns[j], r.var1), corr.get((r.var1, columns[j]), np.nan))
                    cells.append(f"{value:>5.2f}" if np.isfinite(value) else "  NaN")
                lines.append(f" {str(group) if i == 0 else '':<{width}} {str(r.var1):<{name_width}} "
                             f"{r.vcov:>10.4g} {r.sdcor:>9.4g}  {' '.join(cells)}".rstrip())
        if residual:
            row = varcorr[varcorr["grp"] == "Residual"].iloc[0]
            lines.append(f" {'Residual':<{width}} {'':<{name_width}} {row.vcov:>10.4g} {row.sdcor:>9.4g}")
        groups = ", ".join(f"{g}, {n}" for g, n in self.ngroups.items())
        lines.append(f"Number of obs: {self.nobs}, groups:  {groups}")
        return lines
