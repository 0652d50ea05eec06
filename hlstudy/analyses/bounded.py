"""The study's bounded-slider sensitivity analysis: the ordered beta model on the rating model's
own formula, and the three models of the ratings side by side in points.

:func:`fit_ordered_beta` fits :func:`hlstudy.ordbeta` to the formula of the reported rating
model (:func:`hlstudy.analyses.rating_model.fit_rating_model`), the same fixed and random terms.
:func:`compare_models` puts the Gaussian model, the logit model after Smithson & Verkuilen's
squeeze and the ordered beta model on the same terms, in points: the Gaussian model's
coefficients; the other two models' average marginal effects (AME) on the score scale - the
mean over the ratings of the expected-score difference (a factor level against the reference)
or of its derivative (a numeric term), conditional on the fitted random effects, as
``marginaleffects::avg_comparisons`` / ``avg_slopes`` compute them, with delta-method 95 %
intervals.  :func:`implied_scores` draws the score distribution each fitted model implies (for
the ``model_fit_distribution`` figure).  Everything here computes on frames; nothing is written.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd
from scipy import special

from hlstudy.analyses.rating_model import ModelResult
from hlstudy.cohorts.study import model_data
from hlstudy.models.glmm import average_effects, counterfactual_designs
from hlstudy.models.lmer import LinearMixedFit
from hlstudy.models.ordbeta import OrderedBetaMixedFit, ordbeta, simulate_ordered_beta

__all__ = ["IMPLIED_SEED", "compare_models", "fit_ordered_beta", "implied_scores"]

#: Seed of the draws behind the implied-distribution figure.
IMPLIED_SEED = 20261215


def fit_ordered_beta(ratings: pd.DataFrame, result: ModelResult) -> OrderedBetaMixedFit:
    """The ordered beta model of the rating model's formula (its fixed terms and random part,
    ``(1 | character:cohort)`` and slopes included) on the same ratings.

    >>> import hlstudy as hl
    >>> from hlstudy.analyses.rating_model import fit_rating_model
    >>> r = hl.load_ratings()
    >>> fit_ordered_beta(r, fit_rating_model(r)).formula
    'score ~ case + (1 | rater) + (1 | character)'
    """
    return ordbeta(result.formula, model_data(ratings))


def _squeeze_undone(logit: LinearMixedFit, offset: np.ndarray, width: float) -> tuple[Callable, Callable]:
    """The logit model's expected score in points (Smithson & Verkuilen's squeeze undone) and its
    derivative in the linear predictor."""
    n = logit.nobs

    def expected(values: np.ndarray, design: np.ndarray) -> np.ndarray:
        p = special.expit(design @ values + offset)
        return width * (p * n - 0.5) / (n - 1)

    def derivative(values: np.ndarray, design: np.ndarray) -> np.ndarray:
        p = special.expit(design @ values + offset)
        return width * n / (n - 1) * p * (1 - p)

    return expected, derivative


def compare_models(gaussian: LinearMixedFit, logit: LinearMixedFit | None, bounded: OrderedBetaMixedFit
                   ) -> pd.DataFrame:
    """The three models' conclusions on the same terms, in points.

    Returns one row per (model, term): ``estimate``, ``ci_low``, ``ci_high`` (95 %), ``p``
    (Satterthwaite t for the linear models, Wald z for the ordered beta model).

    >>> import hlstudy as hl
    >>> from hlstudy.analyses.rating_model import fit_rating_model
    >>> r = hl.load_ratings()
    >>> res = fit_rating_model(r)
    >>> compare_models(res.model, res.logit_model, fit_ordered_beta(r, res))[["model", "term"]].values.tolist()
    [['Gaussian', 'caseUppercase'], ['logit squeeze', 'caseUppercase'], ['ordered beta', 'caseUppercase']]
    """
    lo, hi = bounded.bounds
    terms = list(bounded.ame.index)
    rows = []
    fixed = gaussian.fixed
    for term in terms:
        if term in fixed.index:
            r = fixed.loc[term]
            rows.append({"model": "Gaussian", "term": term, "estimate": r.estimate, "ci_low": r.ci_low,
                         "ci_high": r.ci_high, "p": r.p})
    if logit is not None:
        x = logit.model.x.to_numpy(dtype=float)
        offset = logit.fitted - x @ logit.beta                      # Z b: the fitted random effects
        effects = average_effects(counterfactual_designs(logit.model), logit.beta, logit.cov_beta,
                                  *_squeeze_undone(logit, offset, hi - lo))
        logit_fixed = logit.fixed
        for term in terms:
            if term in effects.index:
                r = effects.loc[term]
                rows.append({"model": "logit squeeze", "term": term, "estimate": r.estimate, "ci_low": r.ci_low,
                             "ci_high": r.ci_high, "p": logit_fixed.loc[term, "p"]})
    bounded_fixed = bounded.fixed
    for term in terms:
        r = bounded.ame.loc[term]
        rows.append({"model": "ordered beta", "term": term, "estimate": r.estimate, "ci_low": r.ci_low,
                     "ci_high": r.ci_high, "p": bounded_fixed.loc[term, "p"]})
    return pd.DataFrame(rows)


def implied_scores(gaussian: LinearMixedFit, logit: LinearMixedFit | None, bounded: OrderedBetaMixedFit, *,
                   draws: int = 20, seed: int = IMPLIED_SEED) -> pd.DataFrame:
    """Scores each fitted model implies for the ratings it was fitted to (``draws`` replicates, at
    the fitted random effects) beside the observed ones: columns ``model``, ``score``.  The
    Gaussian model's draws may leave the scale; the logit model's never reach its ends; the
    ordered beta model's pile at them as the data may.

    >>> import hlstudy as hl
    >>> from hlstudy.analyses.rating_model import fit_rating_model
    >>> r = hl.load_ratings()
    >>> res = fit_rating_model(r)
    >>> scores = implied_scores(res.model, res.logit_model, fit_ordered_beta(r, res), draws=2)
    >>> scores.groupby("model", sort=False).size().to_dict()
    {'observed': 1092, 'Gaussian': 2184, 'logit squeeze': 2184, 'ordered beta': 2184}
    """
    rng = np.random.default_rng(seed)
    lo, hi = bounded.bounds
    n = gaussian.nobs
    parts = [pd.DataFrame({"model": "observed", "score": gaussian.model.y})]
    mean = gaussian.fitted
    parts.append(pd.DataFrame({"model": "Gaussian", "score": np.concatenate(
        [mean + rng.normal(0.0, gaussian.sigma, n) for _ in range(draws)])}))
    if logit is not None:
        eta = logit.fitted
        squeezed = [special.expit(eta + rng.normal(0.0, logit.sigma, n)) for _ in range(draws)]
        parts.append(pd.DataFrame({"model": "logit squeeze", "score": lo + (hi - lo) * np.concatenate(
            [(p * n - 0.5) / (n - 1) for p in squeezed])}))
    eta = bounded.model.x.to_numpy(dtype=float) @ bounded.fit.beta + bounded.random_part()
    k1, k2 = bounded.cutpoints
    parts.append(pd.DataFrame({"model": "ordered beta", "score": lo + (hi - lo) * np.concatenate(
        [simulate_ordered_beta(eta, k1, k2, bounded.phi, rng) for _ in range(draws)])}))
    return pd.concat(parts, ignore_index=True)
