"""Inference after the fit, for every model on the shared fitted interface
(:class:`hlstudy.models.fitted.MixedFit`): lmerTest's Satterthwaite df
(:mod:`~hlstudy.models.inference.satterthwaite`), pbkrtest's Kenward-Roger adjustment
(:mod:`~hlstudy.models.inference.kenward_roger`), type III F tests (:mod:`~hlstudy.models.inference.anova`),
comparisons of nested fits (:mod:`~hlstudy.models.inference.comparison`), estimated marginal means
(:mod:`~hlstudy.models.inference.emmeans`) and Nakagawa's R² (:mod:`~hlstudy.models.inference.r2`).
"""
