"""Mixed-effects models, along lme4's stages (frames in, fitted result objects out; no file read
or written):

1. :mod:`~hlstudy.models.formula` - the formula (lme4's language) parsed;
2. :mod:`~hlstudy.models.frame` - the model frame (``lFormula``): rows, response, the fixed
   design in R's coding (:mod:`~hlstudy.models.design`), the random terms and theta;
3. :mod:`~hlstudy.models.blocks` - the random effects by grouping factor and the one blocked
   Cholesky factorisation;
4. the objective: :mod:`~hlstudy.models.pls` (the linear model's profiled REML criterion and its
   exact gradient), :mod:`~hlstudy.models.laplace` (the Laplace / adaptive Gauss-Hermite
   likelihood of a family: :mod:`~hlstudy.models.clmm`'s cumulative link,
   :mod:`~hlstudy.models.ordbeta`'s ordered beta);
5. :mod:`~hlstudy.models.optimise` - the one optimiser driver (L-BFGS-B, then Newton steps on the
   exact gradient) and its summary;
6. the fit: :mod:`~hlstudy.models.fitted` (the interface every fit shares),
   :mod:`~hlstudy.models.lmer` (:func:`lmer`), :mod:`~hlstudy.models.clmm` (:func:`clmm`),
   :mod:`~hlstudy.models.ordbeta` (:func:`ordbeta`), :mod:`~hlstudy.models.mixed`
   (:func:`mixed_model`, a formula by column names);
7. :mod:`~hlstudy.models.inference` - Satterthwaite, Kenward-Roger, F tests, comparisons,
   marginal means, R².

Beside them :mod:`~hlstudy.models.balanced` (REML in closed form for complete balanced cohorts,
for power) and :mod:`~hlstudy.models.reliability` (the six ICC forms).  The study's own use of
them (its formulas, its sensitivity models, the Likert model, power) is :mod:`hlstudy.analyses`.

The fits are reached through the public API (``hl.lmer``, ``hl.clmm``, ``hl.ordbeta``,
``hl.mixed_model``) or their modules; this package imports none of the engines, so that a
program that fits one does not load the others.
"""

from hlstudy.models.design import ModelError
from hlstudy.models.fitted import MixedFit

__all__ = ["MixedFit", "ModelError"]
