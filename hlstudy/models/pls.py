"""lme4's penalised least squares for any linear mixed model: the profiled REML criterion (or
ML deviance), its exact gradient in theta, and lmerTest's deviance in (theta, sigma) with its
exact gradient.

    y = X beta + Z b + e,   b = Lambda(theta) u,   u ~ N(0, sigma^2 I),   e ~ N(0, sigma^2 I)

(Bates, Maechler, Bolker & Walker 2015, "Fitting Linear Mixed-Effects Models Using lme4",
J Stat Softw 67(1), sec. 3).  With T = blockdiag(Lambda, I_p) and the fixed cross-products
A = [Z X]'[Z X], c = [Z X]'y, the criterion needs the Cholesky factor of

    M(theta) = T'AT + blockdiag(I_q, 0_p)

(:mod:`hlstudy.models.blocks`: the largest grouping factor eliminated level by level, the rest
through one dense Schur complement), the PLS solution s = (u, beta) = M^-1 T'c and
pwrss = y'y - c'T s.  REML: log|M| + (n - p)(1 + log(2 pi pwrss / (n - p))); ML:
log|Lambda'Z'Z Lambda + I| + n (1 + log(2 pi pwrss / n)).

**The gradient is exact.**  Lambda is linear in theta, so with T_k = dT / dtheta_k,

    d log|M| / dtheta_k = 2 tr(T_k' K),   K = A T M^-1,
    d pwrss / dtheta_k  = -2 r' T_k s,    r = A T s - c... with the sign of c - A T s = [Z X]'(y - fitted)

and each T_k repeats one entry (i, j) of a block's factor over the block's levels, so only the
sums over levels of K's and of r s''s level-diagonal q x q blocks are needed.  Those come from
the blocked factorisation: for the first block K_ll = A_ll Lambda C_ll + A_lw T C_wl with C = M^-1
(its level-diagonal and cross blocks), for the rest K_ww = (A_ww - G'G) T S^-1, G = L^-1
Lambda'Z_1'[Z_rest X] (unscaled).  ML needs log|Lambda'Z'Z Lambda + I|, the same with the fixed
effects left out of the rest (the leading part of the Schur complement's factor).

Everything is computed from sufficient statistics built once (cross-products per level of the
first block, and of the rest; the first block's cross-products with the rest are held sparse
when they are mostly zero), so an evaluation never touches the n observations.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import linalg, sparse

from hlstudy.models.blocks import Block, cross_matrix, first_block, gram, level_dots, level_solve, level_transform

#: The most pairs of non-zeros within the first block's rows that :class:`Pairs` holds (memory:
#: 24 bytes each); beyond, the sparse products are used.
MAX_PAIRS = 20_000_000


@dataclass(frozen=True)
class Pairs:
    """Every ordered pair (a, b) of non-zero columns within one row l of a sparse first block's
    cross-products A_1w (one column per level: q1 = 1): then G'G = sum_l d_l^2 A_l A_l' and the
    gradient's quadratic forms A_l P A_l' are sums over the pairs - a gather and a bincount each
    evaluation instead of two sparse products."""

    row: np.ndarray     # (pairs,) the level l
    flat: np.ndarray    # (pairs,) a * k + b
    value: np.ndarray   # (pairs,) A_la A_lb

    @classmethod
    def of(cls, a1w: sparse.csr_matrix) -> Pairs | None:
        """The pairs of ``a1w``'s rows, or None where there would be more than :data:`MAX_PAIRS`."""
        counts = np.diff(a1w.indptr)
        if int((counts.astype(np.int64) ** 2).sum()) > MAX_PAIRS:
            return None
        k = a1w.shape[1]
        rows, flats, values = [], [], []
        for width in np.unique(counts):   # rows with the same number of non-zeros, stacked
            if width == 0:
                continue
            which = np.flatnonzero(counts == width)
            starts = a1w.indptr[which]
            index = starts[:, None] + np.arange(width)[None, :]
            cols, vals = a1w.indices[index], a1w.data[index]
            rows.append(np.repeat(which, width * width))
            flats.append((cols[:, :, None].astype(np.int64) * k + cols[:, None, :]).ravel())
            values.append((vals[:, :, None] * vals[:, None, :]).ravel())
        if not rows:
            return cls(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
        return cls(np.concatenate(rows), np.concatenate(flats), np.concatenate(values))


@dataclass(frozen=True)
class System:
    """The sufficient statistics of one model: y, X and the random-effect blocks (the first is
    eliminated level by level, the others - ``dense`` - with X in one dense matrix)."""

    n: int
    p: int
    first: Block
    dense: tuple[Block, ...]
    offsets: tuple[int, ...]   # where each dense block starts among the k columns
    k_random: int              # sum of levels x q over the dense blocks
    a11: np.ndarray            # (L1, q1, q1): Z_1l'Z_1l
    a1w: np.ndarray | sparse.csr_matrix   # (L1 q1, k): Z_1'[Z_dense X]
    a1y: np.ndarray            # (L1 q1,): Z_1'y
    aww: np.ndarray            # (k, k): [Z_dense X]'[Z_dense X]
    awy: np.ndarray            # (k,)
    yy: float
    order: tuple[int, ...] = field(default=(), repr=False)   # the blocks as given: first, then dense
    pairs: Pairs | None = field(default=None, repr=False)

    @property
    def k(self) -> int:
        """Columns of the dense part: the dense blocks' random effects and the fixed effects."""
        return self.k_random + self.p

    @classmethod
    def build(cls, y: np.ndarray, x: np.ndarray, blocks: list[Block] | tuple[Block, ...]) -> System:
        """From the response, the fixed-effects design and the blocks (any order: the one with
        the most random effects is eliminated first)."""
        n, p = x.shape
        first_at = first_block(blocks)
        first = blocks[first_at]
        dense = tuple(b for i, b in enumerate(blocks) if i != first_at)
        order = (first_at, *(i for i in range(len(blocks)) if i != first_at))
        offsets, at = [], 0
        for b in dense:
            offsets.append(at)
            at += b.levels * b.q
        k_random = at
        rows, cols, vals = [], [], []
        for b, off in zip(dense, offsets, strict=True):
            for j in range(b.q):
                rows.append(np.arange(n))
                cols.append(off + b.codes * b.q + j)
                vals.append(b.z[:, j])
        w_random = (sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                                      shape=(n, k_random)) if dense else sparse.csr_matrix((n, 0)))
        q1 = first.q
        z1 = sparse.csr_matrix((first.z.ravel(), (np.repeat(np.arange(n), q1),
                                                  (first.codes[:, None] * q1 + np.arange(q1)).ravel())),
                               shape=(n, first.levels * q1))
        z1t = z1.T.tocsr()
        a1w = cross_matrix(sparse.hstack([z1t @ w_random, sparse.csr_matrix(z1t @ x)]).tocsr())
        wr_x = w_random.T @ x
        aww = np.block([[(w_random.T @ w_random).toarray(), wr_x], [wr_x.T, x.T @ x]])
        awy = np.concatenate([w_random.T @ y, x.T @ y])
        a11 = np.empty((first.levels, q1, q1))
        for a in range(q1):
            for b in range(a, q1):
                a11[:, a, b] = a11[:, b, a] = np.bincount(first.codes, weights=first.z[:, a] * first.z[:, b],
                                                          minlength=first.levels)
        pairs = Pairs.of(a1w) if q1 == 1 and sparse.issparse(a1w) else None
        return cls(n, p, first, dense, tuple(offsets), k_random, a11, a1w, z1t @ y, aww, awy, float(y @ y),
                   order, pairs)

    def scale(self, theta: np.ndarray) -> tuple[np.ndarray, bool]:
        """The dense part's scaling T = blockdiag(I_levels (x) Lambda_b, I_p): a vector when it is
        diagonal (every dense block has one column), else a matrix."""
        if all(b.q == 1 for b in self.dense):
            t = np.ones(self.k)
            for b, off in zip(self.dense, self.offsets, strict=True):
                t[off:off + b.levels] = b.factor(theta)[0, 0]
            return t, True
        t = np.eye(self.k)
        for b, off in zip(self.dense, self.offsets, strict=True):
            t[off:off + b.levels * b.q, off:off + b.levels * b.q] = np.kron(np.eye(b.levels), b.factor(theta))
        return t, False

    def positions(self) -> list[tuple[int, int, int, int]]:
        """(theta index, block, row, column) of every theta entry, block -1 for the first block and
        0.. for the dense ones."""
        out = [(k, -1, i, j) for k, i, j in self.first.positions()]
        for index, b in enumerate(self.dense):
            out += [(k, index, i, j) for k, i, j in b.positions()]
        return sorted(out)


