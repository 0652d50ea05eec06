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
"""

from __future__ import annotations

import numpy as np

from hlstudy.models.lmer import LinearMixedFit


def r2(fit: LinearMixedFit) -> dict[str, float]:
    """``{"marginal": ..., "conditional": ...}`` for ``fit`` (see the module docstring).

    >>> import pandas as pd, hlstudy as hl
    >>> d = pd.read_csv("tests/R/lme4_data/sleepstudy.csv")
    >>> {k: round(v, 4) for k, v in r2(hl.lmer("Reaction ~ Days + (Days | Subject)", d)).items()}
    {'marginal': 0.2787, 'conditional': 0.7992}
    """
    x = fit.model.x
    fixed = float(np.var(x.to_numpy(dtype=float) @ fit.beta, ddof=1))
    random = 0.0
    for term in fit.model.layout:
        keep = [i for i, c in enumerate(term.columns) if c in x.columns]
        if not keep:
            continue
        cov = fit.term_covariance(term)[np.ix_(keep, keep)]
        z = x[[term.columns[i] for i in keep]].to_numpy(dtype=float)
        random += float(np.einsum("ij,jk,ik->", z, cov, z)) / len(z)
    total = fixed + random + fit.sigma**2
    return {"marginal": fixed / total, "conditional": (fixed + random) / total}
