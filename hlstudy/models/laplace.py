"""The Laplace approximation of a generalised mixed model with lme4-style random terms, for
any observation model that gives its log-likelihood and derivatives in the linear predictor.

    eta = X beta + Z Lambda(theta) v,   v ~ N(0, I),   y_i | eta_i ~ family(eta_i, psi)

``Lambda`` is block diagonal: one lower-triangular q x q factor per grouping factor, repeated
over its levels (``theta`` are its entries, as lme4's :class:`~hlstudy.models.blocks.Block`
templates lay them out; for a model without a residual scale they are the absolute, not the
relative, Cholesky factor of each term's covariance).  The spherical effects ``v`` keep the
approximation defined on the boundary (a zero variance, a correlation of +-1).

    log L(beta, theta, psi) ~ sum_i log p(y_i | eta_i(v^)) - |v^|^2 / 2 - log det H / 2,
    H = M'WM + I,  M = Z Lambda,  W = -d2 log p / d eta^2,  v^ the mode (Newton)

This is what glmmTMB's ``ordbeta`` family maximises and what ``ordinal::clmm`` maximises with
``nAGQ = 1``; with a single scalar random term, ``nagq > 1`` replaces it by adaptive
Gauss-Hermite quadrature around each level's mode (clmm's ``nAGQ``).

H is factored by :class:`hlstudy.models.blocks.BlockedCholesky`, the factorisation lme4's system
is solved with too: the grouping factor with the most random effects is eliminated level by
level (its part of H is block diagonal), the rest through one dense Schur complement.  The
gradient of the Laplace objective is exact (the mode's implicit derivative and the
log-determinant's third-derivative term, as TMB's automatic differentiation gives it); the fit
runs through :func:`hlstudy.models.optimise.minimise` (quasi-Newton, then Newton steps until the
optimum stops moving, a standard deviation on its bound exactly 0), and the standard errors
come from the Hessian of that objective by central differences of the gradient at the optimum,
as glmmTMB's ``sdreport`` does.
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy import linalg, sparse, special

from hlstudy.models.blocks import Block, BlockedCholesky, canonical_theta, first_block, redundant_theta
from hlstudy.models.design import ModelError
from hlstudy.models.optimise import minimise
from hlstudy.parallel import blas_threads

#: Below this a diagonal entry of Lambda (an SD on the model's scale) is on its boundary.
BOUNDARY_TOL = 1e-6
#: Largest random-effects count outside the first grouping factor times that factor's effects:
#: the gradient keeps one (levels x q x rest) matrix.
MAX_CROSS_ENTRIES = 40_000_000


@dataclass(frozen=True)
class Terms:
    """Per observation: the log-likelihood ``ll`` and its first three derivatives in eta; per
    observation and family parameter (columns): ``ll_p``, ``d1_p``, ``d2_p``, the derivatives of
    ``ll``, ``d1`` and ``d2`` in that parameter."""

    ll: np.ndarray
    d1: np.ndarray
    d2: np.ndarray
    d3: np.ndarray | None = None
    ll_p: np.ndarray | None = None
    d1_p: np.ndarray | None = None
    d2_p: np.ndarray | None = None
    #: The weights of the approximation's log-determinant and their derivative in eta, when they
    #: are not -d2 and -d3: lme4's glmer takes the expected (Fisher) information
    #: (dmu/deta)^2 / V(mu) there, which differs from the observed one for a non-canonical link.
    w: np.ndarray | None = None
    dw: np.ndarray | None = None

    @property
    def det_weights(self) -> np.ndarray:
        """The weights of log det(M'WM + I)."""
        return -self.d2 if self.w is None else self.w

    @property
    def det_weights_derivative(self) -> np.ndarray:
        """Their derivative in eta."""
        return -self.d3 if self.dw is None else self.dw


class Family(Protocol):
    """An observation model: its parameters ``psi`` (natural scale), a free internal scale for the
    optimiser, and the per-observation terms."""

    n_params: int

    def terms(self, eta: np.ndarray, psi: np.ndarray, order: int = 2) -> Terms:
        """``order`` 0: ``ll`` alone; 1: also ``d1``, ``d2``; 2: everything."""

    def to_internal(self, psi: np.ndarray) -> np.ndarray: ...

    def to_natural(self, z: np.ndarray) -> np.ndarray: ...

    def jacobian(self, z: np.ndarray) -> np.ndarray: ...

    def internal_bounds(self) -> list[tuple[float | None, float | None]]: ...


@dataclass(frozen=True)
class LaplaceFit:
    """The maximum of the Laplace (or AGQ) likelihood.

    ``beta``, ``theta`` (Lambda's entries), ``psi`` (the family's parameters); ``cov`` the
    covariance of (beta, theta, psi) from the inverse Hessian (NaN rows for a theta on its
    boundary); ``modes`` each block's conditional modes b = Lambda v (levels x q), in the order
    the blocks were given."""

    beta: np.ndarray
    theta: np.ndarray
    psi: np.ndarray
    cov: np.ndarray
    loglik: float
    modes: tuple[np.ndarray, ...]
    n: int
    nagq: int
    converged: bool
    iterations: int
    gradient: float
    boundary: tuple[int, ...]

    @property
    def singular(self) -> bool:
        """A random-effect SD at zero."""
        return bool(self.boundary)


@functools.lru_cache(maxsize=16)
def _hermite(nagq: int) -> tuple[np.ndarray, np.ndarray]:
    return np.polynomial.hermite.hermgauss(nagq)


class LaplaceProblem:
    """The Laplace objective of one data set and family; the modes of the last evaluation are
    the next inner solve's start.

    ``blocks`` as :class:`~hlstudy.models.blocks.Block` (their templates index ``theta``)."""

    def __init__(self, x: np.ndarray, blocks: list[Block] | tuple[Block, ...], family: Family,
                 n_theta: int) -> None:
        self.x = np.asarray(x, dtype=float)
        self.n, self.p = self.x.shape
        self.family = family
        self.blocks = tuple(blocks)
        self.n_theta = n_theta
        self.first = first_block(self.blocks)
        order = [self.first] + [i for i in range(len(self.blocks)) if i != self.first]
        self.order = order
        starts, at = {}, 0
        for i in order:
            starts[i] = at
            at += self.blocks[i].levels * self.blocks[i].q
        self.starts, self.n_v = starts, at
        f = self.blocks[self.first]
        self.kq = f.levels * f.q
        self.r = self.n_v - self.kq
        if f.levels * f.q * self.r > MAX_CROSS_ENTRIES:
            raise ModelError(f"{f.levels:,} x {f.q} random effects in the largest grouping factor and {self.r:,} in "
                             "the others are more than this engine holds in memory; simplify the random part")
        # each observation's columns of H among the other blocks, in the rest's numbering
        rest = [i for i in order if i != self.first]
        self.rest_columns = (np.column_stack([starts[i] - self.kq + self.blocks[i].codes[:, None] * self.blocks[i].q
                                              + np.arange(self.blocks[i].q)[None, :] for i in rest])
                             if rest else np.zeros((self.n, 0), dtype=np.int64))
        self.rest_slices = {}
        at = 0
        for i in rest:
            self.rest_slices[i] = slice(at, at + self.blocks[i].q)
            at += self.blocks[i].q
        self.positions = []   # (block, row, column) of each theta entry
        for i, b in enumerate(self.blocks):
            for row in range(b.q):
                for col in range(b.q):
                    if b.template[row, col] >= 0:
                        self.positions.append((int(b.template[row, col]), i, row, col))
        self.positions.sort()
        self.diagonal = np.array([row == col for _, _, row, col in self.positions], dtype=bool)
        self.v = np.zeros(self.n_v)
        self._m_indices = np.column_stack([self.starts[i] + b.codes[:, None] * b.q + np.arange(b.q)[None, :]
                                           for i, b in enumerate(self.blocks)]).ravel().astype(np.int64)
        width = sum(b.q for b in self.blocks)
        self._m_indptr = np.arange(0, self.n * width + 1, width, dtype=np.int64)

    # -- the random-effect design ------------------------------------------------------------
    def design(self, theta: np.ndarray) -> tuple[list[np.ndarray], sparse.csr_matrix]:
        """Each block's rows of M = Z Lambda (n x q) and M as one sparse matrix (one row per
        observation, its blocks' columns in block order)."""
        parts = [b.z @ b.factor(theta) for b in self.blocks]
        big = sparse.csr_matrix((np.column_stack(parts).ravel(), self._m_indices, self._m_indptr),
                                shape=(self.n, self.n_v))
        return parts, big

    def _rest_values(self, parts: list[np.ndarray]) -> np.ndarray:
        rest = [parts[i] for i in self.order[1:]]
        return np.column_stack(rest) if rest else np.zeros((self.n, 0))

    def factor(self, w: np.ndarray, parts: list[np.ndarray]) -> BlockedCholesky:
        """H = M'WM + I at observation weights ``w``."""
        f = self.blocks[self.first]
        mf, codes, k, q, r = parts[self.first], f.codes, f.levels, f.q, self.r
        a = np.empty((k, q, q))
        for i in range(q):
            for j in range(i, q):
                a[:, i, j] = a[:, j, i] = np.bincount(codes, weights=w * mf[:, i] * mf[:, j], minlength=k)
        a += np.eye(q)
        c = np.zeros((k, q, r))
        d = np.eye(r)
        if r:
            cols, vals = self.rest_columns, self._rest_values(parts) * w[:, None]
            flat = codes[:, None] * r + cols
            for i in range(q):
                c[:, i, :] = np.bincount(flat.ravel(), weights=(vals * mf[:, [i]]).ravel(),
                                         minlength=k * r).reshape(k, r)
            vals_raw = self._rest_values(parts)
            pair = (cols[:, :, None] * r + cols[:, None, :]).ravel()
            d += np.bincount(pair, weights=(vals[:, :, None] * vals_raw[:, None, :]).ravel(),
                             minlength=r * r).reshape(r, r)
        return BlockedCholesky(a, c.reshape(k * q, r), d)

    # -- the inner problem --------------------------------------------------------------------
    def modes(self, beta: np.ndarray, theta: np.ndarray, psi: np.ndarray, tol: float = 1e-11,
              max_iter: int = 200, order: int = 2):
        """The mode of v (Newton with step halving), the terms there (up to ``order``: 2 for
        the gradient) and H factored there."""
        parts, m = self.design(theta)
        fixed = self.x @ beta
        v = self.v.copy()

        def joint(v: np.ndarray, level: int = 1):
            with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
                t = self.family.terms(fixed + m @ v, psi, order=level)
                value = float(t.ll.sum() - 0.5 * v @ v)
            return (value if np.isfinite(value) else -np.inf), t

        value, t = joint(v)
        if not np.isfinite(value):
            v = np.zeros(self.n_v)
            value, t = joint(v)
        done = False   # the terms at v are already of the order asked
        for _ in range(max_iter):
            g = m.T @ t.d1 - v
            w = -t.d2
            try:
                h = self.factor(w, parts)
            except np.linalg.LinAlgError:   # not concave here: the step of the concave part
                h = self.factor(np.maximum(w, 0.0), parts)
            step = h.solve(g)
            decrement = float(g @ step)
            if decrement < tol:
                # converged to ~sqrt(tol); one more full step (quadratic) makes the mode exact to
                # rounding, which the exact gradient needs
                if decrement > 0:
                    v = v + step
                    value, t = joint(v, order)
                    done = True
                break
            s = 1.0
            while True:
                new_value, new_t = joint(v + s * step)
                if new_value >= value - 1e-13 * abs(value) or s < 1e-10:
                    break
                s /= 2
            if new_value < value - 1e-13 * abs(value):
                break
            v, value, t = v + s * step, new_value, new_t
        if not done and order > 1:
            with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
                t = self.family.terms(fixed + m @ v, psi, order=order)
        h = self.factor(-t.d2, parts)
        self.v = v
        return v, value, t, h, parts, m

    def det_factor(self, t: Terms, h: BlockedCholesky, parts: list[np.ndarray]) -> BlockedCholesky:
        """The factor whose log-determinant the approximation takes: ``h`` itself, unless the
        family's determinant weights differ from its observed information (:class:`Terms`)."""
        return h if t.w is None else self.factor(t.w, parts)

    def unpack(self, params: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p, nt = self.p, self.n_theta
        return params[:p], params[p:p + nt], params[p + nt:]

    def loglik(self, params: np.ndarray, nagq: int = 1) -> float:
        """The Laplace (``nagq`` 1) or adaptive Gauss-Hermite log-likelihood at natural params."""
        beta, theta, psi = self.unpack(params)
        try:
            v, value, t, h, parts, m = self.modes(beta, theta, psi, order=1)
        except (np.linalg.LinAlgError, ValueError):
            self.v = np.zeros(self.n_v)
            return -np.inf
        h = self.det_factor(t, h, parts)
        if nagq <= 1:
            out = value - 0.5 * h.logdet
        else:
            out = self._quadrature(beta, theta, psi, v, h, nagq)
        return float(out) if np.isfinite(out) else -np.inf

    def _quadrature(self, beta, theta, psi, v, h: BlockedCholesky, nagq: int) -> float:
        """Adaptive Gauss-Hermite over each level of the single scalar random term."""
        b = self.blocks[0]
        nodes, weights = _hermite(nagq)
        curvature = h.chol_a[:, 0, 0] ** 2
        scale = np.sqrt(2.0 / curvature)
        lam = b.factor(theta)[0, 0]
        fixed = self.x @ beta
        logs = np.empty((b.levels, nagq))
        for k in range(nagq):
            point = v + scale * nodes[k]
            with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
                ll = self.family.terms(fixed + b.z[:, 0] * lam * point[b.codes], psi, order=0).ll
            logs[:, k] = np.bincount(b.codes, weights=ll, minlength=b.levels) - 0.5 * point ** 2
        total = special.logsumexp(logs + np.log(weights) + nodes ** 2, axis=1)
        return float(np.sum(total + np.log(scale) - 0.5 * np.log(2 * np.pi)))

    def gradient(self, params: np.ndarray) -> tuple[float, np.ndarray]:
        """The Laplace log-likelihood and its exact gradient in (beta, theta, psi)."""
        beta, theta, psi = self.unpack(params)
        v, value, t, h, parts, m = self.modes(beta, theta, psi)
        det = self.det_factor(t, h, parts)
        loglik = value - 0.5 * det.logdet
        n, p, nt, npsi = self.n, self.p, self.n_theta, len(psi)
        total = p + nt + npsi
        w, w3 = t.det_weights, t.det_weights_derivative
        # s_i = m_i D^-1 m_i' and, per block, the active part of D^-1 m_i' (D: the determinant's
        # factor; the mode's implicit derivative below solves with the observed information H)
        y_parts = self._active_inverse(det, parts)
        s = sum(np.einsum("na,na->n", parts[i], y_parts[i]) for i in range(len(self.blocks)))
        d_eta = np.zeros((n, total))
        d_eta[:, :p] = self.x
        rhs = np.zeros((self.n_v, total))
        extra = np.zeros(total)
        direct = np.zeros(total)
        dw_direct = np.zeros((n, total))
        for k, (_, i, row, col) in enumerate(self.positions):
            b = self.blocks[i]
            v_block = v[self.starts[i]:self.starts[i] + b.levels * b.q].reshape(b.levels, b.q)
            d_eta[:, p + k] = b.z[:, row] * v_block[b.codes, col]
            rhs[self.starts[i] + col + b.q * np.arange(b.levels), p + k] = np.bincount(
                b.codes, weights=t.d1 * b.z[:, row], minlength=b.levels)
            extra[p + k] = 2 * float(np.sum(w * b.z[:, row] * y_parts[i][:, col]))
        if npsi:
            direct[p + nt:] = t.ll_p.sum(axis=0)
            dw_direct[:, p + nt:] = -t.d2_p
        rhs += m.T @ (t.d2[:, None] * d_eta)
        if npsi:
            rhs[:, p + nt:] += m.T @ t.d1_p
        d_v = h.solve(rhs)
        total_eta = d_eta + m @ d_v
        dw = dw_direct + w3[:, None] * total_eta
        grad = direct + t.d1 @ d_eta - 0.5 * (s @ dw + extra)
        return float(loglik), grad

    def _active_inverse(self, h: BlockedCholesky, parts: list[np.ndarray]) -> list[np.ndarray]:
        """Per block, each observation's entries of H^-1 m_i' at that block's columns of its level."""
        f = self.blocks[self.first]
        pmat, kk, s_inv = h.inverse_parts()
        kk = kk.reshape(f.levels, f.q, self.r)
        a = parts[self.first]
        out: list[np.ndarray] = [None] * len(self.blocks)  # type: ignore[list-item]
        y_first = np.einsum("nab,nb->na", pmat[f.codes], a)
        if self.r:
            b_vals = self._rest_values(parts)
            cols = self.rest_columns
            k_at = kk[f.codes[:, None], :, cols]            # (n, Qr, q)
            y_first -= np.einsum("nja,nj->na", k_at, b_vals)
            s_at = s_inv[cols[:, :, None], cols[:, None, :]]  # (n, Qr, Qr)
            y_rest = np.einsum("njk,nk->nj", s_at, b_vals) - np.einsum("nja,na->nj", k_at, a)
            for i, sl in self.rest_slices.items():
                out[i] = y_rest[:, sl]
        out[self.first] = y_first
        return out

    def block_modes(self, theta: np.ndarray) -> tuple[np.ndarray, ...]:
        """b = Lambda v per block (levels x q) at the last mode."""
        out = []
        for i, b in enumerate(self.blocks):
            v_block = self.v[self.starts[i]:self.starts[i] + b.levels * b.q].reshape(b.levels, b.q)
            out.append(v_block @ b.factor(theta).T)
        return tuple(out)


def fit_laplace(x: np.ndarray, blocks: list[Block], n_theta: int, family: Family, psi_start: np.ndarray,
                beta_start: np.ndarray | None = None, *, nagq: int = 1, theta_start: np.ndarray | None = None
                ) -> LaplaceFit:
    """Maximise the Laplace (or, for one scalar random term, AGQ) likelihood.

    >>> from hlstudy.models.blocks import Block
    >>> class Poisson:
    ...     n_params = 0
    ...     def __init__(self, y): self.y = y
    ...     def terms(self, eta, psi, order=2):
    ...         mu = np.exp(eta)
    ...         return Terms(self.y * eta - mu - special.gammaln(self.y + 1), self.y - mu, -mu, -mu,
    ...                      np.zeros((len(eta), 0)), np.zeros((len(eta), 0)), np.zeros((len(eta), 0)))
    ...     def to_internal(self, psi): return psi
    ...     def to_natural(self, z): return z
    ...     def jacobian(self, z): return np.eye(0)
    ...     def internal_bounds(self): return []
    >>> rng = np.random.default_rng(3)
    >>> g = np.repeat(np.arange(20), 10)
    >>> y = rng.poisson(np.exp(1 + rng.normal(0, 0.5, 20)[g])).astype(float)
    >>> block = Block(g, 20, np.ones((200, 1)), np.zeros((1, 1), dtype=int))
    >>> fit = fit_laplace(np.ones((200, 1)), [block], 1, Poisson(y), np.zeros(0))
    >>> round(float(fit.beta[0]), 3), round(float(fit.theta[0]), 3)
    (0.92, 0.59)
    """
    problem = LaplaceProblem(x, blocks, family, n_theta)
    if nagq > 1 and not (len(blocks) == 1 and blocks[0].q == 1):
        raise ModelError("adaptive Gauss-Hermite quadrature (nagq > 1) needs a single random intercept term; "
                         "use nagq=1 (the Laplace approximation) with several")
    p = problem.p
    beta0 = np.zeros(p) if beta_start is None else np.asarray(beta_start, dtype=float)
    theta0 = np.where(problem.diagonal, 0.5, 0.0) if theta_start is None else np.asarray(theta_start, dtype=float)
    z0 = np.concatenate([beta0, theta0, family.to_internal(np.asarray(psi_start, dtype=float))])
    cut = p + n_theta

    def natural(z: np.ndarray) -> np.ndarray:
        return np.concatenate([z[:cut], family.to_natural(z[cut:])])

    def objective(z: np.ndarray) -> tuple[float, np.ndarray]:
        """-loglik and its gradient in the optimiser's coordinates (the family's internal ones)."""
        value, grad = _loglik(problem, natural(z))
        grad = grad.copy()
        grad[cut:] = family.jacobian(z[cut:]).T @ grad[cut:]
        return -value, -grad

    def natural_objective(params: np.ndarray) -> tuple[float, np.ndarray]:
        value, grad = _loglik(problem, params)
        return -value, -grad

    block_list = list(blocks)

    def canonical(params: np.ndarray) -> np.ndarray:
        out = params.copy()
        out[p:cut] = canonical_theta(block_list, params[p:cut])
        return out

    def dependent(held: np.ndarray) -> np.ndarray:
        out = np.zeros(len(held), dtype=bool)
        out[p:cut] = redundant_theta(block_list, held[p:cut])
        return out

    internal = list(family.internal_bounds())
    lower = np.array([-np.inf] * p + [0.0 if d else -np.inf for d in problem.diagonal]
                     + [-np.inf if lo is None else lo for lo, _ in internal])
    upper = np.array([np.inf] * (p + n_theta) + [np.inf if hi is None else hi for _, hi in internal])
    natural_lower = np.concatenate([lower[:cut], np.full(len(internal), -np.inf)])
    with blas_threads(1):
        if nagq > 1:   # from the Laplace optimum, close to the quadrature's
            laplace = fit_laplace(x, blocks, n_theta, family, psi_start, beta_start, theta_start=theta_start)
            return _quadrature_fit(problem, laplace, nagq)
        # the quasi-Newton search where the family's parameters stay in order (its internal
        # coordinates), then Newton on the exact gradient in the natural ones, whose Hessian at
        # the optimum is the one the standard errors need (glmmTMB's sdreport)
        search = minimise(objective, z0, lower, upper, newton=False, hessian=False)
        opt = minimise(natural_objective, canonical(natural(search.x)), natural_lower, search=False,
                       canonical=canonical, dependent=dependent)
        params = opt.x
        loglik = problem.loglik(params)
        theta = params[p:cut]
    boundary = tuple(int(k) for k in np.flatnonzero(opt.held[p:cut] & problem.diagonal))
    cov = np.full((len(params), len(params)), np.nan)
    free = opt.free
    if opt.hessian is not None and np.all(np.isfinite(opt.hessian)):
        try:
            with warnings.catch_warnings():   # a separated coefficient's flat direction: said as "not estimable"
                warnings.simplefilter("ignore", linalg.LinAlgWarning)
                cov[np.ix_(free, free)] = linalg.inv(opt.hessian)
        except linalg.LinAlgError:
            pass
    grad_norm = float(np.max(np.abs(opt.gradient[free]))) if len(free) else 0.0
    modes = problem.block_modes(theta)
    return LaplaceFit(params[:p], theta, params[cut:], cov, float(loglik), modes, problem.n, 1,
                      bool(opt.stationary), int(opt.evaluations), grad_norm, boundary)


def _loglik(problem: LaplaceProblem, params: np.ndarray) -> tuple[float, np.ndarray]:
    """The Laplace log-likelihood and its exact gradient at natural ``params`` (-inf where the
    inner problem cannot be solved there: far out, never the optimum)."""
    try:
        value, grad = problem.gradient(params)
    except (np.linalg.LinAlgError, ValueError):
        problem.v = np.zeros(problem.n_v)
        return -np.inf, np.zeros(len(params))
    if not (np.isfinite(value) and np.all(np.isfinite(grad))):
        problem.v = np.zeros(problem.n_v)
        return -np.inf, np.zeros(len(params))
    return value, grad


def _boundary(problem: LaplaceProblem, params: np.ndarray) -> tuple[tuple[int, ...], np.ndarray]:
    """The theta entries on their boundary (an SD at zero) and the indices of the free params."""
    theta = params[problem.p:problem.p + problem.n_theta]
    boundary = tuple(int(k) for k in np.flatnonzero(problem.diagonal & (np.abs(theta) < BOUNDARY_TOL)))
    free = np.array([i for i in range(len(params)) if i - problem.p not in boundary], dtype=int)
    return boundary, free


def _newton_step(hess: np.ndarray, grad: np.ndarray) -> np.ndarray | None:
    """-H^-1 g where H is negative definite (a maximum), else None."""
    if not np.all(np.isfinite(hess)) or not np.all(np.isfinite(grad)):
        return None
    try:
        chol = linalg.cho_factor(-hess, lower=True)
    except linalg.LinAlgError:
        return None
    return linalg.cho_solve(chol, grad)


def _steps(problem: LaplaceProblem, params: np.ndarray) -> np.ndarray:
    """Finite-difference steps that never cross zero for an SD (whose sign is arbitrary)."""
    p = problem.p
    steps = 1e-5 * np.maximum(1.0, np.abs(params))
    for k in np.flatnonzero(problem.diagonal):
        steps[p + k] = min(steps[p + k], 0.5 * abs(params[p + k]))
    return steps


def _quadrature_fit(problem: LaplaceProblem, laplace: LaplaceFit, nagq: int) -> LaplaceFit:
    """Newton steps on the adaptive Gauss-Hermite likelihood from the Laplace optimum
    (gradient and final Hessian by central differences of the likelihood)."""
    from hlstudy.models.inference.satterthwaite import central_hessian

    params = np.concatenate([laplace.beta, laplace.theta, laplace.psi])
    boundary, free = _boundary(problem, params)
    steps = _steps(problem, params)[free]

    def f(values: np.ndarray) -> float:
        full = params.copy()
        full[free] = values
        return problem.loglik(full, nagq)

    def gradient(values: np.ndarray) -> np.ndarray:
        return np.array([(f(values + e) - f(values - e)) / (2 * h) for e, h in zip(np.diag(steps), steps,
                                                                                    strict=True)])

    values = params[free].copy()
    # the Laplace curvature is close enough to steer Newton; the quadrature's own gives the SEs
    hess = -linalg.inv(laplace.cov[np.ix_(free, free)]) if np.all(np.isfinite(laplace.cov[np.ix_(free, free)])) \
        else central_hessian(f, values, 10 * steps)
    grad = gradient(values)
    iterations = 0
    for iterations in range(1, 30):  # noqa: B007 - the count is reported
        step = _newton_step(hess, grad)
        if step is None:
            break
        scale = 1.0
        while f(values + scale * step) < f(values) - 1e-10 and scale > 1e-3:
            scale /= 2
        values = values + scale * step
        grad = gradient(values)
        if np.max(np.abs(scale * step)) < 1e-9:
            break
    hess = central_hessian(f, values, 10 * steps)
    params[free] = values
    loglik = problem.loglik(params, nagq)
    cov = np.full((len(params), len(params)), np.nan)
    step = _newton_step(hess, grad)
    if step is not None:
        cov[np.ix_(free, free)] = linalg.inv(-hess)
    p, cut = problem.p, problem.p + problem.n_theta
    theta = params[p:cut]
    return LaplaceFit(params[:p], theta, params[cut:], cov, float(loglik), problem.block_modes(theta), problem.n,
                      nagq, laplace.converged, laplace.iterations + iterations, float(np.max(np.abs(grad))), boundary)