def _scaled(matrix: np.ndarray | sparse.csr_matrix, t: np.ndarray, diagonal: bool) -> np.ndarray | sparse.csr_matrix:
    """matrix @ T (T a vector of its diagonal when ``diagonal``)."""
    if not diagonal:
        return np.asarray(matrix @ t)
    if sparse.issparse(matrix):
        out = matrix.tocsr(copy=True)
        out.data *= t[out.indices]
        return out
    return matrix * t[None, :]


def _congruence(inner: np.ndarray, t: np.ndarray, diagonal: bool) -> np.ndarray:
    """T' inner T."""
    return t[:, None] * inner * t[None, :] if diagonal else t.T @ inner @ t


@dataclass
class Point:
    """The penalised least-squares solution at one theta, with what its gradient reuses."""

    theta: np.ndarray
    lam: np.ndarray            # the first block's factor
    t: np.ndarray              # the dense part's scaling (vector when diagonal)
    diagonal: bool
    chol_first: np.ndarray     # (L1, q1, q1) factors of Lambda'Z_1l'Z_1l Lambda + I
    g: np.ndarray | sparse.csr_matrix   # (L1 q1, k): L^-1 Lambda' Z_1'[Z_dense X], unscaled by T
    inner: np.ndarray          # A_ww - G'G
    chol: np.ndarray           # the Schur complement's lower factor (k x k)
    e: np.ndarray              # L^-1 Lambda' Z_1'y
    sol: np.ndarray            # (u_dense, beta)
    pwrss: float
    logdet_first: float
    n_random: int

    @property
    def logdet_random(self) -> float:
        """log |Lambda'Z'Z Lambda + I|."""
        return self.logdet_first + 2.0 * float(np.log(np.diag(self.chol)[:self.n_random]).sum())

    @property
    def logdet_fixed(self) -> float:
        """log |R_X|^2."""
        return 2.0 * float(np.log(np.diag(self.chol)[self.n_random:]).sum())

    @property
    def beta(self) -> np.ndarray:
        return self.sol[self.n_random:]

    def rx_inv(self) -> np.ndarray:
        """(R_X'R_X)^-1 = Cov(beta) / sigma^2."""
        kr = self.n_random
        fixed = self.chol[kr:, kr:]
        if fixed.shape[0] == 0:
            return np.zeros((0, 0))
        return linalg.lapack.dpotrs(fixed, np.eye(fixed.shape[0]), lower=1)[0]

    def u_first(self) -> np.ndarray:
        """(L1, q1) the first block's spherical random effects."""
        q1 = self.chol_first.shape[1]
        resid = self.e - np.asarray(_scaled(self.g, self.t, self.diagonal) @ self.sol).ravel()
        return level_solve(self.chol_first, resid[:, None], transpose=True).reshape(-1, q1)


