"""A model the user writes (``hlstudy model --formula ...``): any lme4 formula fitted by
:func:`hlstudy.models.lmer.lmer` to the cohorts' ratings or to a table of the user's, as
JSON and as three tables (fixed effects with Satterthwaite or Kenward-Roger t tests, the type
III F tests, the variance components), with Nakagawa's R² in the notes."""

from __future__ import annotations

import pandas as pd

from hlstudy.models.anova import AnovaTable, anova
from hlstudy.models.lmer import LinearMixedFit, lmer
from hlstudy.models.r2 import r2
from hlstudy.products.model import ModelProduct
from hlstudy.tables import Table, interval


def lmer_tables(fit: LinearMixedFit, source: str, ddf: str = "satterthwaite", f_tests: AnovaTable | None = None,
                shares: dict[str, float] | None = None) -> list[Table]:
    """The fixed effects, the F tests and the variance components of ``fit`` as tables (named
    ``lmer_fixed_effects``, ``lmer_anova``, ``lmer_varcorr``), the fit's notes (dropped rows, a
    singular fit) and R² under them."""
    method = "REML" if fit.reml else "maximum likelihood"
    groups = ", ".join(f"{n} {g}" for g, n in fit.ngroups.items())
    shares = shares or r2(fit)
    df_name = "Satterthwaite df (lmerTest's method)" if ddf == "satterthwaite" else \
        "Kenward-Roger adjusted SEs and df (pbkrtest's method)"
    notes = (f"Model: {fit.formula}; {method}; {df_name}; n = {fit.nobs} observations ({groups}); "
             f"{'REML criterion' if fit.reml else 'deviance'} {fit.criterion:.3f}; R2 marginal "
             f"{shares['marginal']:.3f}, conditional {shares['conditional']:.3f} (Nakagawa & Schielzeth 2013, "
             "Johnson 2014).", *fit.notes())
    fixed = fit.fixed_effects(ddf)
    display = pd.DataFrame({
        "Term": fixed.index, "Estimate": fixed["estimate"].map("{:.3f}".format),
        "SE": fixed["se"].map("{:.3f}".format), "df": fixed["df"].map("{:.1f}".format),
        "t": fixed["t"].map("{:.2f}".format), "p": fixed["p"].map("{:.3g}".format),
        "95% CI": [interval(lo, hi) for lo, hi in zip(fixed["ci_low"], fixed["ci_high"], strict=True)]})
    f_tests = f_tests or anova(fit, ddf=ddf)
    f_display = pd.DataFrame({
        "Term": f_tests.table.index, "F": f_tests.table["F"].map("{:.3f}".format),
        "num df": f_tests.table["num_df"].map("{:d}".format), "den df": f_tests.table["den_df"].map("{:.1f}".format),
        "p": f_tests.table["p"].map("{:.3g}".format)})
    vc = fit.varcorr
    vc_display = pd.DataFrame({
        "Group": vc["grp"], "Name": vc["var1"].fillna(""), "With": vc["var2"].fillna(""),
        "Variance / covariance": vc["vcov"].map("{:.3f}".format),
        "SD / correlation": vc["sdcor"].map(lambda v: "NaN" if pd.isna(v) else f"{v:.3f}")})
    simulated = fit.provenance.simulated
    return [Table("lmer_fixed_effects", f"Linear mixed model {fit.formula}: fixed effects ({source}).", fixed,
                  display.reset_index(drop=True), simulated, notes),
            Table("lmer_anova", f"Linear mixed model {fit.formula}: type III F tests ({source}).", f_tests.table,
                  f_display.reset_index(drop=True), simulated, notes),
            Table("lmer_varcorr", f"Linear mixed model {fit.formula}: variance components ({source}).",
                  vc.set_index(["grp", "var1", "var2"]), vc_display, simulated, notes)]


def formula_model(data: pd.DataFrame, formula: str, *, reml: bool = True, source: str = "data",
                  ddf: str = "satterthwaite") -> ModelProduct:
    """Fit ``formula`` to ``data``; its JSON (:meth:`LinearMixedFit.to_dict` with the ``ddf`` fixed
    effects, the type III F tests and R²) and tables.

    >>> from hlstudy.analyses.random_structure import model_data
    >>> from hlstudy.cohorts import load_ratings
    >>> product = formula_model(model_data(load_ratings()), "score ~ case + (1 | rater) + (1 | character)")
    >>> round(product.json["fixed"]["caseUppercase"]["df"], 3), [t.name for t in product.tables]
    (50.0, ['lmer_fixed_effects', 'lmer_anova', 'lmer_varcorr'])
    """
    fit = lmer(formula, data, reml=reml)
    f_tests, shares = anova(fit, ddf=ddf), r2(fit)
    payload = {"source": source, **fit.to_dict(), "ddf": ddf,
               "fixed": {str(k): {c: float(v) for c, v in row.items()} for k, row in fit.fixed_effects(ddf).iterrows()},
               "anova": f_tests.to_dict()["terms"], "r2": shares}
    return ModelProduct(fit, payload, lmer_tables(fit, source, ddf, f_tests, shares))
