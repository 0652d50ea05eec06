"""Ordered beta regression with two crossed random intercepts (Kubinec 2022), fitted by
maximum likelihood with the Laplace approximation, as glmmTMB's ``ordbeta`` family does.

    y = score / 100 in [0, 1];   eta = X beta + a[rater] + b[character],
    a ~ N(0, s_a^2),  b ~ N(0, s_b^2),  F the logistic function, cutpoints k1 < k2:
    P(y = 0) = 1 - F(eta - k1),   P(y = 1) = F(eta - k2),
    p(y) = [F(eta - k1) - F(eta - k2)] Beta(y; mu phi, (1 - mu) phi),  mu = F(eta), 0 < y < 1.

The slider's piles at its ends are the two discrete outcomes; the values between are beta
distributed with the same linear predictor.  When no rating lies at 0 (or at 100) the lower
(upper) cutpoint is not identified: it is left out (``k1 = -inf``, ``k2 = +inf``) and the
fit says so, rather than reporting a cutpoint that ran off to infinity.

The random effects are integrated out by the Laplace approximation: an inner Newton solve
for their modes (the rater block of the Hessian is diagonal, so it is eliminated and only a
characters-sized Schur complement is factorised, whatever the number of raters), and an
outer L-BFGS over (beta, log s_a, log s_b, log phi, cutpoints) with the exact gradient of the
Laplace objective (the mode's implicit derivative and the log-determinant's third-derivative
term, as TMB's automatic differentiation computes it).  Standard errors come from the
Hessian of that objective (central differences of the exact gradient), as glmmTMB's
``sdreport`` does.  ``tests/R/ordbeta.R`` checks all of it against glmmTMB 1.1.5.

Reference: Kubinec, R. (2023). Ordered beta regression: a parsimonious, well-fitting model
for continuous data with lower and upper bounds. Political Analysis 31(4), 519-536.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg, optimize, special

from hlstudy.models.design import ModelError

#: The lower bound of log s (a variance this small is a singular fit, as lme4 calls it).
LOG_SD_FLOOR = -12.0


@dataclass(frozen=True)
class _Observations:
    """The response split into its three kinds, with the per-observation constants."""

    y: np.ndarray
    zero: np.ndarray
    one: np.ndarray
    mid: np.ndarray
    log_y: np.ndarray
    log_1my: np.ndarray

    @classmethod
    def of(cls, y: np.ndarray) -> _Observations:
        zero, one = y == 0.0, y == 1.0
        mid = ~(zero | one)
        inner = np.where(mid, y, 0.5)
        return cls(y, zero, one, mid, np.log(inner), np.log1p(-inner))


def _logistic_terms(x: np.ndarray) -> tuple[np.ndarray, ...]:
    """F, f = F', f' and f'' of the logistic function at x."""
    big = special.expit(x)
    f = big * (1 - big)
    return big, f, f * (1 - 2 * big), f * (1 - 6 * big + 6 * big ** 2)


def observation_terms(eta: np.ndarray, obs: _Observations, k1: float, k2: float, log_phi: float,
                      derivatives: bool = True) -> dict[str, np.ndarray]:
    """Per observation: the log-likelihood ``ll``, its first three derivatives in eta
    (``d1``, ``d2``, ``d3``) and, for the outer gradient, the derivatives of ``ll``, ``d1``
    and ``d2`` in k1, k2 and log phi (``*_k1``, ``*_k2``, ``*_lphi``).

    >>> obs = _Observations.of(np.array([0.0, 0.4, 1.0]))
    >>> t = observation_terms(np.array([0.5, 0.5, 0.5]), obs, -2.0, 2.5, np.log(5.0))
    >>> bool(np.isclose(np.exp(t["ll"][0]) + np.exp(t["ll"][2]), 1 - special.expit(2.5) + special.expit(-2.0)))
    True
    """
    n = len(eta)
    zero, one, mid = obs.zero, obs.one, obs.mid
    out = {name: np.zeros(n) for name in ("ll", "d1", "d2", "d3", "ll_k1", "d1_k1", "d2_k1", "ll_k2", "d1_k2",
                                          "d2_k2", "ll_lphi", "d1_lphi", "d2_lphi")}
    has_k1, has_k2 = np.isfinite(k1), np.isfinite(k2)
    # The lower cut: P(y = 0) = 1 - F(eta - k1), and the F(eta - k1) factor of the middle.
    if has_k1:
        a = eta - k1
        big_a, f_a, f1_a, f2_a = _logistic_terms(a)
        out["ll"][zero] = -np.logaddexp(0.0, a[zero])
        out["d1"][zero], out["d2"][zero], out["d3"][zero] = -big_a[zero], -f_a[zero], -f1_a[zero]
        out["ll_k1"][zero], out["d1_k1"][zero], out["d2_k1"][zero] = big_a[zero], f_a[zero], f1_a[zero]
        out["ll"][mid] += -np.logaddexp(0.0, -a[mid])
        out["d1"][mid] += 1 - big_a[mid]
        out["d2"][mid] -= f_a[mid]
        out["d3"][mid] -= f1_a[mid]
        out["ll_k1"][mid] -= 1 - big_a[mid]
        out["d1_k1"][mid] += f_a[mid]
        out["d2_k1"][mid] += f1_a[mid]
    if has_k2:
        b = eta - k2
        big_b, f_b, f1_b, f2_b = _logistic_terms(b)
        out["ll"][one] = -np.logaddexp(0.0, -b[one])
        out["d1"][one], out["d2"][one], out["d3"][one] = 1 - big_b[one], -f_b[one], -f1_b[one]
        out["ll_k2"][one], out["d1_k2"][one], out["d2_k2"][one] = -(1 - big_b[one]), f_b[one], f1_b[one]
        out["ll"][mid] += -np.logaddexp(0.0, b[mid])
        out["d1"][mid] -= big_b[mid]
        out["d2"][mid] -= f_b[mid]
        out["d3"][mid] -= f1_b[mid]
        out["ll_k2"][mid] += big_b[mid]
        out["d1_k2"][mid] += f_b[mid]
        out["d2_k2"][mid] += f1_b[mid]
    if has_k1 and has_k2:
        # F(a) - F(b) = F(a) (1 - F(b)) (1 - exp(-(k2 - k1))): stable on the log scale.
        gap = k2 - k1
        out["ll"][mid] += np.log(-np.expm1(-gap))
        ratio = 1.0 / np.expm1(gap)
        out["ll_k1"][mid] -= ratio
        out["ll_k2"][mid] += ratio
    # The beta density of the values between the piles.
    phi = np.exp(log_phi)
    e = eta[mid]
    mu = special.expit(e)
    m = mu * (1 - mu)
    p, q = mu * phi, (1 - mu) * phi
    log_y, log_1my = obs.log_y[mid], obs.log_1my[mid]
    out["ll"][mid] += (special.gammaln(phi) - special.gammaln(p) - special.gammaln(q)
                       + (p - 1) * log_y + (q - 1) * log_1my)
    if not derivatives:
        return out
    dev = (log_y - log_1my) - (special.digamma(p) - special.digamma(q))
    t1 = special.polygamma(1, p) + special.polygamma(1, q)
    t1_diff = special.polygamma(1, p) * mu - special.polygamma(1, q) * (1 - mu)
    psi2_p, psi2_q = special.polygamma(2, p), special.polygamma(2, q)
    m1, m2 = m * (1 - 2 * mu), m * (1 - 6 * mu + 6 * mu ** 2)
    out["d1"][mid] += phi * m * dev
    out["d2"][mid] += phi * m1 * dev - phi ** 2 * m ** 2 * t1
    out["d3"][mid] += phi * m2 * dev - 3 * phi ** 2 * m * m1 * t1 - phi ** 3 * m ** 3 * (psi2_p - psi2_q)
    # d/d phi, then times phi for log phi.
    ll_phi = (special.digamma(phi) - mu * special.digamma(p) - (1 - mu) * special.digamma(q)
              + mu * log_y + (1 - mu) * log_1my)
    d1_phi = m * dev - phi * m * t1_diff
    d2_phi = (m1 * dev - phi * m1 * t1_diff - 2 * phi * m ** 2 * t1
              - phi ** 2 * m ** 2 * (mu * psi2_p + (1 - mu) * psi2_q))
    out["ll_lphi"][mid] = phi * ll_phi
    out["d1_lphi"][mid] = phi * d1_phi
    out["d2_lphi"][mid] = phi * d2_phi
    return out


@dataclass(frozen=True)
class _Hessian:
    """The negative Hessian of the joint log density in the random effects, factorised:
    diagonal rater block ``da``, cross block ``c``, Schur complement ``s`` (Cholesky)."""

    da: np.ndarray
    c: np.ndarray
    chol: tuple
    logdet: float

    @classmethod
    def build(cls, w: np.ndarray, a: np.ndarray, b: np.ndarray, n_a: int, n_b: int,
              prec_a: float, prec_b: float) -> _Hessian | None:
        da = np.bincount(a, weights=w, minlength=n_a) + prec_a
        db = np.bincount(b, weights=w, minlength=n_b) + prec_b
        c = np.bincount(a * n_b + b, weights=w, minlength=n_a * n_b).reshape(n_a, n_b)
        if np.any(da <= 0):
            return None
        s = np.diag(db) - c.T @ (c / da[:, None])
        try:
            chol = linalg.cho_factor(s, lower=True, check_finite=False)
        except linalg.LinAlgError:
            return None
        logdet = float(np.log(da).sum() + 2 * np.log(np.diag(chol[0])).sum())
        return cls(da, c, chol, logdet)

    def solve(self, ga: np.ndarray, gb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """H^-1 [ga; gb] (ga, gb may be matrices with one column per right-hand side)."""
        da = self.da if ga.ndim == 1 else self.da[:, None]
        xb = linalg.cho_solve(self.chol, gb - self.c.T @ (ga / da), check_finite=False)
        return (ga - self.c @ xb) / da, xb

    def inverse_parts(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """diag of the rater block of H^-1, the character block, and the cross block."""
        g = self.c / self.da[:, None]
        s_inv = linalg.cho_solve(self.chol, np.eye(len(self.chol[0])), check_finite=False)
        gs = g @ s_inv
        return 1.0 / self.da + np.einsum("ij,ij->i", gs, g), s_inv, -gs


class _Problem:
    """The Laplace objective of one data set, with the modes of the last evaluation kept as
    the next inner solve's start."""

    def __init__(self, y: np.ndarray, x: np.ndarray, a: np.ndarray, b: np.ndarray) -> None:
        self.obs = _Observations.of(y)
        self.x, self.a, self.b = x, a, b
        self.n_a, self.n_b = int(a.max()) + 1, int(b.max()) + 1
        self.has_k1, self.has_k2 = bool(self.obs.zero.any()), bool(self.obs.one.any())
        self.p = x.shape[1]
        self.modes = (np.zeros(self.n_a), np.zeros(self.n_b))

    def unpack(self, theta: np.ndarray) -> tuple[np.ndarray, float, float, float, float, float]:
        """beta, log s_a, log s_b, log phi, k1, k2 from the natural parameter vector."""
        p = self.p
        beta, lsa, lsb, lphi = theta[:p], theta[p], theta[p + 1], theta[p + 2]
        rest = list(theta[p + 3:])
        k1 = rest.pop(0) if self.has_k1 else -np.inf
        k2 = rest.pop(0) if self.has_k2 else np.inf
        return beta, lsa, lsb, lphi, k1, k2

    def modes_at(self, beta: np.ndarray, lsa: float, lsb: float, lphi: float, k1: float, k2: float,
                 tol: float = 1e-10, max_iter: int = 100):
        """The random-effect modes (Newton with step halving), the terms and the Hessian there."""
        prec_a, prec_b = np.exp(-2 * lsa), np.exp(-2 * lsb)
        fixed = self.x @ beta
        u, v = (m.copy() for m in self.modes)

        def joint(u, v, derivatives=True):
            # A trial step far out (mu rounding to 0 or 1) gives NaN: it is rejected as worse below.
            with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
                terms = observation_terms(fixed + u[self.a] + v[self.b], self.obs, k1, k2, lphi, derivatives)
                value = float(terms["ll"].sum() - 0.5 * prec_a * u @ u - 0.5 * prec_b * v @ v)
            return (value if np.isfinite(value) else -np.inf), terms

        value, terms = joint(u, v)
        for _ in range(max_iter):
            ga = np.bincount(self.a, weights=terms["d1"], minlength=self.n_a) - prec_a * u
            gb = np.bincount(self.b, weights=terms["d1"], minlength=self.n_b) - prec_b * v
            w = -terms["d2"]
            hess = _Hessian.build(w, self.a, self.b, self.n_a, self.n_b, prec_a, prec_b)
            if hess is None:  # not concave here: a gradient step with the prior's curvature
                hess = _Hessian.build(np.maximum(w, 0.0), self.a, self.b, self.n_a, self.n_b, prec_a, prec_b)
            step_a, step_b = hess.solve(ga, gb)
            decrement = float(ga @ step_a + gb @ step_b)
            if decrement < tol:
                break
            t = 1.0
            while True:
                new_value, new_terms = joint(u + t * step_a, v + t * step_b)
                if new_value >= value - 1e-12 * abs(value) or t < 1e-8:
                    break
                t /= 2
            u, v, value, terms = u + t * step_a, v + t * step_b, new_value, new_terms
        hess = _Hessian.build(-terms["d2"], self.a, self.b, self.n_a, self.n_b, prec_a, prec_b)
        if hess is None:
            raise ModelError("the ordered beta model's random-effect modes are not a maximum here")
        self.modes = (u, v)
        return u, v, value, terms, hess

    def objective(self, theta: np.ndarray, gradient: bool = True):
        """Minus the Laplace log-likelihood and (optionally) its exact gradient."""
        beta, lsa, lsb, lphi, k1, k2 = self.unpack(theta)
        u, v, value, terms, hess = self.modes_at(beta, lsa, lsb, lphi, k1, k2)
        loglik = value - self.n_a * lsa - self.n_b * lsb - 0.5 * hess.logdet
        if not np.isfinite(loglik):  # a trial point the optimiser will step back from
            self.modes = (np.zeros(self.n_a), np.zeros(self.n_b))
            return np.inf if not gradient else (np.inf, np.zeros(len(theta)))
        if not gradient:
            return -loglik
        a, b, x = self.a, self.b, self.x
        prec_a, prec_b = np.exp(-2 * lsa), np.exp(-2 * lsb)
        inv_a, inv_b, inv_ab = hess.inverse_parts()
        s = inv_a[a] + np.diag(inv_b)[b] + 2 * inv_ab[a, b]   # z_i' H^-1 z_i
        w3 = -terms["d3"]                                       # dw/deta, w = -d2
        w = -terms["d2"]

        def through_modes(ra: np.ndarray, rb: np.ndarray) -> np.ndarray:
            """z_i' H^-1 [ra; rb]: how eta moves with the modes."""
            ma, mb = hess.solve(ra, rb)
            return ma[a] + mb[b]

        grad = []
        # beta: d eta / d beta = x - Z H^-1 Z'(w x)
        wx = w[:, None] * x
        ra = np.column_stack([np.bincount(a, weights=wx[:, j], minlength=self.n_a) for j in range(self.p)])
        rb = np.column_stack([np.bincount(b, weights=wx[:, j], minlength=self.n_b) for j in range(self.p)])
        deta = x - through_modes(ra, rb)
        grad.extend(terms["d1"] @ x - 0.5 * (s * w3) @ deta)
        # log s_a, log s_b: the prior's terms
        for level, prec, modes, inv_diag, n_levels in ((0, prec_a, u, inv_a, self.n_a),
                                                       (1, prec_b, v, np.diag(inv_b), self.n_b)):
            rhs = 2 * prec * modes
            zeros = np.zeros(self.n_b if level == 0 else self.n_a)
            deta = through_modes(rhs, zeros) if level == 0 else through_modes(zeros, rhs)
            direct = prec * modes @ modes - n_levels
            grad.append(direct - 0.5 * ((s * w3) @ deta - 2 * prec * inv_diag.sum()))
        # log phi and the cutpoints: observation-level parameters
        names = ["lphi"] + (["k1"] if self.has_k1 else []) + (["k2"] if self.has_k2 else [])
        for name in names:
            d1 = terms[f"d1_{name}"]
            deta = through_modes(np.bincount(a, weights=d1, minlength=self.n_a),
                                 np.bincount(b, weights=d1, minlength=self.n_b))
            dw = -terms[f"d2_{name}"] + w3 * deta
            grad.append(terms[f"ll_{name}"].sum() - 0.5 * s @ dw)
        return -loglik, -np.asarray(grad, dtype=float)