def solve(system: System, theta: np.ndarray) -> Point:
    """Factor the system at ``theta`` (lme4's ``updateL`` and ``solve``).

    Raises ``numpy.linalg.LinAlgError`` where the system is numerically singular."""
    theta = np.asarray(theta, dtype=float)
    lam = system.first.factor(theta)
    q1, kr = system.first.q, system.k_random
    t, diagonal = system.scale(theta)
    d = lam.T @ system.a11 @ lam + np.eye(q1)   # batched matmul: einsum loops for three operands
    if q1 == 1:
        with np.errstate(invalid="ignore"):
            chol1 = np.sqrt(d)
        if not np.all(chol1 > 0):
            raise np.linalg.LinAlgError("a level's block is not positive definite")
    else:
        chol1 = np.linalg.cholesky(d)
    lam_t = np.broadcast_to(lam.T, (system.first.levels, q1, q1))
    g = level_solve(chol1, level_transform(lam_t, system.a1w))
    e = level_solve(chol1, level_transform(lam_t, system.a1y[:, None])).ravel()
    if system.pairs is not None:   # G'G = sum_l d_l^2 A_l A_l', d_l = lambda / L_l
        d2 = (lam[0, 0] / chol1[:, 0, 0]) ** 2
        pairs = system.pairs
        inner = system.aww - np.bincount(pairs.flat, weights=pairs.value * d2[pairs.row],
                                         minlength=system.k * system.k).reshape(system.k, system.k)
    else:
        inner = system.aww - gram(g)
    if diagonal:
        schur = inner * t
        schur *= t[:, None]
    else:
        schur = t.T @ inner @ t
    schur[np.arange(kr), np.arange(kr)] += 1.0
    ge = np.asarray(g.T @ e).ravel()
    rhs = (t * (system.awy - ge)) if diagonal else t.T @ (system.awy - ge)
    if system.k == 0:   # one grouping factor and no fixed effects (y ~ 0 + (1 | g)): nothing left to factor
        chol, sol = np.zeros((0, 0)), np.zeros(0)
    else:
        # symmetric: its transpose is the Fortran-ordered array LAPACK factors in place, without a copy
        chol, info = linalg.lapack.dpotrf(schur.T, lower=1, clean=1, overwrite_a=1)
        if info:
            raise np.linalg.LinAlgError("the penalised system is not positive definite here")
        sol = linalg.lapack.dpotrs(chol, rhs, lower=1)[0]
    pwrss = system.yy - float(e @ e) - float(sol @ rhs)
    logdet_first = 2.0 * float(np.log(np.diagonal(chol1, axis1=1, axis2=2)).sum())
    return Point(theta, lam, t, diagonal, chol1, g, inner, chol, e, sol, float(max(pwrss, 1e-300)), logdet_first,
                 kr)


