"""REML and Satterthwaite in closed form for a complete, balanced crossed design.

When every one of ``r`` raters rates every one of ``c`` characters once and the fixed
effects are per-character (an intercept, the case, a character's feature value), the model
``y_ij = x_j' beta + a_i + b_j + e_ij`` needs no optimiser.  The data split into orthogonal
strata whose variances are

    rater contrasts      (r - 1 df):          lambda_A = c s_a^2 + s^2
    character residuals  (c - p df):          lambda_B = r s_b^2 + s^2
    interaction          ((r - 1)(c - 1) df): lambda_E = s^2

and the REML criterion is ``sum_s df_s log lambda_s + SS_s / lambda_s`` over them (Searle,
Casella & McCulloch 1992, "Variance Components", ch. 4 and 6).  Its maximum is the ANOVA
estimator ``lambda_s = SS_s / df_s`` when that keeps ``lambda_A, lambda_B >= lambda_E`` (both
variances non-negative); otherwise a variance sits on its boundary, zero, and its stratum
pools with the interaction.  The criterion is convex in ``1 / lambda``, so the best of the
four candidates (no stratum pooled, either, both) that respects the bounds is the REML fit,
the one lme4's optimiser looks for.

The fixed effects are the least-squares fit to the character means (whatever the
variances), ``Cov(beta) = lambda_B / r (X'X)^-1 + s_a^2 / r w w'`` with ``X w = 1``, and since
``Var(lambda_s) = 2 lambda_s^2 / df_s`` exactly at the REML estimate, Satterthwaite's df
(lmerTest's) follow in closed form: ``c - p`` for a per-character effect when the character
variance is positive.  The power analysis fits thousands of simulated cohorts this way;
:func:`hlstudy.lmer` (its REML optimum and Satterthwaite df)
is the general engine it agrees with (tests/test_power.py checks every cohort of a seed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import special

from hlstudy.models.design import ModelError


@dataclass(frozen=True)
class BalancedFit:
    """REML fits of one or more balanced cohorts (leading axes: one entry per cohort).

    Attributes
    ----------
    beta, se, df, p_values : ndarray, shape (..., p)
        Fixed effects (score points), their SEs, Satterthwaite df and two-sided t-test p-values.
    var_rater, var_character, var_residual : ndarray, shape (...)
        The variance components (points²); 0 where a component sits on its boundary.
    """

    beta: np.ndarray
    se: np.ndarray
    df: np.ndarray
    p_values: np.ndarray
    var_rater: np.ndarray
    var_character: np.ndarray
    var_residual: np.ndarray


def _strata(scores: np.ndarray, design: np.ndarray, gram_inv: np.ndarray) -> tuple[np.ndarray, ...]:
    """Fixed effects and the three strata's sums of squares, per cohort."""
    r = scores.shape[-2]
    rater_means = scores.mean(axis=-1)
    char_means = scores.mean(axis=-2)
    grand = char_means.mean(axis=-1)
    beta = char_means @ design @ gram_inv
    ss_rater = scores.shape[-1] * np.sum((rater_means - grand[..., None]) ** 2, axis=-1)
    ss_char = r * np.sum((char_means - beta @ design.T) ** 2, axis=-1)
    interaction = scores - rater_means[..., :, None] - char_means[..., None, :] + grand[..., None, None]
    ss_error = np.sum(interaction * interaction, axis=(-2, -1))
    return beta, ss_rater, ss_char, ss_error


