"""One entry point for the mixed models of a response with crossed grouping factors, by column
names: :func:`mixed_model` writes the lme4 formula ``dv ~ fixed + (1 | g1) + (1 | g2) ...`` and
fits it by the response family's engine - ``"gaussian"``, :func:`hlstudy.lmer` (lmerTest's REML
and Satterthwaite inference), or ``"ordbeta"``, :func:`hlstudy.ordbeta` (glmmTMB's ordered beta
family for a bounded slider).  Both return a fit on the shared interface
(:class:`hlstudy.models.fitted.MixedFit`).
"""

from __future__ import annotations

import pandas as pd

from hlstudy.models.design import ModelError, quote_name
from hlstudy.models.fitted import FAMILIES
from hlstudy.models.lmer import LinearMixedFit, lmer
from hlstudy.models.ordbeta import OrderedBetaMixedFit, ordbeta
from hlstudy.scale import SCORE_BOUNDS

__all__ = ["FAMILIES", "mixed_formula", "mixed_model"]


def _term(term: str) -> str:
    return ":".join(quote_name(part.strip()) for part in str(term).split(":"))


def mixed_formula(dv: str, fixed: list[str] | tuple[str, ...], groups: tuple[str, ...]) -> str:
    """The lme4 formula of :func:`mixed_model`.

    >>> mixed_formula("score", ["case", "case:cohort"], ("rater_key", "char_id"))
    'score ~ case + case:cohort + (1 | rater_key) + (1 | char_id)'
    """
    rhs = " + ".join(_term(t) for t in fixed) if fixed else "1"
    return f"{quote_name(dv)} ~ {rhs} + " + " + ".join(f"(1 | {_term(g)})" for g in groups)


def mixed_model(data: pd.DataFrame, *, dv: str = "score", fixed: list[str] | tuple[str, ...] = ("case",),
                groups: tuple[str, ...] = ("rater_key", "char_id"), reml: bool = True, family: str = "gaussian",
                bounds: tuple[float, float] = SCORE_BOUNDS) -> LinearMixedFit | OrderedBetaMixedFit:
    """Fit ``dv ~ fixed + (1 | groups[0]) + (1 | groups[1]) ...``, crossed random intercepts.

    ``family="gaussian"`` (default): a linear mixed model by REML (``reml``) with lmerTest's
    Satterthwaite inference, :func:`hlstudy.lmer` (R: ``lmerTest::lmer``).  ``family="ordbeta"``:
    the ordered beta model for a bounded slider with piles at its ``bounds``, by ML with the
    Laplace approximation, :func:`hlstudy.ordbeta` (R: ``glmmTMB(..., family = ordbeta)``).
    The defaults read the frame :func:`hlstudy.load_ratings` returns.

    Parameters
    ----------
    data : DataFrame
        One row per observation.
    dv : str
        The response column.
    fixed : list of str
        Fixed-effect terms: columns (numeric as is, others as factors in treatment coding,
        named as R names them) or interactions ``a:b``; an intercept is always included.
    groups : tuple of str
        The crossed grouping columns (``a:b`` for an interaction, as in lme4).
    reml : bool
        REML (default) or maximum likelihood (Gaussian family; ordbeta is always ML).
    family : {"gaussian", "ordbeta"}
    bounds : (float, float)
        The scale's ends for ``family="ordbeta"`` (default 0-100).

    Returns
    -------
    LinearMixedFit or OrderedBetaMixedFit
        ``.fixed``, ``.varcorr``, ``.summary()`` and the family's own parts.

    Raises
    ------
    ModelError
        No variation, fewer than two levels of a group, a missing column, a score outside
        the bounds (ordbeta), an unknown family.

    Examples
    --------
    >>> import hlstudy as hl
    >>> m = hl.mixed_model(hl.load_ratings())
    >>> m.formula, m.fixed.loc["caseUppercase", ["estimate", "df"]].round(3).tolist()
    ('score ~ case + (1 | rater_key) + (1 | char_id)', [1.035, 50.0])
    """
    if family not in FAMILIES:
        raise ModelError(f"unknown family {family!r}: choose one of {', '.join(FAMILIES)}")
    if not isinstance(data, pd.DataFrame):
        raise ModelError(f"the data must be a pandas DataFrame, not {type(data).__name__}")
    for column in (dv, *(part.strip() for g in groups for part in str(g).split(":"))):
        if column not in data.columns:
            raise ModelError(f"no column {column!r} in the data (columns: {', '.join(map(str, data.columns))})")
    for term in fixed:
        for part in (p.strip() for p in str(term).split(":")):
            if part not in data.columns:
                raise ModelError(f"unknown fixed-effect term {part!r}: no such column "
                                 f"(columns: {', '.join(map(str, data.columns))})")
    formula = mixed_formula(dv, list(fixed), tuple(groups))
    if family == "ordbeta":
        return ordbeta(formula, data, bounds=bounds)
    return lmer(formula, data, reml=reml)
