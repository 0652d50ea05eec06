"""lme4's penalised least squares for any linear mixed model, blocked by grouping factor.

    y = X beta + Z b + e,   b = Lambda(theta) u,   u ~ N(0, sigma^2 I),   e ~ N(0, sigma^2 I)

(Bates, Maechler, Bolker & Walker 2015, "Fitting Linear Mixed-Effects Models Using lme4",
J Stat Softw 67(1), sec. 3).  For a given theta the criterion needs the Cholesky factor of

    [ Lambda'Z'Z Lambda + I    Lambda'Z'X ]
    [ X'Z Lambda               X'X        ]

Each grouping factor's random effects form a *block*: its levels times its q columns, with
one q x q relative covariance factor shared by all levels (several lme4 terms on the same
factor, such as ``(1 | g) + (0 + x | g)``, are one block whose factor has structural
zeros).  As in MixedModels.jl (Bates et al.), the block with the most random effects is
eliminated first: its part of Z'Z is block diagonal (q x q per level), so its levels are
factored one by one in a batch and only the Schur complement of the rest - the other
blocks' random effects and the fixed effects, a dense k x k matrix - is factored densely.
A study with 20,000 raters, a 2 x 2 slope block each, and 52 characters thus costs one
batch of 20,000 2 x 2 factorisations and one 54 x 54 Cholesky per evaluation.

Everything is computed from sufficient statistics built once (cross-products per level of
the first block, and of the rest), so an evaluation never touches the n observations.
Where many levels of the first block share the same q x q cross-product (raters who rated
the same number of items of each kind - a balanced design), their contributions to the
Schur complement are sums of precomputed matrices per distinct cross-product
(:class:`SharedLevels`): an evaluation then costs O(distinct x q^2 x k^2) whatever the
number of levels.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import linalg, sparse

#: From this many levels on, the first block's levels are summed by shared cross-product
#: when that is at least four times smaller (:class:`SharedLevels`).
SHARED_MIN_LEVELS = 200


@dataclass(frozen=True)
class Block:
    """One grouping factor's random effects.

    ``codes``: each observation's level (0..levels-1); ``z``: (n, q) the term columns;
    ``template``: (q, q) the index into theta of each entry of the lower-triangular relative
    covariance factor, -1 where it is a structural zero."""

    codes: np.ndarray
    levels: int
    z: np.ndarray
    template: np.ndarray

    @property
    def q(self) -> int:
        """Random effects per level."""
        return self.z.shape[1]

    def factor(self, theta: np.ndarray) -> np.ndarray:
        """The q x q lower-triangular relative covariance factor Lambda at ``theta``."""
        out = np.zeros(self.template.shape)
        used = self.template >= 0
        out[used] = theta[self.template[used]]
        return out


def first_block(blocks: list[Block] | tuple[Block, ...]) -> int:
    """Which block is eliminated level by level: the one with the most random effects (the first
    of equals).

    >>> b = lambda levels: Block(np.zeros(2, int), levels, np.ones((2, 1)), np.zeros((1, 1), int))
    >>> first_block([b(52), b(2000)])
    1
    """
    sizes = [b.levels * b.q for b in blocks]
    return sizes.index(max(sizes))


@dataclass(frozen=True)
class SharedLevels:
    """Sums over the first block's levels that share one q x q cross-product Z_l'Z_l."""

    a11: np.ndarray     # (G, q, q) the distinct cross-products
    sizes: np.ndarray   # (G,) how many levels have each
    p_flat: np.ndarray  # (G * q * q, k * k): sum_l outer(A1w_l[a], A1w_l[b])
    v_flat: np.ndarray  # (G * q * q, k):     sum_l A1w_l[a] * a1y_l[b]
    s_flat: np.ndarray  # (G * q * q,):       sum_l a1y_l[a] * a1y_l[b]

    @classmethod
    def of(cls, a11: np.ndarray, a1w: np.ndarray, a1y: np.ndarray) -> SharedLevels | None:
        """The shared sums, or None when they would not save work."""
        n_levels, q, k = a1w.shape
        if n_levels < SHARED_MIN_LEVELS:
            return None
        distinct, inverse = np.unique(a11.reshape(n_levels, -1), axis=0, return_inverse=True)
        inverse = inverse.ravel()
        if 4 * len(distinct) > n_levels:
            return None
        g = len(distinct)
        p = np.empty((g, q, q, k, k))
        v = np.empty((g, q, q, k))
        s = np.empty((g, q, q))
        for index in range(g):
            rows = inverse == index
            w, r = a1w[rows], a1y[rows]
            for a in range(q):
                for b in range(q):
                    p[index, a, b] = w[:, a, :].T @ w[:, b, :]
                    v[index, a, b] = w[:, a, :].T @ r[:, b]
                    s[index, a, b] = r[:, a] @ r[:, b]
        return cls(distinct.reshape(g, q, q), np.bincount(inverse).astype(float), p.reshape(g * q * q, k * k),
                   v.reshape(g * q * q, k), s.reshape(-1))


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
    a11: np.ndarray            # (L1, q1, q1)
    a1w: np.ndarray            # (L1, q1, k)
    a1y: np.ndarray            # (L1, q1)
    aww: np.ndarray            # (k, k)
    awy: np.ndarray            # (k,)
    yy: float
    shared: SharedLevels | None = field(default=None, repr=False)

    @property
    def k(self) -> int:
        """Columns of the dense part: the dense blocks' random effects and the fixed effects."""
        return self.k_random + self.p

    @classmethod
    def build(cls, y: np.ndarray, x: np.ndarray, blocks: list[Block]) -> System:
        """From the response, the fixed-effects design and the blocks (any order: the one with
        the most random effects is eliminated first)."""
        n, p = x.shape
        first_at = first_block(blocks)
        first = blocks[first_at]
        dense = tuple(b for i, b in enumerate(blocks) if i != first_at)
        offsets, at = [], 0
        for b in dense:
            offsets.append(at)
            at += b.levels * b.q
        k_random = at
        k = k_random + p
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
        a1w = np.hstack([(z1t @ w_random).toarray(), z1t @ x]).reshape(first.levels, q1, k)
        wr_x = w_random.T @ x
        aww = np.block([[(w_random.T @ w_random).toarray(), wr_x], [wr_x.T, x.T @ x]])
        awy = np.concatenate([w_random.T @ y, x.T @ y])
        a11 = np.empty((first.levels, q1, q1))
        for a in range(q1):
            for b in range(a, q1):
                a11[:, a, b] = a11[:, b, a] = np.bincount(first.codes, weights=first.z[:, a] * first.z[:, b],
                                                          minlength=first.levels)
        a1y = (z1t @ y).reshape(first.levels, q1)
        return cls(n, p, first, dense, tuple(offsets), k_random, a11, a1w, a1y, aww, awy, float(y @ y),
                   SharedLevels.of(a11, a1w, a1y))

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


