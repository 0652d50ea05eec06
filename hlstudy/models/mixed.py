"""One entry point for the mixed models of a response with two crossed grouping factors.

:func:`mixed_model` dispatches on the response family: ``"gaussian"``, the linear mixed
model (:mod:`hlstudy.models.lmm`, lmerTest's REML and Satterthwaite inference), or
``"ordbeta"``, the ordered beta model of a bounded slider (:mod:`hlstudy.models.bounded`,
glmmTMB's family).  Both results share :class:`hlstudy.results.Result`'s interface.
"""

from __future__ import annotations

import pandas as pd

from hlstudy.models.bounded import OrderedBetaModel, ordered_beta_model
from hlstudy.models.design import ModelError
from hlstudy.models.lmm import MixedModel, linear_mixed_model
from hlstudy.scale import SCORE_BOUNDS

#: The response families :func:`mixed_model` fits.
FAMILIES = ("gaussian", "ordbeta")


def mixed_model(data: pd.DataFrame, *, dv: str = "score", fixed: list[str] | tuple[str, ...] = ("case",),
                groups: tuple[str, str] = ("rater", "character"), reml: bool = True,
                labels: tuple[str, str] | None = None, family: str = "gaussian",
                bounds: tuple[float, float] = SCORE_BOUNDS) -> MixedModel | OrderedBetaModel:
    """Fit ``dv ~ fixed + (1 | groups[0]) + (1 | groups[1])``, crossed random intercepts.

    ``family="gaussian"`` (default): a linear mixed model by REML (``reml``) with lmerTest's
    Satterthwaite inference, :func:`hlstudy.models.lmm.linear_mixed_model` (R:
    ``lmerTest::lmer``).  ``family="ordbeta"``: the ordered beta model for a bounded slider
    with piles at its ``bounds``, by ML with the Laplace approximation,
    :func:`hlstudy.models.bounded.ordered_beta_model` (R: ``glmmTMB(..., family = ordbeta)``).

    Parameters
    ----------
    data : DataFrame
        One row per observation.
    dv : str
        The response column.
    fixed : list of str
        Fixed-effect terms: columns (numeric as is, others as factors in treatment coding,
        named as R names them) or interactions ``a:b``; an intercept is always included.
    groups : (str, str)
        The two crossed grouping columns (e.g. raters and characters).
    reml : bool
        REML (default) or maximum likelihood (Gaussian family; ordbeta is always ML).
    labels : (str, str), optional
        Names of the two variance components in the fit (default: ``groups``).
    family : {"gaussian", "ordbeta"}
    bounds : (float, float)
        The scale's ends for ``family="ordbeta"`` (default 0-100).

    Returns
    -------
    MixedModel or OrderedBetaModel
        ``.fixed``, ``.summary()`` and the family's own parts (``.variances`` and
        ``.criterion``; ``.ame``, ``.cutpoints``, ``.phi``, ``.loglik``).

    Raises
    ------
    ModelError
        No variation, fewer than two levels of a group, a term that does not vary, a missing
        column or covariate value, a score outside the bounds (ordbeta), an unknown family.

    Examples
    --------
    >>> import hlstudy as hl
    >>> m = hl.mixed_model(hl.load_ratings(), dv="score", fixed=["case"], groups=("rater", "char_id"))
    >>> m.fixed.loc["caseUppercase", ["estimate", "df"]].round(3).tolist()
    [1.035, 50.0]
    """
    if family == "gaussian":
        return linear_mixed_model(data, dv=dv, fixed=fixed, groups=groups, reml=reml, labels=labels)
    if family == "ordbeta":
        return ordered_beta_model(data, dv=dv, fixed=fixed, groups=groups, bounds=bounds)
    raise ModelError(f"unknown family {family!r}: choose one of {', '.join(FAMILIES)}")
