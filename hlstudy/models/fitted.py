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

:class:`hlstudy.models.lmer.LinearMixedFit`, :class:`hlstudy.models.glmer.GeneralizedLinearMixedFit`,
:class:`hlstudy.models.clmm.CumulativeLinkMixedFit` and :class:`hlstudy.models.ordbeta.OrderedBetaMixedFit`
are its four kinds.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from hlstudy.display import named_vector, r_format
from hlstudy.results import Result

#: The response families a study model is fitted in (``hl.mixed_model``, ``hlstudy model --family``).
FAMILIES = ("gaussian", "ordbeta")


def p_text(p: float) -> str:
    """A p-value as R's ``format.pval`` prints it in a coefficient table.

    >>> p_text(0.01234), p_text(1e-20)
    ('0.0123', '< 2e-16')
    """
    if not np.isfinite(p):
        return "NA"
    return "< 2e-16" if p < 2e-16 else f"{p:.3g}"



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

    def varcorr_lines(self, comp: tuple[str, ...] = ("Std.Dev.",), digits: int = 4,
                      order: list[str] | None = None) -> list[str]:
        """lme4's ``print(VarCorr(m), comp = comp)``: groups (in ``order`` if given), names, the
        variances and/or SDs (each column formatted as one vector to ``digits`` significant digits)
        and the correlations."""
        vc = self.varcorr
        if order:
            rank = {g: i for i, g in enumerate([*order, "Residual"])}
            vc = vc.sort_values("grp", key=lambda g: g.map(lambda v: rank.get(v, len(rank))), kind="stable")
        plain = vc[vc["var2"].isna()].reset_index(drop=True)
        values = {"Variance": r_format(plain["vcov"], digits), "Std.Dev.": r_format(plain["sdcor"], digits)}
        n_corr = max([int((rows["var1"].notna() & rows["var2"].isna()).sum()) - 1
                      for _, rows in vc.groupby("grp", sort=False)] + [0])
        table = [["Groups", "Name", *comp] + (["Corr"] + [""] * (n_corr - 1) if n_corr else [])]
        previous = None
        for i, r in plain.iterrows():
            corr = [""] * n_corr
            if r.grp != "Residual":
                names = list(plain.loc[(plain["grp"] == r.grp), "var1"])
                k = names.index(r.var1)
                for j in range(k):
                    match = vc[(vc["grp"] == r.grp) & (((vc["var1"] == names[j]) & (vc["var2"] == r.var1))
                                                      | ((vc["var1"] == r.var1) & (vc["var2"] == names[j])))]
                    corr[j] = f"{float(match['sdcor'].iloc[0]):.2f}" if len(match) else ""
            group = "" if r.grp == previous else str(r.grp)
            previous = r.grp
            table.append([group, "" if pd.isna(r.var1) else str(r.var1), *(values[c][i] for c in comp), *corr])
        widths = [max(len(row[c]) for row in table) for c in range(len(table[0]))]
        return [(" " + " ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True))).rstrip()
                for row in table]

    def obs_line(self) -> str:
        """lme4's ``Number of obs: 7584, groups:  id, 316; item, 24``."""
        groups = "; ".join(f"{g}, {n}" for g, n in self.ngroups.items())
        return f"Number of obs: {self.nobs}, groups:  {groups}"

    def fixed_vector_lines(self, estimates: pd.Series, gap: int = 2) -> list[str]:
        """R's print of a named coefficient vector (``fixef(m)``) to 4 significant digits."""
        if len(estimates) == 0:
            return ["numeric(0)"]
        return named_vector([str(n) for n in estimates.index], r_format(estimates.to_numpy(dtype=float), 4), gap)
