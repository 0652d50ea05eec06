"""Mixed-effects model engines: frames in, fitted result objects out (no file read or written).

- :mod:`~hlstudy.models.mixed`: :func:`mixed_model`, the entry point by response family;
- :mod:`~hlstudy.models.lmer`: :func:`lmer`, any linear mixed model in lme4's formula language
  (:mod:`~hlstudy.models.formula` parses it, :mod:`~hlstudy.models.pls` is its engine);
- :mod:`~hlstudy.models.anova`: F tests of a fit's terms;
- :mod:`~hlstudy.models.comparison`: likelihood-ratio (and bootstrap) comparisons of fits;
- :mod:`~hlstudy.models.r2`: Nakagawa's marginal and conditional R²;
- :mod:`~hlstudy.models.kenward_roger`: pbkrtest's adjusted covariance and df;
- :mod:`~hlstudy.models.emmeans`: estimated marginal means and their contrasts;
- :mod:`~hlstudy.models.lmm`: the crossed-intercept model's result (:class:`MixedModel`);
- :mod:`~hlstudy.models.crossed`: the crossed random-intercept REML engine;
- :mod:`~hlstudy.models.inference`: Satterthwaite df, parametric bootstrap;
- :mod:`~hlstudy.models.design`: design matrices with R's term names;
- :mod:`~hlstudy.models.clmm`: :func:`clmm`, cumulative link mixed models in lme4's formula language;
- :mod:`~hlstudy.models.ordbeta`: :func:`ordbeta`, the ordered beta mixed model (any formula) and its
  observation model; :mod:`~hlstudy.models.bounded`: the study's crossed ordered beta model and AMEs;
- :mod:`~hlstudy.models.laplace`: the Laplace / adaptive Gauss-Hermite engine both are fitted by;
- :mod:`~hlstudy.models.glmm`: what those formula models share (VarCorr, Wald tables, notes);
- :mod:`~hlstudy.models.ordinal`: the study's Likert model, ``answer ~ item + (1 | rater)`` by clmm;
- :mod:`~hlstudy.models.reliability`: the six intraclass correlations (psych's).

The study's own use of them (its terms, its sensitivity models, power) is :mod:`hlstudy.analyses`.
"""

from __future__ import annotations

import importlib

# Each name is imported from its module on first use (PEP 562), so that importing one engine
# (``hlstudy.models.crossed`` for a crossed fit) does not import every other one with scipy.stats.
_EXPORTS: dict[str, str] = {
    "AnovaTable": "anova", "anova": "anova", "OrderedBetaModel": "bounded",
    "CumulativeLinkMixedFit": "clmm", "clmm": "clmm",
    "Comparison": "comparison", "LikelihoodRatio": "comparison", "compare": "comparison",
    "likelihood_ratio": "comparison", "ModelError": "design", "LinearMixedFit": "lmer", "lmer": "lmer",
    "MixedModel": "lmm", "logit_scores": "lmm", "FAMILIES": "mixed", "mixed_model": "mixed",
    "OrderedBetaMixedFit": "ordbeta", "ordbeta": "ordbeta", "LikertModel": "ordinal", "likert_model": "ordinal",
    "r2": "r2",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> object:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