def criterion(point: Point, system: System, reml: bool) -> float:
    """lme4's profiled REML criterion (``reml``) or deviance at ``point``."""
    n, p = system.n, system.p
    if reml:
        dof = n - p
        return point.logdet_random + point.logdet_fixed + dof * (1 + np.log(2 * np.pi * point.pwrss / dof))
    return point.logdet_random + n * (1 + np.log(2 * np.pi * point.pwrss / n))


def deviance(point: Point, system: System, reml: bool, sigma: float) -> float:
    """lmerTest's ``devfun_vp``: the deviance at (theta, sigma), not profiled."""
    n, p = system.n, system.p
    sigma2 = sigma * sigma
    dev = point.logdet_random + point.pwrss / sigma2 + n * np.log(2 * np.pi * sigma2)
    if reml:
        dev += point.logdet_fixed - p * np.log(2 * np.pi * sigma2)
    return float(dev)


@dataclass(frozen=True)
class Parts:
    """The level sums of K's and of r u''s diagonal blocks, per block (first, then dense), and the
    conditional parts the random effects' variances reuse."""

    trace: tuple[np.ndarray, ...]      # sum over levels of K_ll (q x q), per block
    residual: tuple[np.ndarray, ...]   # sum over levels of r_l u_l' (q x q), per block


def _dense_level_sums(left: np.ndarray, right: np.ndarray, system: System, index: int) -> np.ndarray:
    """sum over dense block ``index``'s levels of the q x q diagonal blocks of ``left @ right``,
    without the product: O(levels q^2 k), not O(k^3)."""
    b, off = system.dense[index], system.offsets[index]
    span = slice(off, off + b.levels * b.q)
    rows = left[span].reshape(b.levels, b.q, -1)
    columns = right[:, span].reshape(-1, b.levels, b.q)
    return (rows @ columns.transpose(1, 0, 2)).sum(axis=0)


def inverse_from_cholesky(chol: np.ndarray) -> np.ndarray:
    """(L L')^-1 from the lower factor L (LAPACK's dpotri: about half a solve with the identity).

    >>> inverse_from_cholesky(np.array([[2.0, 0.0], [1.0, 1.0]])).tolist()
    [[0.5, -0.5], [-0.5, 1.0]]
    """
    if not chol.shape[0]:
        return np.zeros((0, 0))
    inverse, info = linalg.lapack.dpotri(chol, lower=1)   # the lower triangle; the upper stays chol's zeros
    if info:
        raise np.linalg.LinAlgError("the factor is singular")
    diagonal = inverse.diagonal().copy()
    inverse += inverse.T
    inverse[np.diag_indices_from(inverse)] = diagonal
    return inverse