@dataclass(frozen=True)
class OrderedBetaFit:
    """The engine's result; :class:`hlstudy.models.OrderedBetaModel` presents it.

    ``theta`` is glmmTMB's parameter vector (beta, log s_rater, log s_character, log phi,
    the identified cutpoints), ``cov`` its covariance (inverse Hessian of the Laplace
    objective, rows and columns of a parameter at its bound are NaN)."""

    names: tuple[str, ...]
    theta: np.ndarray
    cov: np.ndarray
    loglik: float
    modes: tuple[np.ndarray, np.ndarray]
    n: int
    n_at_0: int
    n_at_1: int
    has_k1: bool
    has_k2: bool
    levels: tuple[int, int]
    converged: bool
    iterations: int
    singular: bool

    @property
    def beta(self) -> np.ndarray:
        return self.theta[:len(self.names)]

    @property
    def sd(self) -> tuple[float, float]:
        p = len(self.names)
        return float(np.exp(self.theta[p])), float(np.exp(self.theta[p + 1]))

    @property
    def phi(self) -> float:
        return float(np.exp(self.theta[len(self.names) + 2]))

    @property
    def cutpoints(self) -> tuple[float, float]:
        rest = list(self.theta[len(self.names) + 3:])
        k1 = float(rest.pop(0)) if self.has_k1 else -np.inf
        k2 = float(rest.pop(0)) if self.has_k2 else np.inf
        return k1, k2


