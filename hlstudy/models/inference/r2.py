"""Marginal and conditional R² of a linear mixed model: Nakagawa & Schielzeth (2013), "A general
and simple method for obtaining R² from generalized linear mixed-effects models", Methods Ecol
Evol 4(2), with Johnson's (2014) extension to random slopes, Methods Ecol Evol 5(9) - the
values of performance's ``r2_nakagawa``.

    R²_marginal    = s²_f / (s²_f + s²_r + s²_e)
    R²_conditional = (s²_f + s²_r) / (s²_f + s²_r + s²_e)

with s²_f the variance of the fixed-effect predictions X beta (n - 1 in the denominator),
s²_e the residual variance, and s²_r = sum over random terms of tr(Sigma_t Z_t'Z_t) / n, Z_t the
term's columns of the fixed-effect design (Johnson: the mean over observations of z' Sigma z;
a random slope whose column is not a fixed effect is left out, as performance leaves it).

A singular fit (a variance parameter theta below 1e-5, performance's tolerance) has no
conditional R² (NA, with the reason), and its marginal R² leaves the random variances out,
s²_f / (s²_f + s²_e), as performance 0.10 computes it.  R² of a model without a residual
variance (an ordinal or ordered beta fit) is refused with the reason: performance has none for
``clmm``, and the latent-scale variance of ``glmmTMB``'s ordered beta is not defined.

A binomial :func:`hlstudy.glmer` fit takes its link's distribution variance as s²_e (pi^2 / 3 for
logit, 1 for probit, pi^2 / 6 for cloglog); a Poisson fit the lognormal approximation
log(1 + 1 / mu) with mu from the null model (:func:`poisson_variance`), as performance does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hlstudy.models.design import ModelError
from hlstudy.models.lmer import LinearMixedFit
from hlstudy.results import Result

#: performance's ``r2_nakagawa(tolerance = 1e-5)``: a theta below it makes the fit singular.
SINGULAR_TOLERANCE = 1e-5
#: The latent scale's distribution variance of a binomial model by its link (Nakagawa et al. 2017):
#: the logistic's pi^2 / 3, the normal's 1, the Gumbel's pi^2 / 6.
DISTRIBUTION_VARIANCE = {"logit": np.pi ** 2 / 3, "probit": 1.0, "cloglog": np.pi ** 2 / 6}


@dataclass(frozen=True, repr=False)
class NakagawaR2(Result):
    """Marginal and conditional R² (read like a dict: ``r["marginal"]``); ``note`` says why the
    conditional one is NA when it is."""

    marginal: float
    conditional: float
    note: str = ""

    def __getitem__(self, key: str) -> float:
        return {"marginal": self.marginal, "conditional": self.conditional}[key]

    def keys(self) -> list[str]:
        """``["marginal", "conditional"]``, as a dict's."""
        return ["marginal", "conditional"]

    def items(self) -> list[tuple[str, float]]:
        """The two R² as a dict's items."""
        return [(k, self[k]) for k in self.keys()]

    def to_dict(self) -> dict:
        """The two R² (NaN when not defined) and the note."""
        return {"marginal": self.marginal, "conditional": self.conditional, "note": self.note}

    def display(self) -> str:
        """As performance prints ``r2_nakagawa``."""
        def shown(v: float) -> str:
            return "NA" if np.isnan(v) else f"{v:.3f}"

        lines = ["# R2 for Mixed Models", "", f"  Conditional R2: {shown(self.conditional)}",
                 f"     Marginal R2: {shown(self.marginal)}"]
        return "\n".join(lines + ([f"note: {self.note}"] if self.note else []))


def r2(fit: object) -> NakagawaR2:
    """Marginal and conditional R² of ``fit`` (see the module docstring).

    >>> import pandas as pd, hlstudy as hl
    >>> d = pd.read_csv("tests/R/lme4_data/sleepstudy.csv")
    >>> {k: round(v, 4) for k, v in r2(hl.lmer("Reaction ~ Days + (Days | Subject)", d)).items()}
    {'marginal': 0.2787, 'conditional': 0.7992}
    """
    from hlstudy.models.frame import term_covariance
    from hlstudy.models.glmer import GeneralizedLinearMixedFit

    if isinstance(fit, GeneralizedLinearMixedFit):
        residual = (DISTRIBUTION_VARIANCE[fit.link] if fit.family_name == "binomial" else poisson_variance(fit))
        beta, theta = fit.fit.beta, fit.fit.theta
        lower = np.array([c == 0 for g in fit.model.factors for c in _lower_flags(g.block.template)])
    elif isinstance(fit, LinearMixedFit):
        beta, theta, residual, lower = fit.beta, fit.theta, fit.sigma ** 2, fit.model.lower == 0
    else:
        kind = type(fit).__name__
        raise ModelError(f"R² (Nakagawa) is defined here for linear and binomial mixed models (hl.lmer, hl.glmer), "
                         f"not a {kind}: an ordinal or ordered beta model has no residual variance on the response's "
                         "scale, and performance's r2_nakagawa has no answer for clmm either; report the variance "
                         "components and the AIC")
    x = fit.model.x
    fixed = float(np.var(x.to_numpy(dtype=float) @ beta, ddof=1))
    random = 0.0
    for term in fit.model.layout:
        keep = [i for i, c in enumerate(term.columns) if c in x.columns]
        if not keep:
            continue
        cov = term_covariance(term, theta)[np.ix_(keep, keep)]
        if isinstance(fit, LinearMixedFit):
            cov = cov * fit.sigma ** 2   # lmer's theta is relative to the residual SD
        z = x[[term.columns[i] for i in keep]].to_numpy(dtype=float)
        random += float(np.einsum("ij,jk,ik->", z, cov, z)) / len(z)
    if np.any(np.abs(theta[lower]) < SINGULAR_TOLERANCE):
        return NakagawaR2(fixed / (fixed + residual), float("nan"),
                          "the fit is singular (a random-effect variance is zero), so the random effects' variance "
                          "is not estimable: conditional R² not defined, marginal R² without the random variances "
                          "(performance's r2_nakagawa)")
    total = fixed + random + residual
    return NakagawaR2(fixed / total, (fixed + random) / total)


def poisson_variance(fit) -> float:
    """The observation-level variance of a Poisson fit on the log scale, performance's (insight 0.19)
    lognormal approximation: log(1 + 1 / mu), mu = exp(intercept) of the null model - the same
    random terms and offsets, no fixed effect but the intercept - fitted to the same rows."""
    from hlstudy.models.glmer import glmer

    f = fit.model.formula
    rhs = " + ".join(["1", *f.offsets, *(r.label for r in f.random)])
    null = glmer(f"`{f.response}` ~ {rhs}", fit.model.frame, family="poisson",
                 weights=None if np.all(fit.family.weights == 1) else fit.family.weights)
    return float(np.log1p(1.0 / np.exp(null.fit.beta[0])))


def _lower_flags(template: np.ndarray) -> list[int]:
    """0 for each theta entry of ``template`` on its diagonal (a standard deviation), 1 below it."""
    flags = {}
    for i in range(template.shape[0]):
        for j in range(template.shape[1]):
            if template[i, j] >= 0:
                flags[int(template[i, j])] = 0 if i == j else 1
    return [flags[k] for k in sorted(flags)]
