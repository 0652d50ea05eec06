"""REML/ML fits of linear mixed models with two crossed random intercepts (rater, character).

    y = X beta + Z_a a + Z_b b + e,   a ~ N(0, s_a^2 I), b ~ N(0, s_b^2 I), e ~ N(0, s^2 I)

The criterion is lme4's profiled deviance (Bates, Maechler, Bolker & Walker 2015, "Fitting
Linear Mixed-Effects Models Using lme4", J Stat Softw 67(1), eqs. 34-42) in the relative
covariance factor theta = (s_a / s, s_b / s).  Instead of a sparse Cholesky of the whole
system, the structure is used directly: factor ``a`` (raters: many levels) has a diagonal
block in Z'Z, so eliminating it leaves a dense system of size (levels of b + p) only - 52
characters plus the fixed effects - whatever the number of raters.  Everything is computed
from sufficient statistics (counts and cross-products, built once with ``bincount``), so a
criterion evaluation costs O(levels_a * levels_b^2) and never touches the n ratings.

Factor ``b`` may be several factors (characters, and characters within cohorts: the
``(1 | character:cohort)`` term): their levels form one dense block, each with its own
relative SD, and Z_b'Z_b is then a full matrix rather than a diagonal one.

With many raters the criterion no longer touches them one by one either: raters who rated
the same number of items share d_a = theta_a^2 n_a + 1, so the rater block's contribution
to the Schur complement is a sum over the distinct counts of precomputed cross-products
(:class:`RaterGroups`, built once); an evaluation then costs O(distinct counts x (levels
of b + p)^2) whatever the number of raters.  Below :data:`GROUPED_MIN_RATERS` raters the
direct computation is kept (it is as fast there, and keeps small fits' digits as they were).

The criterion is minimised from several starting points with two optimisers; the best is
kept, disagreement is reported, and a variance at zero is flagged as a singular fit.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy import linalg, optimize

#: From this many raters on, the criterion works from the rater groups (see the module docstring).
GROUPED_MIN_RATERS = 200


@dataclass(frozen=True)
class RaterGroups:
    """Sums over the raters that share a count: sum W_a W_a', sum W_a za_y, sum za_y^2,
    with W_a = (counts of rater a per dense level, Z_a'X) - everything the rater block
    contributes to the penalised least squares at any theta."""

    counts: np.ndarray   # (G,) the distinct numbers of ratings per rater
    sizes: np.ndarray    # (G,) raters with that number
    m_flat: np.ndarray   # (G, k * k)
    v: np.ndarray        # (G, k)
    y2: np.ndarray       # (G,)
    t0: np.ndarray       # (k, k): [Zb'Zb Zb'X; X'Zb X'X]
    t0_y: np.ndarray     # (k,): [Zb'y; X'y]
    eye_b: np.ndarray    # (k, k): identity on the dense levels, zero on the fixed effects

    @classmethod
    def of(cls, count_a: np.ndarray, count_ab: np.ndarray, za_x: np.ndarray, za_y: np.ndarray, zb_zb: np.ndarray,
           zb_x: np.ndarray, xtx: np.ndarray, zb_y: np.ndarray, xty: np.ndarray) -> RaterGroups:
        w = np.hstack([count_ab, za_x])
        counts, inverse = np.unique(count_a, return_inverse=True)
        m = np.empty((len(counts), w.shape[1], w.shape[1]))
        v = np.empty((len(counts), w.shape[1]))
        y2 = np.empty(len(counts))
        for g in range(len(counts)):
            rows = inverse == g
            m[g] = w[rows].T @ w[rows]
            v[g] = w[rows].T @ za_y[rows]
            y2[g] = za_y[rows] @ za_y[rows]
        n_b = zb_zb.shape[0]
        eye_b = np.zeros((w.shape[1], w.shape[1]))
        eye_b[:n_b, :n_b] = np.eye(n_b)
        return cls(counts, np.bincount(inverse).astype(float), m.reshape(len(counts), -1), v, y2,
                   np.block([[zb_zb, zb_x], [zb_x.T, xtx]]), np.concatenate([zb_y, xty]), eye_b)


@dataclass(frozen=True)
class CrossedData:
    """Sufficient statistics of y, X and two grouping factors (a: large, b: small)."""

    n: int
    p: int
    n_a: int
    n_b: int                     # levels of all dense factors together
    count_a: np.ndarray          # (n_a,)
    zb_zb: np.ndarray            # (n_b, n_b): Z_b'Z_b (diagonal for one dense factor)
    count_ab: np.ndarray         # (n_a, n_b)
    b_factor: np.ndarray         # (n_b,): which dense factor each level belongs to
    za_x: np.ndarray             # (n_a, p)
    zb_x: np.ndarray             # (n_b, p)
    xtx: np.ndarray              # (p, p)
    za_y: np.ndarray             # (n_a,)
    zb_y: np.ndarray             # (n_b,)
    xty: np.ndarray              # (p,)
    yty: float
    rater_groups: RaterGroups | None = None   # with GROUPED_MIN_RATERS raters or more

    @property
    def n_dense(self) -> int:
        """How many dense factors (1: characters only)."""
        return int(self.b_factor.max()) + 1

    @property
    def dense_levels(self) -> tuple[int, ...]:
        """Levels of each dense factor."""
        return tuple(int(v) for v in np.bincount(self.b_factor))

    @classmethod
    def build(cls, y: np.ndarray, x: np.ndarray, a: np.ndarray, b: np.ndarray | list[np.ndarray]) -> CrossedData:
        """From the response, design and integer codes (0..levels-1) of factor ``a`` and of
        one dense factor ``b`` or several (a list of code arrays)."""
        n, p = x.shape
        parts = [np.asarray(b)] if not isinstance(b, list | tuple) else [np.asarray(c) for c in b]
        sizes = [int(c.max()) + 1 for c in parts]
        offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        codes = [c + o for c, o in zip(parts, offsets, strict=True)]
        n_a, n_b = int(a.max()) + 1, int(sum(sizes))
        count_a = np.bincount(a, minlength=n_a).astype(float)
        za_x = np.column_stack([np.bincount(a, weights=x[:, j], minlength=n_a) for j in range(p)])
        zb_x = sum(np.column_stack([np.bincount(c, weights=x[:, j], minlength=n_b) for j in range(p)])
                   for c in codes)
        zb_zb = sum(np.bincount(ci * n_b + cj, minlength=n_b * n_b).reshape(n_b, n_b)
                    for ci in codes for cj in codes).astype(float)
        count_ab = sum(np.bincount(a * n_b + c, minlength=n_a * n_b).reshape(n_a, n_b) for c in codes).astype(float)
        za_y = np.bincount(a, weights=y, minlength=n_a)
        zb_y = sum(np.bincount(c, weights=y, minlength=n_b) for c in codes)
        xtx, xty = x.T @ x, x.T @ y
        groups = (RaterGroups.of(count_a, count_ab, za_x, za_y, zb_zb, zb_x, xtx, zb_y, xty)
                  if n_a >= GROUPED_MIN_RATERS else None)
        return cls(
            n=n, p=p, n_a=n_a, n_b=n_b, count_a=count_a, zb_zb=zb_zb, count_ab=count_ab,
            b_factor=np.repeat(np.arange(len(sizes)), sizes),
            za_x=za_x, zb_x=zb_x, xtx=xtx, za_y=za_y, zb_y=zb_y, xty=xty, yty=float(y @ y),
            rater_groups=groups,
        )


@dataclass(frozen=True)
class Solution:
    """Everything the criterion computes at one theta."""

    logdet_random: float   # log |Lambda' Z'Z Lambda + I|
    logdet_fixed: float    # log |R_X|^2
    pwrss: float           # penalised weighted residual sum of squares r^2
    beta: np.ndarray
    rx_inv: np.ndarray | None  # (R_X' R_X)^-1 = Cov(beta) / sigma^2; None when not asked for
    b_a: np.ndarray | None  # spherical random effects (u = theta * b); None when not asked for
    b_b: np.ndarray


def _solve_grouped(data: CrossedData, theta: np.ndarray, effects: bool, covariance: bool = True) -> Solution:
    """:func:`solve` from the rater groups: the same algebra, the rater sums precomputed.

    With scale = (theta_b per dense level, 1 per fixed effect), the system is
    scale scale' * (T0 - theta_a^2 sum_g M_g / d_g) + [I 0; 0 0], T0 = [Zb'Zb Zb'X; X'Zb X'X]."""
    groups = data.rater_groups
    ta = float(theta[0])
    ta2 = ta * ta
    scale = np.concatenate([np.asarray(theta[1:], dtype=float)[data.b_factor], np.ones(data.p)])
    inv_d = 1.0 / (ta2 * groups.counts + 1.0)
    k = len(scale)
    schur = np.outer(scale, scale) * (groups.t0 - ta2 * (inv_d @ groups.m_flat).reshape(k, k)) + groups.eye_b
    summed_v = inv_d @ groups.v
    base = scale * groups.t0_y
    chol = _cholesky(schur)
    sol = _cho_solve(chol, base - ta2 * scale * summed_v)
    diag = np.log(np.diag(chol))
    pwrss = data.yty - ta2 * (inv_d @ groups.y2 - (scale * sol) @ summed_v) - sol @ base
    rx_inv = _cho_solve(chol[data.n_b:, data.n_b:], np.eye(data.p)) if covariance else None
    b_a = None
    if effects:
        tb = scale[:data.n_b]
        couple = np.hstack([(ta * tb)[None, :] * data.count_ab, ta * data.za_x])
        b_a = (ta * data.za_y - couple @ sol) / (ta2 * data.count_a + 1.0)
    return Solution(
        logdet_random=float(groups.sizes @ np.log(ta2 * groups.counts + 1.0) + 2 * diag[:data.n_b].sum()),
        logdet_fixed=float(2 * diag[data.n_b:].sum()),
        pwrss=float(max(pwrss, 1e-300)), beta=sol[data.n_b:], rx_inv=rx_inv, b_a=b_a, b_b=sol[:data.n_b],
    )


def _cholesky(matrix: np.ndarray) -> np.ndarray:
    """Lower Cholesky factor by LAPACK directly (what scipy's ``cholesky`` calls; its wrapper
    costs more than the work here)."""
    chol, info = linalg.lapack.dpotrf(matrix, lower=1, clean=1, overwrite_a=0)
    if info:
        raise linalg.LinAlgError("the penalised system is not positive definite here")
    return chol


def _cho_solve(chol: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    return linalg.lapack.dpotrs(chol, rhs, lower=1)[0]


def solve(data: CrossedData, theta: np.ndarray, effects: bool = True, covariance: bool = True) -> Solution:
    """The penalised least-squares solution at ``theta`` (Bates et al. 2015, sec. 3.2-3.4).

    ``effects=False`` may leave the per-rater modes ``b_a`` out (None) where they cost more
    than the criterion (with the rater groups); ``covariance=False`` leaves ``rx_inv`` out
    (None): the criterion needs neither, and an optimiser evaluates it hundreds of times."""
    if data.rater_groups is not None:
        return _solve_grouped(data, theta, effects, covariance)
    ta = float(theta[0])
    tb = np.asarray(theta[1:], dtype=float)[data.b_factor]   # relative SD of each dense level
    d_a = ta * ta * data.count_a + 1.0                       # diagonal block of factor a
    # rows of the blocks coupling factor a with (dense factors, fixed effects)
    couple = np.hstack([(ta * tb)[None, :] * data.count_ab, ta * data.za_x])  # (n_a, n_b + p)
    rhs_a = ta * data.za_y
    n_b = data.n_b
    top = np.empty((n_b + data.p, n_b + data.p))  # [tb tb' Zb'Zb + I, tb Zb'X; (tb Zb'X)', X'X]
    top[:n_b, :n_b] = np.outer(tb, tb) * data.zb_zb + np.eye(n_b)
    top[:n_b, n_b:] = tb[:, None] * data.zb_x
    top[n_b:, :n_b] = top[:n_b, n_b:].T
    top[n_b:, n_b:] = data.xtx
    scaled = couple / d_a[:, None]
    schur = top - couple.T @ scaled
    base = np.concatenate([tb * data.zb_y, data.xty])
    rhs = base - scaled.T @ rhs_a
    chol = _cholesky(schur)
    diag = np.log(np.diag(chol))
    sol = _cho_solve(chol, rhs)
    b_a = (rhs_a - couple @ sol) / d_a
    pwrss = data.yty - b_a @ rhs_a - sol @ base
    # Cov(beta)/sigma^2 is the inverse of the Schur complement of the fixed block.
    rx_inv = _cho_solve(chol[n_b:, n_b:], np.eye(data.p)) if covariance else None
    return Solution(
        logdet_random=float(np.log(d_a).sum() + 2 * diag[:n_b].sum()),
        logdet_fixed=float(2 * diag[n_b:].sum()),
        pwrss=float(max(pwrss, 1e-300)), beta=sol[n_b:], rx_inv=rx_inv,
        b_a=b_a, b_b=sol[:n_b],
    )


def profiled_deviance(data: CrossedData, theta: np.ndarray, reml: bool = True) -> float:
    """lme4's profiled deviance (REML criterion when ``reml``) at ``theta``."""
    s = solve(data, theta, effects=False, covariance=False)
    if reml:
        dof = data.n - data.p
        return s.logdet_random + s.logdet_fixed + dof * (1 + np.log(2 * np.pi * s.pwrss / dof))
    return s.logdet_random + data.n * (1 + np.log(2 * np.pi * s.pwrss / data.n))


def deviance(data: CrossedData, varpar: np.ndarray, reml: bool = True) -> float:
    """The (not profiled) deviance in lmerTest's parameters ``(theta_a, theta_b..., sigma)``."""
    s = solve(data, varpar[:-1], effects=False, covariance=False)
    sigma2 = float(varpar[-1]) ** 2
    dof = data.n - data.p if reml else data.n
    extra = s.logdet_fixed if reml else 0.0
    return s.logdet_random + extra + dof * np.log(2 * np.pi * sigma2) + s.pwrss / sigma2


@dataclass(frozen=True)
class CrossedFit:
    """A fitted crossed random-intercept model (learned attributes)."""

    names: tuple[str, ...]
    beta: np.ndarray
    cov_beta: np.ndarray
    theta: np.ndarray
    sigma: float
    criterion: float
    reml: bool
    n: int
    levels: tuple[int, ...]
    factor_names: tuple[str, ...]
    singular: bool
    optimiser_spread: float
    optimiser_agree: int
    data: CrossedData = field(repr=False)
    random_effects: tuple[np.ndarray, ...] = field(repr=False)

    @property
    def variances(self) -> dict[str, float]:
        """Variance components on the response scale: factor a, the dense factors, residual."""
        s2 = self.sigma**2
        out = {name: float(t ** 2 * s2) for name, t in zip(self.factor_names, self.theta, strict=True)}
        out["residual"] = float(s2)
        return out

    @property
    def se(self) -> np.ndarray:
        """Standard errors of the fixed effects."""
        return np.sqrt(np.diag(self.cov_beta))

    def fixed_frame(self) -> pd.DataFrame:
        """Estimate and SE per fixed effect."""
        return pd.DataFrame({"estimate": self.beta, "se": self.se}, index=list(self.names))


def _minimise(data: CrossedData, reml: bool, starts: list[np.ndarray], confirm: bool = True
              ) -> tuple[np.ndarray, float, float, int]:
    """Best theta over (L-BFGS-B, bounded Nelder-Mead) x starts (L-BFGS-B only without
    ``confirm``); also the criterion spread and how many runs reached the best value (to 1e-6)."""

    def f(t: np.ndarray) -> float:
        try:
            return profiled_deviance(data, np.abs(t), reml)
        except linalg.LinAlgError:
            # Far out in theta the fixed block loses precision; such a point is never optimal.
            return np.inf

    # theta is a ratio of SDs; 1e3 (a random-effect SD 1000 times the residual one) is far
    # beyond any rating study and keeps the system well conditioned.
    bounds = [(0, 1e3)] * len(starts[0])
    results = []
    for x0 in starts:
        r1 = optimize.minimize(f, x0, method="L-BFGS-B", bounds=bounds,
                               options={"ftol": 1e-14, "gtol": 1e-10})
        results.append((float(r1.fun), np.abs(r1.x)))
        if confirm:
            r2 = optimize.minimize(f, x0, method="Nelder-Mead", bounds=bounds,
                                   options={"xatol": 1e-7, "fatol": 1e-8, "maxiter": 1000})
            results.append((float(r2.fun), np.abs(r2.x)))
    best = min(results, key=lambda r: r[0])
    spread = max(r[0] for r in results) - best[0]
    n_agree = sum(r[0] - best[0] < 1e-6 for r in results)
    return best[1], best[0], spread, n_agree


def fit_crossed(y: np.ndarray, x: np.ndarray, a: np.ndarray, b: np.ndarray | list[np.ndarray], names: list[str],
                factor_names: tuple[str, ...] = ("rater", "character"), reml: bool = True,
                starts: list[np.ndarray] | None = None, confirm: bool = True) -> CrossedFit:
    """Fit ``y ~ X + (1|a) + (1|b)`` by REML (or ML); ``a``, ``b`` integer codes (``b`` may
    be a list of code arrays: several dense factors, e.g. characters and character:cohort).

    ``confirm=False`` runs one quasi-Newton search per start and no confirming second
    optimiser: for refits inside a simulation, started at known good values.

    >>> rng = np.random.default_rng(0); a = np.repeat(np.arange(30), 10); b = np.tile(np.arange(10), 30)
    >>> y = 5 + rng.normal(size=30)[a] + rng.normal(size=10)[b] + rng.normal(size=300)
    >>> fit = fit_crossed(y, np.ones((300, 1)), a, b, ["Intercept"])
    >>> round(fit.sigma, 2)
    1.01
    """
    data = CrossedData.build(np.asarray(y, float), np.asarray(x, float), np.asarray(a),
                             b if isinstance(b, list | tuple) else np.asarray(b))
    if len(factor_names) != 1 + data.n_dense:
        raise ValueError(f"{len(factor_names)} factor names for {1 + data.n_dense} factors")
    extra = [0.5] * (data.n_dense - 1)  # further dense factors (character:cohort) start small
    starts = starts or [np.array([1.0, 1.0, *extra]), np.array([0.3, 0.3, *extra]), np.array([2.0, 0.5, *extra]),
                        np.array([0.5, 2.0, *extra])]
    theta, criterion, spread, n_agree = _minimise(data, reml, starts, confirm)
    if confirm and n_agree < 2 and len(starts) > 1:
        # A poor optimum from one start is common with crossed components (the reason for
        # several starts); an optimum that only one run found is not yet confirmed.
        warnings.warn(f"only one of {2 * len(starts)} optimiser runs reached the best "
                      f"{'REML' if reml else 'ML'} criterion (spread {spread:.3g}); check the fit",
                      RuntimeWarning, stacklevel=2)
    return fit_at(data, theta, names, factor_names, reml, criterion, spread, n_agree)


def fit_at(data: CrossedData, theta: np.ndarray, names: list[str],
           factor_names: tuple[str, ...] = ("rater", "character"), reml: bool = True, criterion: float | None = None,
           spread: float = 0.0, n_agree: int = 1) -> CrossedFit:
    """The fit at given relative SDs ``theta`` (fixed effects, sigma, random effects by
    :func:`solve`): what :func:`fit_crossed` returns at its optimum, and a way to evaluate the
    engine at a known optimum (a closed-form one, :mod:`hlstudy.models.balanced`).

    >>> rng = np.random.default_rng(0); a = np.repeat(np.arange(30), 10); b = np.tile(np.arange(10), 30)
    >>> y = 5 + rng.normal(size=30)[a] + rng.normal(size=10)[b] + rng.normal(size=300)
    >>> fit = fit_crossed(y, np.ones((300, 1)), a, b, ["Intercept"])
    >>> abs(fit_at(fit.data, fit.theta, ["Intercept"]).sigma - fit.sigma) < 1e-12
    True
    """
    theta = np.asarray(theta, dtype=float)
    if criterion is None:
        criterion = profiled_deviance(data, theta, reml)
    s = solve(data, theta)
    dof = data.n - data.p if reml else data.n
    sigma2 = s.pwrss / dof
    return CrossedFit(
        names=tuple(names), beta=s.beta, cov_beta=sigma2 * s.rx_inv, theta=theta,
        sigma=float(np.sqrt(sigma2)), criterion=float(criterion), reml=reml, n=data.n,
        levels=(data.n_a, *data.dense_levels), factor_names=tuple(factor_names),
        singular=bool(np.any(theta < 1e-4)), optimiser_spread=float(spread), optimiser_agree=int(n_agree),
        data=data,
        # b = Lambda u (Bates et al. 2015, eq. 10), one array per factor
        random_effects=(theta[0] * s.b_a, *np.split(theta[1:][data.b_factor] * s.b_b,
                                                     np.cumsum(data.dense_levels)[:-1])),
    )