def _starts(y: np.ndarray, x: np.ndarray, has_k1: bool, has_k2: bool) -> np.ndarray:
    """A start from the data's moments: the intercept at the middle values' mean logit."""
    mid = y[(y > 0) & (y < 1)]
    mean = float(np.clip(mid.mean() if len(mid) else 0.5, 0.02, 0.98))
    var = float(mid.var()) if len(mid) > 1 else mean * (1 - mean) / 3
    phi = max(mean * (1 - mean) / max(var, 1e-6) - 1, 0.5)
    beta, _, _, _ = np.linalg.lstsq(x, np.full(len(y), special.logit(mean)), rcond=None)
    cuts = []
    if has_k1:
        cuts.append(special.logit(mean) - special.logit(1 - np.clip(np.mean(y == 0), 1e-3, 0.5)))
    if has_k2:
        cuts.append(special.logit(mean) - special.logit(np.clip(np.mean(y == 1), 1e-3, 0.5)))
    return np.concatenate([beta, [np.log(0.5), np.log(0.5), np.log(phi)], cuts])


def fit_ordered_beta(y: np.ndarray, x: np.ndarray, a: np.ndarray, b: np.ndarray,
                     names: list[str]) -> OrderedBetaFit:
    """Fit the ordered beta model with crossed random intercepts to y in [0, 1].

    ``a`` and ``b`` are integer codes 0..levels-1 (``a`` the factor with more levels).

    >>> rng = np.random.default_rng(1)
    >>> a, b = np.repeat(np.arange(8), 10), np.tile(np.arange(10), 8)
    >>> eta = 0.5 + rng.normal(0, 0.5, 8)[a] + rng.normal(0, 0.3, 10)[b]
    >>> y = special.expit(eta + rng.normal(0, 0.6, 80)).round(2)
    >>> fit = fit_ordered_beta(y, np.ones((80, 1)), a, b, ["(Intercept)"])
    >>> fit.n_at_0, fit.n_at_1, fit.cutpoints
    (0, 0, (-inf, inf))
    >>> round(float(fit.beta[0]), 2)
    0.51
    """
    from threadpoolctl import threadpool_limits

    y = np.asarray(y, dtype=float)
    if np.any(~np.isfinite(y)) or y.min() < 0 or y.max() > 1:
        raise ModelError("the ordered beta model needs every response within its bounds")
    # The matrices are characters-sized: a threaded BLAS only adds its start-up cost (x100).
    with threadpool_limits(1):
        return _fit(y, np.asarray(x, dtype=float), np.asarray(a), np.asarray(b), names)