def trace_parts(point: Point, system: System, with_fixed: bool) -> tuple[np.ndarray, ...]:
    """Per block, the sum over its levels of K's q x q diagonal blocks, K = A T M^-1 (``with_fixed``:
    the REML system M; else Lambda'Z'Z Lambda + I, ML's)."""
    kk = system.k if with_fixed else system.k_random
    q1 = system.first.q
    s_inv = inverse_from_cholesky(point.chol[:kk, :kk])
    if system.pairs is not None and point.diagonal:
        return _trace_parts_by_pairs(point, system, s_inv, kk)
    t = point.t[:kk] if point.diagonal else point.t[:kk, :kk]
    g = point.g[:, :kk] if not sparse.issparse(point.g) else point.g[:, :kk].tocsr()
    a1w = system.a1w[:, :kk] if not sparse.issparse(system.a1w) else system.a1w[:, :kk].tocsr()
    g_t = _scaled(g, t, point.diagonal)                     # G = L^-1 Lambda' A_1w T
    ts = (t[:, None] * s_inv) if point.diagonal else t @ s_inv   # T S^-1 (T symmetric blocks: T' = T here)
    y = np.asarray(g @ ts) if kk else np.zeros((g.shape[0], 0))   # G S^-1 = L^-1 Lambda' A_1w T S^-1
    inv_l = 1.0 / point.chol_first if q1 == 1 else np.linalg.inv(point.chol_first)
    # C_ll = L^-T (I + G_l S^-1 G_l') L^-1;  C_wl = -S^-1 G_l' L_l^-1
    inner = np.eye(q1) + level_dots(g_t, y, q1) if kk else np.broadcast_to(np.eye(q1), point.chol_first.shape)
    c_ll = np.swapaxes(inv_l, 1, 2) @ inner @ inv_l
    first = (system.a11 @ point.lam @ c_ll).sum(axis=0)
    if kk:
        # sum_l A_1w,l T C_wl = -sum_l [A_1w T S^-1 G']_ll L_l^-1
        cross = level_dots(_scaled(a1w, t, point.diagonal), y, q1)   # (L, q, q): [A_1w T][G S^-1]'
        first = first - (cross @ inv_l).sum(axis=0)
    out = [first]
    if system.dense:   # K_ww = (A_ww - G'G) T S^-1: only its level-diagonal blocks
        out += [_dense_level_sums(point.inner[:kk, :kk], ts, system, i) for i in range(len(system.dense))]
    return tuple(out)


def _trace_parts_by_pairs(point: Point, system: System, s_inv: np.ndarray, kk: int) -> tuple[np.ndarray, ...]:
    """:func:`trace_parts` for one column per first-block level, a sparse cross block and a diagonal
    T: with G_l = d_l A_l, both of the first block's level forms are d_l^2 A_l P A_l' (P = T S^-1 T)
    up to a factor, a sum over :class:`Pairs`; the dense blocks' level sums without T S^-1 formed."""
    k = system.k
    t = point.t
    p = np.zeros((k, k))
    p[:kk, :kk] = t[:kk, None] * s_inv * t[None, :kk]          # T S^-1 T (zero outside the kk block)
    pairs = system.pairs
    form = np.bincount(pairs.row, weights=pairs.value * p.ravel()[pairs.flat], minlength=system.first.levels)
    lam = point.lam[0, 0]
    chol1 = point.chol_first[:, 0, 0]
    d = lam / chol1
    quad = d * d * form                                           # G_l S^-1 G_l' (G with T)
    a11 = system.a11[:, 0, 0]
    c_ll = (1.0 + quad) / chol1**2
    # sum_l a11_l lambda C_ll - sum_l [A_1w T S^-1 G']_ll / L_l, and [A_1w T S^-1 G']_ll = d_l form_l
    first = np.array([[float(np.sum(a11 * lam * c_ll) - np.sum(d * form / chol1))]])
    out = [first]
    if system.dense:   # K_ww = (A_ww - G'G) T S^-1: only its level-diagonal blocks
        inner = point.inner[:kk, :kk]
        for b, off in zip(system.dense, system.offsets, strict=True):
            span = slice(off, off + b.levels)
            out.append(np.array([[float(np.einsum("mc,c,cm->", inner[span], t[:kk], s_inv[:, span]))]]))
    return tuple(out)


