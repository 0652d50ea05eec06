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

from hlstudy.models.anova import AnovaTable, anova
from hlstudy.models.bounded import OrderedBetaModel
from hlstudy.models.clmm import CumulativeLinkMixedFit, clmm
from hlstudy.models.comparison import Comparison, LikelihoodRatio, compare, likelihood_ratio
from hlstudy.models.design import ModelError
from hlstudy.models.lmer import LinearMixedFit, lmer
from hlstudy.models.lmm import MixedModel, logit_scores
from hlstudy.models.mixed import FAMILIES, mixed_model
from hlstudy.models.ordbeta import OrderedBetaMixedFit, ordbeta
from hlstudy.models.ordinal import LikertModel, likert_model
from hlstudy.models.r2 import r2

__all__ = ["FAMILIES", "AnovaTable", "Comparison", "CumulativeLinkMixedFit", "LikelihoodRatio", "LikertModel",
           "LinearMixedFit", "MixedModel", "ModelError", "OrderedBetaMixedFit", "OrderedBetaModel", "anova", "clmm",
           "compare", "likelihood_ratio", "likert_model", "lmer", "logit_scores", "mixed_model", "ordbeta", "r2"]
