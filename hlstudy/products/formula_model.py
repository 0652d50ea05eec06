"""A model the user writes (``hlstudy model --formula ...``): any lme4 formula fitted by
:func:`hlstudy.models.lmer.lmer` to the cohorts' ratings or to a table of the user's, as
JSON and as two tables (fixed effects with Satterthwaite t tests, variance components)."""

from __future__ import annotations

import pandas as pd

from hlstudy.models.lmer import LinearMixedFit, lmer
from hlstudy.products.model import ModelProduct, interval
from hlstudy.tables import Table


def lmer_tables(fit: LinearMixedFit, source: str) -> list[Table]:
    """The fixed effects and the variance components of ``fit`` as tables (named ``lmer_fixed_effects``
    and ``lmer_varcorr``), the fit's notes (dropped rows, a singular fit) under them."""
    method = "REML" if fit.reml else "maximum likelihood"
    groups = ", ".join(f"{n} {g}" for g, n in fit.ngroups.items())
    notes = (f"Model: {fit.formula}; {method}; Satterthwaite df (lmerTest's method); n = {fit.nobs} "
             f"observations ({groups}); {'REML criterion' if fit.reml else 'deviance'} {fit.criterion:.3f}.",
             *fit.notes())
    fixed = fit.fixed
    display = pd.DataFrame({
        "Term": fixed.index, "Estimate": fixed["estimate"].map("{:.3f}".format),
        "SE": fixed["se"].map("{:.3f}".format), "df": fixed["df"].map("{:.1f}".format),
        "t": fixed["t"].map("{:.2f}".format), "p": fixed["p"].map("{:.3g}".format),
        "95% CI": [interval(lo, hi) for lo, hi in zip(fixed["ci_low"], fixed["ci_high"], strict=True)]})
    vc = fit.varcorr
    vc_display = pd.DataFrame({
        "Group": vc["grp"], "Name": vc["var1"].fillna(""), "With": vc["var2"].fillna(""),
        "Variance / covariance": vc["vcov"].map("{:.3f}".format),
        "SD / correlation": vc["sdcor"].map(lambda v: "NaN" if pd.isna(v) else f"{v:.3f}")})
    simulated = fit.provenance.simulated
    return [Table("lmer_fixed_effects", f"Linear mixed model {fit.formula}: fixed effects ({source}).", fixed,
                  display.reset_index(drop=True), simulated, notes),
            Table("lmer_varcorr", f"Linear mixed model {fit.formula}: variance components ({source}).",
                  vc.set_index(["grp", "var1", "var2"]), vc_display, simulated, notes)]


def formula_model(data: pd.DataFrame, formula: str, *, reml: bool = True, source: str = "data") -> ModelProduct:
    """Fit ``formula`` to ``data``; its JSON (:meth:`LinearMixedFit.to_dict`) and tables.

    >>> from hlstudy.analyses.random_structure import model_data
    >>> from hlstudy.cohorts import load_ratings
    >>> product = formula_model(model_data(load_ratings()), "score ~ case + (1 | rater) + (1 | character)")
    >>> round(product.json["fixed"]["caseUppercase"]["df"], 3), [t.name for t in product.tables]
    (50.0, ['lmer_fixed_effects', 'lmer_varcorr'])
    """
    fit = lmer(formula, data, reml=reml)
    return ModelProduct(fit, {"source": source, **fit.to_dict()}, lmer_tables(fit, source))