def residual_parts(point: Point, system: System) -> tuple[np.ndarray, ...]:
    """Per block, the sum over its levels of r_l u_l' with r = [Z X]'(y - fitted) at the level's
    columns and u the spherical random effects (the envelope derivative of pwrss)."""
    q1, kr = system.first.q, system.k_random
    u1 = point.u_first()                                       # (L1, q1)
    b1 = u1 @ point.lam.T                                      # Lambda u
    v = point.t * point.sol if point.diagonal else point.t @ point.sol   # (Lambda_dense u_dense, beta)
    r1 = (system.a1y - (system.a11 @ b1[:, :, None]).ravel()
          - np.asarray(system.a1w @ v).ravel()).reshape(-1, q1)
    out = [r1.T @ u1]
    if system.dense:
        rw = system.awy[:kr] - np.asarray(system.a1w[:, :kr].T @ b1.ravel()).ravel() - system.aww[:kr] @ v
        uw = point.sol[:kr]
        for b, off in zip(system.dense, system.offsets, strict=True):
            r = rw[off:off + b.levels * b.q].reshape(b.levels, b.q)
            u = uw[off:off + b.levels * b.q].reshape(b.levels, b.q)
            out.append(r.T @ u)
    return tuple(out)


def _assemble(system: System, trace: tuple[np.ndarray, ...], resid: tuple[np.ndarray, ...], weight: float,
              n_theta: int) -> np.ndarray:
    grad = np.zeros(n_theta)
    for k, block, i, j in system.positions():
        at = block + 1
        grad[k] = 2.0 * (trace[at][i, j] - weight * resid[at][i, j])
    return grad


def criterion_gradient(point: Point, system: System, reml: bool, n_theta: int) -> np.ndarray:
    """The exact gradient of :func:`criterion` in theta."""
    dof = system.n - system.p if reml else system.n
    return _assemble(system, trace_parts(point, system, reml), residual_parts(point, system),
                     dof / point.pwrss, n_theta)


def deviance_gradient(point: Point, system: System, reml: bool, sigma: float, n_theta: int) -> np.ndarray:
    """The exact gradient of :func:`deviance` in (theta, sigma)."""
    dof = system.n - system.p if reml else system.n
    grad = _assemble(system, trace_parts(point, system, reml), residual_parts(point, system), 1.0 / sigma**2,
                     n_theta)
    return np.append(grad, -2.0 * point.pwrss / sigma**3 + 2.0 * dof / sigma)


def pwrss_gradient(point: Point, system: System, n_theta: int) -> np.ndarray:
    """The exact gradient of pwrss in theta (-2 r' T_k s)."""
    resid = residual_parts(point, system)
    out = np.zeros(n_theta)
    for k, block, i, j in system.positions():
        out[k] = -2.0 * resid[block + 1][i, j]
    return out


def deviance_hessian(point: Point, system: System, reml: bool, sigma: float, criterion_hessian: np.ndarray,
                     n_theta: int) -> np.ndarray:
    """The Hessian of :func:`deviance` in (theta, sigma) at the optimum, from the profiled
    criterion's Hessian: the criterion is the deviance at sigma(theta), so
    f_tt = c_tt + f_ts f_st / f_ss, with f_ts = -2 (d pwrss / d theta) / sigma^3 and
    f_ss = 6 pwrss / sigma^4 - 2 dof / sigma^2 in closed form."""
    dof = system.n - system.p if reml else system.n
    f_ts = -2.0 * pwrss_gradient(point, system, n_theta) / sigma**3
    f_ss = 6.0 * point.pwrss / sigma**4 - 2.0 * dof / sigma**2
    out = np.empty((n_theta + 1, n_theta + 1))
    out[:n_theta, :n_theta] = criterion_hessian + np.outer(f_ts, f_ts) / f_ss
    out[:n_theta, n_theta] = out[n_theta, :n_theta] = f_ts
    out[n_theta, n_theta] = f_ss
    return out