def fit_balanced_crossed(scores: np.ndarray, design: np.ndarray) -> BalancedFit:
    """REML fit and Satterthwaite t tests of ``score ~ X + (1 | rater) + (1 | character)`` for
    complete cohorts: ``scores[..., i, j]`` is rater ``i``'s score of character ``j`` (points),
    ``design[j]`` character ``j``'s fixed-effect row (its columns must span the intercept).

    >>> rng = np.random.default_rng(1)
    >>> design = np.column_stack([np.ones(8), np.repeat([0.0, 1.0], 4)])
    >>> y = 70 + 5 * design[:, 1] + rng.normal(0, 4, (12, 1)) + rng.normal(0, 6, 8) + rng.normal(0, 9, (12, 8))
    >>> fit = fit_balanced_crossed(y, design)
    >>> fit.beta.round(3).tolist(), fit.df.round(4).tolist()
    ([69.348, 3.887], [8.4833, 6.0])
    """
    scores = np.asarray(scores, dtype=float)
    design = np.asarray(design, dtype=float)
    if scores.ndim < 2 or design.ndim != 2 or design.shape[0] != scores.shape[-1]:
        raise ModelError(f"scores (..., raters, characters) and one design row per character are needed; got "
                         f"scores {scores.shape} and design {design.shape}")
    r, c = scores.shape[-2:]
    p = design.shape[1]
    if r < 2 or c <= p:
        raise ModelError(f"{r} raters and {c} characters for {p} fixed effects: the balanced fit needs at least 2 "
                         "raters and more characters than fixed effects")
    if not np.isfinite(scores).all():
        raise ModelError("the balanced fit needs every rater's score of every character (no missing value)")
    gram_inv = np.linalg.inv(design.T @ design)
    ones_weights = gram_inv @ design.T @ np.ones(c)  # X w = 1: how the rater mean enters each coefficient
    if not np.allclose(design @ ones_weights, 1.0, atol=1e-10):
        raise ModelError("the balanced fit needs an intercept in the design's column space")
    beta, ss_rater, ss_char, ss_error = _strata(scores, design, gram_inv)
    df_rater, df_char, df_error = r - 1.0, c - p, (r - 1.0) * (c - 1.0)

    # The four candidates (neither stratum pooled with the interaction, the character one, the
    # rater one, both) in that order; the best feasible one (the first on a tie) is the REML fit.
    candidates, criteria = [], []
    for pool_rater in (False, True):
        for pool_char in (False, True):
            pooled_df = df_error + pool_rater * df_rater + pool_char * df_char
            lam_e = (ss_error + pool_rater * ss_rater + pool_char * ss_char) / pooled_df
            lam_a = lam_e if pool_rater else ss_rater / df_rater
            lam_b = lam_e if pool_char else ss_char / df_char
            with np.errstate(divide="ignore", invalid="ignore"):
                criterion = (df_rater * np.log(lam_a) + ss_rater / lam_a + df_char * np.log(lam_b) + ss_char / lam_b
                             + df_error * np.log(lam_e) + ss_error / lam_e)
            feasible = (lam_a >= lam_e) & (lam_b >= lam_e) & ~np.isnan(criterion)
            candidates.append(np.stack([lam_a, lam_b, lam_e]))
            criteria.append(np.where(feasible, criterion, np.inf))
    choice = np.argmin(np.stack(criteria), axis=0)
    lam_a, lam_b, lam_e = np.take_along_axis(np.stack(candidates), choice[None, None], axis=0)[0]
    pooled_rater, pooled_char = choice >= 2, choice % 2 == 1
    pooled_df = df_error + pooled_rater * df_rater + pooled_char * df_char

    # Var(beta_k) = lam_b g_k + (lam_a - lam_e) h_k; each free lambda has variance 2 lambda^2 / df.
    g = np.diag(gram_inv) / r
    h = ones_weights ** 2 / (r * c)
    variance = lam_b[..., None] * g + (lam_a - lam_e)[..., None] * h
    d_a = np.where(pooled_rater[..., None], 0.0, h)
    d_b = np.where(pooled_char[..., None], 0.0, g)
    d_e = -h + np.where(pooled_rater[..., None], h, 0.0) + np.where(pooled_char[..., None], g, 0.0)
    spread = (d_a ** 2 * (2 * lam_a ** 2 / df_rater)[..., None] + d_b ** 2 * (2 * lam_b ** 2 / df_char)[..., None]
              + d_e ** 2 * (2 * lam_e ** 2 / pooled_df)[..., None])
    df = 2 * variance ** 2 / spread
    se = np.sqrt(variance)
    p_values = 2.0 * special.stdtr(df, -np.abs(beta / se))
    return BalancedFit(beta, se, df, p_values, np.asarray((lam_a - lam_e) / c), np.asarray((lam_b - lam_e) / r),
                       np.asarray(lam_e))