def _fit(y: np.ndarray, x: np.ndarray, a: np.ndarray, b: np.ndarray, names: list[str]) -> OrderedBetaFit:
    problem = _Problem(y, x, a, b)
    p = x.shape[1]
    start = _starts(y, problem.x, problem.has_k1, problem.has_k2)
    cut_at = p + 3
    both = problem.has_k1 and problem.has_k2

    # The optimiser works with k2 = k1 + exp(gap) so that the cutpoints stay ordered.
    def to_natural(z: np.ndarray) -> np.ndarray:
        if not both:
            return z
        theta = z.copy()
        theta[cut_at + 1] = z[cut_at] + np.exp(z[cut_at + 1])
        return theta

    def to_internal(theta: np.ndarray) -> np.ndarray:
        if not both:
            return theta
        z = theta.copy()
        z[cut_at + 1] = np.log(max(theta[cut_at + 1] - theta[cut_at], 1e-8))
        return z

    def internal_objective(z: np.ndarray):
        theta = to_natural(z)
        value, grad = problem.objective(theta)
        if both:
            grad = grad.copy()
            grad[cut_at] += grad[cut_at + 1]
            grad[cut_at + 1] *= np.exp(z[cut_at + 1])
        return value, grad

    bounds = [(None, None)] * p + [(LOG_SD_FLOOR, 5.0), (LOG_SD_FLOOR, 5.0), (-10.0, 15.0)]
    bounds += [(None, None)] * (len(start) - cut_at)
    result = optimize.minimize(internal_objective, to_internal(start), jac=True, method="L-BFGS-B",
                               bounds=bounds, options={"maxiter": 1000, "ftol": 1e-15, "gtol": 1e-9})
    theta = to_natural(result.x)
    loglik = -problem.objective(theta, gradient=False)
    modes = problem.modes
    at_bound = np.zeros(len(theta), dtype=bool)
    at_bound[p:p + 2] = theta[p:p + 2] <= LOG_SD_FLOOR + 1e-6
    free = np.flatnonzero(~at_bound)
    steps = 1e-5 * np.maximum(1.0, np.abs(theta[free]))
    hess = np.zeros((len(free), len(free)))
    for j, (i, h) in enumerate(zip(free, steps, strict=True)):
        up, down = theta.copy(), theta.copy()
        up[i] += h
        down[i] -= h
        hess[:, j] = (problem.objective(up)[1][free] - problem.objective(down)[1][free]) / (2 * h)
    hess = (hess + hess.T) / 2
    cov = np.full((len(theta), len(theta)), np.nan)
    try:
        cov[np.ix_(free, free)] = linalg.inv(hess)
    except linalg.LinAlgError:
        pass
    problem.modes = modes
    return OrderedBetaFit(tuple(names), theta, cov, float(loglik), modes, len(y), int(problem.obs.zero.sum()),
                          int(problem.obs.one.sum()), problem.has_k1, problem.has_k2,
                          (problem.n_a, problem.n_b), bool(result.success), int(result.nit), bool(at_bound.any()))