@dataclass(frozen=True)
class Effects:
    """The spherical random effects and their conditional covariances over sigma^2 (given beta,
    lme4's ``condVar``): the first block's per level, the dense blocks' as one matrix."""

    u_first: np.ndarray     # (L1, q1)
    u_dense: np.ndarray     # (k_random,)
    var_first: np.ndarray   # (L1, q1, q1)
    var_dense: np.ndarray   # (k_random, k_random)


def effects(point: Point, system: System) -> Effects:
    """The conditional modes and covariances at ``point`` (blocks of (Lambda'Z'Z Lambda + I)^-1)."""
    kr, q1 = system.k_random, system.first.q
    inv_l = 1.0 / point.chol_first if q1 == 1 else np.linalg.inv(point.chol_first)
    if kr:
        inv_rr = inverse_from_cholesky(point.chol[:kr, :kr])
        t = point.t[:kr] if point.diagonal else point.t[:kr, :kr]
        g = point.g[:, :kr] if not sparse.issparse(point.g) else point.g[:, :kr].tocsr()
        g_t = _scaled(g, t, point.diagonal)
        y = np.asarray(g_t @ inv_rr)
        inner = np.eye(q1) + level_dots(g_t, y, q1)
    else:
        inv_rr = np.zeros((0, 0))
        inner = np.broadcast_to(np.eye(q1), (system.first.levels, q1, q1))
    var_first = np.swapaxes(inv_l, 1, 2) @ inner @ inv_l
    return Effects(point.u_first(), point.sol[:kr], var_first, inv_rr)


def cov_beta_jacobian(point: Point, system: System, sigma: float, n_theta: int) -> np.ndarray:
    """The exact Jacobian of vec Cov(beta) = sigma^2 vec (R_X'R_X)^-1 in (theta, sigma): rows the
    p x p entries (C order), columns theta then sigma.

    d [M^-1]_bb / dtheta_k = -(N' T_k C + C' T_k' N), C = M^-1's beta columns, N = A T C; T_k repeats
    one entry (i, j) of a block's factor over its levels, so per block only
    sum over levels of N_(l,i) C_(l,j)' is needed."""
    p, kr, q1 = system.p, system.k_random, system.first.q
    if p == 0:   # no fixed effects (y ~ 0 + (1 | g)): no Cov(beta) to differentiate
        return np.zeros((0, n_theta + 1))
    s_inv_b = linalg.lapack.dpotrs(point.chol, np.eye(system.k)[:, kr:], lower=1)[0]   # S^-1's beta columns
    g_t = _scaled(point.g, point.t, point.diagonal)
    # the first block's rows of C: -L^-T G S^-1_b; the rest's: S^-1_b
    c1 = -level_solve(point.chol_first, np.asarray(g_t @ s_inv_b), transpose=True)      # (L1 q1, p)
    cw = s_inv_b                                                                          # (k, p)
    b1 = point.lam @ c1.reshape(-1, q1, p)                                               # Lambda_1 C_1
    tw = point.t[:, None] * cw if point.diagonal else point.t @ cw                        # T C_w
    n1 = system.a11 @ b1 + np.asarray(system.a1w @ tw).reshape(-1, q1, p)
    nw = np.asarray(system.a1w.T @ b1.reshape(-1, p)) + system.aww @ tw
    sums = [np.einsum("lip,ljr->ijpr", n1, c1.reshape(-1, q1, p))]
    for b, off in zip(system.dense, system.offsets, strict=True):
        span = slice(off, off + b.levels * b.q)
        sums.append(np.einsum("lip,ljr->ijpr", nw[span].reshape(b.levels, b.q, p), cw[span].reshape(b.levels, b.q, p)))
    out = np.empty((p * p, n_theta + 1))
    for k, block, i, j in system.positions():
        w = sums[block + 1][i, j]
        out[:, k] = (-sigma**2 * (w + w.T)).ravel()
    out[:, n_theta] = (2.0 * sigma * point.rx_inv()).ravel()
    return out