@dataclass(frozen=True)
class Solution:
    """The penalised least-squares solution at one theta."""

    logdet_random: float   # log |Lambda'Z'Z Lambda + I|
    logdet_fixed: float    # log |R_X|^2
    pwrss: float           # penalised residual sum of squares
    beta: np.ndarray
    rx_inv: np.ndarray     # (R_X'R_X)^-1 = Cov(beta) / sigma^2
    u_first: np.ndarray | None = None   # (L1, q1) spherical random effects of the first block
    u_dense: np.ndarray | None = None   # (k_random,) those of the dense blocks
    var_first: np.ndarray | None = None  # (L1, q1, q1) conditional covariance of u_first / sigma^2
    var_dense: np.ndarray | None = None  # (k_random, k_random) that of u_dense / sigma^2


def _batched_cholesky(d: np.ndarray) -> np.ndarray:
    if d.shape[1] == 1:
        return np.sqrt(d)
    return np.linalg.cholesky(d)


def _lower_solve(chol: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """chol^-1 rhs for a batch of small lower-triangular factors."""
    if chol.shape[1] == 1:
        return rhs / chol
    return np.linalg.solve(chol, rhs)


def solve(system: System, theta: np.ndarray, effects: bool = False) -> Solution:
    """Factor the system at ``theta`` (lme4's ``updateL`` and ``solve``); with ``effects`` also
    the spherical random effects and their conditional covariances (over sigma^2).

    Raises ``numpy.linalg.LinAlgError`` where the system is numerically singular."""
    lam = system.first.factor(theta)
    q1, k, kr = system.first.q, system.k, system.k_random
    t, diagonal = system.scale(theta)
    if system.shared is not None and not effects:
        sh = system.shared
        d = np.einsum("ba,gbc,cd->gad", lam, sh.a11, lam) + np.eye(q1)
        m = np.einsum("ab,gbc,dc->gad", lam, np.linalg.inv(d), lam).reshape(-1)
        sign, logdets = np.linalg.slogdet(d)
        if np.any(sign <= 0):
            raise np.linalg.LinAlgError("a level's block is not positive definite")
        logdet_first = float(sh.sizes @ logdets)
        q_mat = (m @ sh.p_flat).reshape(k, k)
        q_vec = m @ sh.v_flat
        ee = float(m @ sh.s_flat)
        e = e_flat = chol1 = None
    else:
        d = np.einsum("ba,lbc,cd->lad", lam, system.a11, lam) + np.eye(q1)
        chol1 = _batched_cholesky(d)
        e_flat = _lower_solve(chol1, np.einsum("ba,lbk->lak", lam, system.a1w)).reshape(-1, k)
        e = _lower_solve(chol1, np.einsum("ba,lb->la", lam, system.a1y)[:, :, None]).reshape(-1)
        logdet_first = float(2 * np.log(np.diagonal(chol1, axis1=1, axis2=2)).sum())
        q_mat = e_flat.T @ e_flat
        q_vec = e_flat.T @ e
        ee = float(e @ e)
    inner = system.aww - q_mat
    if diagonal:
        schur = t[:, None] * inner * t[None, :]
        rhs = t * (system.awy - q_vec)
    else:
        schur = t.T @ inner @ t
        rhs = t.T @ (system.awy - q_vec)
    schur[np.arange(kr), np.arange(kr)] += 1.0
    chol, info = linalg.lapack.dpotrf(schur, lower=1, clean=1, overwrite_a=0)
    if info:
        raise np.linalg.LinAlgError("the penalised system is not positive definite here")
    sol, _ = linalg.lapack.dpotrs(chol, rhs, lower=1)
    diag = np.log(np.diag(chol))
    pwrss = system.yy - ee - sol @ rhs
    rx_inv, _ = linalg.lapack.dpotrs(chol[kr:, kr:], np.eye(system.p), lower=1)
    out = dict(logdet_random=logdet_first + 2 * float(diag[:kr].sum()), logdet_fixed=2 * float(diag[kr:].sum()),
               pwrss=float(max(pwrss, 1e-300)), beta=sol[kr:], rx_inv=rx_inv)
    if not effects:
        return Solution(**out)
    scaled = e_flat * t if diagonal else e_flat @ t          # (L1 q1, k): E_l T
    n1 = system.first.levels
    resid = (e - scaled @ sol).reshape(n1, q1, 1)
    upper = np.swapaxes(chol1, 1, 2)
    u_first = (resid / upper if q1 == 1 else np.linalg.solve(upper, resid)).reshape(n1, q1)
    # Conditional covariances given beta (lme4's condVar): blocks of (Lambda'Z'Z Lambda + I)^-1.
    chol_rr = chol[:kr, :kr]
    if kr:
        f = linalg.solve_triangular(chol_rr, scaled[:, :kr].T, lower=True).T.reshape(n1, q1, kr)
        inner_first = np.eye(q1) + np.einsum("lak,lbk->lab", f, f)
        inv_rr = linalg.cho_solve((chol_rr, True), np.eye(kr))
    else:
        inner_first = np.broadcast_to(np.eye(q1), (n1, q1, q1))
        inv_rr = np.zeros((0, 0))
    inv_chol1 = np.linalg.inv(chol1) if q1 > 1 else 1.0 / chol1
    var_first = np.einsum("lba,lbc,lcd->lad", inv_chol1, inner_first, inv_chol1)
    return Solution(**out, u_first=u_first, u_dense=sol[:kr], var_first=var_first, var_dense=inv_rr)