def expected_value(eta: np.ndarray, k1: float, k2: float) -> np.ndarray:
    """E[y | eta] of the ordered beta model: P(y = 1) + P(0 < y < 1) mu.

    >>> expected_value(np.array([0.0]), -np.inf, np.inf).tolist()
    [0.5]
    """
    upper = special.expit(eta - k2) if np.isfinite(k2) else np.zeros_like(eta)
    lower = special.expit(eta - k1) if np.isfinite(k1) else np.ones_like(eta)
    return upper + (lower - upper) * special.expit(eta)


def simulate_ordered_beta(eta: np.ndarray, k1: float, k2: float, phi: float, rng: np.random.Generator) -> np.ndarray:
    """Draw y in [0, 1] from the ordered beta model at linear predictor ``eta``.

    >>> y = simulate_ordered_beta(np.zeros(10_000), -2.0, 2.0, 5.0, np.random.default_rng(0))
    >>> round(float((y == 0).mean()), 2), round(float((y == 1).mean()), 2)
    (0.12, 0.12)
    """
    u = rng.random(len(eta))
    p0 = 1 - special.expit(eta - k1)
    p1 = special.expit(eta - k2)
    mu = special.expit(eta)
    middle = rng.beta(mu * phi, (1 - mu) * phi)
    return np.where(u < p0, 0.0, np.where(u < p0 + p1, 1.0, middle))
