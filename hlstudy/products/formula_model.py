"""A model the user writes (``hlstudy model --formula ...``, ``hlstudy likert --formula ...``):
any lme4 formula fitted to the cohorts' ratings or answers or to a table of the user's, as JSON
and tables: :func:`formula_model` (:func:`hlstudy.lmer`: fixed effects with Satterthwaite or
Kenward-Roger t tests, the type III F tests, the variance components, Nakagawa's R² in the
notes), :func:`ordbeta_formula_model` (:func:`hlstudy.ordbeta`: fixed effects, AMEs in points,
random effects) and :func:`clmm_formula_model` (:func:`hlstudy.clmm`: thresholds and
coefficients, random effects).  A coefficient that cannot be estimated reads "not estimable"."""

from __future__ import annotations

import pandas as pd

from hlstudy.display import counted
from hlstudy.models.clmm import clmm
from hlstudy.models.glmer import glmer
from hlstudy.models.inference.anova import AnovaTable, anova
from hlstudy.models.inference.r2 import NakagawaR2, r2
from hlstudy.models.lmer import LinearMixedFit, lmer
from hlstudy.models.ordbeta import ordbeta
from hlstudy.products.model import ModelProduct
from hlstudy.tables import Table, interval


def groups_text(ngroups: dict[str, int]) -> str:
    """The grouping factors with their numbers of levels, as lme4's ``Number of obs`` line names them.

    >>> groups_text({"character": 52, "rater": 21})
    'character, 52; rater, 21'
    """
    return "; ".join(f"{g}, {n}" for g, n in ngroups.items())


def lmer_tables(fit: LinearMixedFit, source: str, ddf: str = "satterthwaite", f_tests: AnovaTable | None = None,
                shares: NakagawaR2 | None = None) -> list[Table]:
    """The fixed effects, the F tests and the variance components of ``fit`` as tables (named
    ``lmer_fixed_effects``, ``lmer_anova``, ``lmer_varcorr``), the fit's notes (dropped rows, a
    singular fit) and R² under them."""
    method = "REML" if fit.reml else "maximum likelihood"
    groups = groups_text(fit.ngroups)
    shares = shares or r2(fit)
    df_name = "Satterthwaite df (lmerTest's method)" if ddf == "satterthwaite" else \
        "Kenward-Roger adjusted SEs and df (pbkrtest's method)"
    notes = (f"Model: {fit.formula}; {method}; {df_name}; n = {fit.nobs} observations, groups: {groups}; "
             f"{'REML criterion' if fit.reml else 'deviance'} {fit.criterion:.3f}; R2 marginal "
             f"{shares['marginal']:.3f}, conditional "
             f"{'not defined (singular fit)' if shares.note else format(shares['conditional'], '.3f')} (Nakagawa & "
             "Schielzeth 2013, "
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
    vc_display = varcorr_display(vc)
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

    >>> from hlstudy.cohorts.study import model_data
    >>> from hlstudy.cohorts import load_ratings
    >>> product = formula_model(model_data(load_ratings()), "score ~ case + (1 | rater) + (1 | character)")
    >>> round(product.json["fixed"]["caseUppercase"]["df"], 3), [t.name for t in product.tables]
    (50.0, ['lmer_fixed_effects', 'lmer_anova', 'lmer_varcorr'])
    """
    fit = lmer(formula, data, reml=reml)
    f_tests, shares = anova(fit, ddf=ddf), r2(fit)
    payload = {"source": source, **fit.to_dict(), "ddf": ddf,
               "fixed": {str(k): {c: float(v) for c, v in row.items()} for k, row in fit.fixed_effects(ddf).iterrows()},
               "anova": f_tests.to_dict()["terms"], "r2": shares.to_dict()}
    return ModelProduct(fit, payload, lmer_tables(fit, source, ddf, f_tests, shares))


NOT_ESTIMABLE = "not estimable"


def wald_display(table: pd.DataFrame) -> pd.DataFrame:
    """A Wald table (:func:`hlstudy.models.glmm.wald_table`) as printed cells: a coefficient that
    cannot be estimated reads "not estimable" in its estimate cell, the rest of its row empty."""
    rows = []
    for term, r in table.iterrows():
        if not r.estimable:
            rows.append({"Term": term, "Estimate": NOT_ESTIMABLE, "SE": "", "z": "", "p": "", "95% CI": ""})
            continue
        rows.append({"Term": term, "Estimate": f"{r.estimate:.3f}", "SE": f"{r.se:.3f}", "z": f"{r.z:.2f}",
                     "p": f"{r.p:.3g}", "95% CI": interval(r.estimate - 1.959964 * r.se, r.estimate + 1.959964 * r.se)})
    return pd.DataFrame(rows)


def varcorr_display(vc: pd.DataFrame) -> pd.DataFrame:
    """Variance components as printed cells."""
    return pd.DataFrame({
        "Group": vc["grp"], "Name": vc["var1"].fillna(""), "With": vc["var2"].fillna(""),
        "Variance / covariance": vc["vcov"].map("{:.3f}".format),
        "SD / correlation": vc["sdcor"].map(lambda v: "NaN" if pd.isna(v) else f"{v:.3f}")})


def approximation_text(nagq: int) -> str:
    """How a Laplace-engine fit integrated its random effects, for a table's note.

    >>> approximation_text(1), approximation_text(10)
    ('Laplace approximation', 'adaptive Gauss-Hermite quadrature, 10 nodes')
    """
    return "Laplace approximation" if nagq <= 1 else f"adaptive Gauss-Hermite quadrature, {nagq} nodes"


def random_effects_table(name: str, model: str, fit, source: str, notes: tuple[str, ...]) -> Table:
    """A Laplace-engine fit's random effects (``VarCorr``) as the table ``name``; ``model`` names
    the kind of model in the caption."""
    vc = fit.varcorr
    return Table(name, f"{model} {fit.formula}: random effects ({source}).", vc.set_index(["grp", "var1", "var2"]),
                 varcorr_display(vc), fit.provenance.simulated, notes)


def ordbeta_formula_model(data: pd.DataFrame, formula: str, *, source: str = "data",
                          bounds: tuple[float, float] = (0.0, 100.0)) -> ModelProduct:
    """Fit ``formula`` as an ordered beta mixed model (:func:`hlstudy.ordbeta`); its JSON and three
    tables (``ordbeta_fixed_effects``, ``ordbeta_ame``, ``ordbeta_varcorr``).

    >>> from hlstudy.cohorts.study import model_data
    >>> from hlstudy.cohorts import load_ratings
    >>> product = ordbeta_formula_model(model_data(load_ratings()), "score ~ case + (1 | rater) + (1 | character)")
    >>> [t.name for t in product.tables]
    ['ordbeta_fixed_effects', 'ordbeta_ame', 'ordbeta_varcorr']
    """
    fit = ordbeta(formula, data, bounds=bounds)
    lo, hi = fit.bounds
    k1, k2 = fit.cutpoints
    groups = groups_text(fit.ngroups)
    notes = (f"Model: {fit.formula}, family ordered beta (glmmTMB's ordbeta), bounds {lo:g}-{hi:g}; Laplace "
             f"approximation; n = {fit.nobs}, groups: {groups}; {counted(fit.n_at_bounds[0], 'score')} at {lo:g}, "
             f"{fit.n_at_bounds[1]} at {hi:g}; phi {fit.phi:.3f}; cutpoints {k1:.3f}, {k2:.3f}; logLik "
             f"{fit.loglik:.3f}. Coefficients on the logit scale, Wald z tests; AMEs in points at the fitted "
             "random effects (delta-method 95% CI).", *fit.notes())
    ame = fit.ame
    ame_display = pd.DataFrame({
        "Term": ame.index, "AME (points)": ame["estimate"].map("{:.3f}".format),
        "SE": ame["se"].map("{:.3f}".format),
        "95% CI": [interval(lo_, hi_) for lo_, hi_ in zip(ame["ci_low"], ame["ci_high"], strict=True)]})
    simulated = fit.provenance.simulated
    tables = [Table("ordbeta_fixed_effects", f"Ordered beta mixed model {fit.formula}: fixed effects ({source}).",
                    fit.fixed, wald_display(fit.fixed), simulated, notes),
              Table("ordbeta_ame", f"Ordered beta mixed model {fit.formula}: average marginal effects ({source}).",
                    ame, ame_display.reset_index(drop=True), simulated, notes),
              random_effects_table("ordbeta_varcorr", "Ordered beta mixed model", fit, source, notes)]
    return ModelProduct(fit, {"source": source, **fit.to_dict()}, tables)


def clmm_formula_model(data: pd.DataFrame, formula: str, *, source: str = "data", link: str = "logit",
                       threshold: str = "flexible", nagq: int = 1) -> ModelProduct:
    """Fit ``formula`` as a cumulative link mixed model (:func:`hlstudy.clmm`); its JSON and two
    tables (``clmm_coefficients``, ``clmm_varcorr``).

    >>> from hlstudy.cohorts import load_questionnaires
    >>> product = clmm_formula_model(load_questionnaires(), "score ~ item + (1 | rater)")
    >>> [t.name for t in product.tables]
    ['clmm_coefficients', 'clmm_varcorr']
    """
    fit = clmm(formula, data, link=link, threshold=threshold, nagq=nagq)
    notes = (f"Model: {fit.formula}, cumulative {link} link, {threshold} thresholds (ordinal::clmm); "
             f"{approximation_text(nagq)}; n = {fit.nobs}, groups: {groups_text(fit.ngroups)}; logLik "
             f"{fit.loglik:.3f}, AIC {fit.aic:.2f}. A positive coefficient means higher answers; Wald z tests.",
             *fit.notes())
    return ModelProduct(fit, {"source": source, **fit.to_dict()}, [
        Table("clmm_coefficients", f"Cumulative link mixed model {fit.formula}: thresholds and coefficients "
              f"({source}).", fit.coefficients, wald_display(fit.coefficients), fit.provenance.simulated, notes),
        random_effects_table("clmm_varcorr", "Cumulative link mixed model", fit, source, notes)])


def glmer_formula_model(data: pd.DataFrame, formula: str, *, source: str = "data", family: str = "binomial",
                        link: str | None = None, nagq: int = 1, weights: str | None = None) -> ModelProduct:
    """Fit ``formula`` as a generalised linear mixed model (:func:`hlstudy.glmer`); its JSON and two
    tables (``glmer_fixed_effects``, ``glmer_varcorr``).

    >>> import pandas as pd
    >>> cbpp = pd.read_csv("tests/R/lme4_data/cbpp.csv", dtype={"period": str, "herd": str})
    >>> product = glmer_formula_model(cbpp, "cbind(incidence, size - incidence) ~ period + (1 | herd)")
    >>> [t.name for t in product.tables], product.tables[0].display["Estimate"].tolist()[:2]
    (['glmer_fixed_effects', 'glmer_varcorr'], ['-1.399', '-0.992'])
    """
    fit = glmer(formula, data, family=family, link=link, nagq=nagq, weights=weights)
    notes = (f"Model: {fit.formula}, family {fit.family_name} ({fit.link} link; lme4's glmer); "
             f"{approximation_text(nagq)}; n = {fit.nobs}, groups: {groups_text(fit.ngroups)}; logLik "
             f"{fit.loglik:.3f}, AIC {fit.aic:.2f}. Coefficients on the link scale, Wald z tests.", *fit.notes())
    return ModelProduct(fit, {"source": source, **fit.to_dict()}, [
        Table("glmer_fixed_effects", f"Generalised linear mixed model {fit.formula}: fixed effects ({source}).",
              fit.fixed, wald_display(fit.fixed), fit.provenance.simulated, notes),
        random_effects_table("glmer_varcorr", "Generalised linear mixed model", fit, source, notes)])
