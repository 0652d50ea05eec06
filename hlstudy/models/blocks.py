"""The random effects by grouping factor, and the one blocked Cholesky factorisation that both
the linear mixed model (:mod:`hlstudy.models.pls`) and the Laplace engine
(:mod:`hlstudy.models.laplace`) solve with.

Each grouping factor's random effects form a :class:`Block`: its levels times its q columns,
with one q x q relative covariance factor shared by all levels.  The symmetric positive
definite systems of both engines have the same shape (lme4's ``merPredD`` serves lmer and
glmer alike; MixedModels.jl's ``updateL!`` does the same):

    H = [ A   C ]     A = blockdiag(A_1 .. A_L)  (the largest block's levels, q x q each)
        [ C'  D ]     C: its cross-products with the rest,  D: the rest (other blocks, fixed effects)

As in MixedModels.jl, the block with the most random effects is eliminated first, level by
level (a batch of q x q Cholesky factors L_l), and only the Schur complement
S = D - G'G, G = L^{-1} C, is factored densely.  C is kept sparse when few of its entries are
non-zero (raters who rated a few of many stimuli: the cross-incidence of two large crossed
factors), so that G'G is a sparse product rather than an (L q x r) by (r x L q) dense one.

Reference: Bates, Maechler, Bolker & Walker (2015), J Stat Softw 67(1), sec. 3; Bates et al.,
MixedModels.jl, "Details of the parameter estimation".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg, sparse

#: The cross block is held sparse when at most this share of its entries is non-zero (and it
#: is large enough for the sparse products to pay for their overhead).
SPARSE_DENSITY, SPARSE_MIN_ENTRIES = 0.25, 200_000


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
        """The q x q lower-triangular relative covariance factor Lambda at ``theta``.

        >>> Block(np.zeros(2, int), 1, np.ones((2, 2)), np.array([[0, -1], [1, 2]])).factor(np.array([2.0, 0.5, 1.0]))
        array([[2. , 0. ],
               [0.5, 1. ]])
        """
        out = np.zeros(self.template.shape)
        used = self.template >= 0
        out[used] = theta[self.template[used]]
        return out

    def positions(self) -> list[tuple[int, int, int]]:
        """(theta index, row, column) of every entry of the factor that theta sets.

        >>> Block(np.zeros(2, int), 1, np.ones((2, 2)), np.array([[0, -1], [1, 2]])).positions()
        [(0, 0, 0), (1, 1, 0), (2, 1, 1)]
        """
        return sorted((int(self.template[i, j]), i, j) for i in range(self.q) for j in range(self.q)
                      if self.template[i, j] >= 0)


def first_block(blocks: list[Block] | tuple[Block, ...]) -> int:
    """Which block is eliminated level by level: the one with the most random effects (the first
    of equals).

    >>> b = lambda levels: Block(np.zeros(2, int), levels, np.ones((2, 1)), np.zeros((1, 1), int))
    >>> first_block([b(52), b(2000)])
    1
    """
    sizes = [b.levels * b.q for b in blocks]
    return sizes.index(max(sizes))


#: A pivot of a covariance factor below this (relative to its largest variance, squared) is zero.
ZERO_PIVOT = 1e-18


def canonical_theta(blocks: list[Block] | tuple[Block, ...], theta: np.ndarray) -> np.ndarray:
    """The same covariances in canonical parameters: each block's factor the Cholesky factor of
    its covariance with a non-negative diagonal, a column under a zero diagonal zero (the
    covariance is the same; the factor of a singular covariance is otherwise not unique).  A
    template's structural zeros stay zero (its terms are uncorrelated blocks).

    >>> b = Block(np.zeros(2, int), 1, np.ones((2, 2)), np.array([[0, -1], [1, 2]]))
    >>> canonical_theta([b], np.array([-2.0, 1.0, 0.5])).tolist()
    [2.0, -1.0, 0.5]
    >>> canonical_theta([b], np.array([0.0, 0.6, 0.8])).tolist()
    [0.0, 0.0, 1.0]
    """
    out = np.asarray(theta, dtype=float).copy()
    for block in blocks:
        positions = block.positions()
        if block.q == 1:
            k = positions[0][0]
            out[k] = abs(out[k])
            continue
        lam = block.factor(out)
        cov = lam @ lam.T
        scale = max(float(np.max(np.diag(cov))), 1.0)
        factor = np.zeros((block.q, block.q))
        for j in range(block.q):
            pivot = cov[j, j] - factor[j, :j] @ factor[j, :j]
            if pivot <= ZERO_PIVOT * scale:
                continue   # a zero diagonal: its column is zero (positive semi-definite)
            factor[j, j] = np.sqrt(pivot)
            for i in range(j + 1, block.q):
                factor[i, j] = (cov[i, j] - factor[i, :j] @ factor[j, :j]) / factor[j, j]
        for k, i, j in positions:
            out[k] = factor[i, j]
    return out


def redundant_theta(blocks: list[Block] | tuple[Block, ...], held: np.ndarray) -> np.ndarray:
    """The theta entries a held (zero) diagonal makes redundant: the rest of its column.

    >>> b = Block(np.zeros(2, int), 1, np.ones((2, 2)), np.array([[0, -1], [1, 2]]))
    >>> redundant_theta([b], np.array([True, False, False])).tolist()
    [False, True, False]
    """
    out = np.zeros(len(held), dtype=bool)
    for block in blocks:
        positions = block.positions()
        for k, i, j in positions:
            if i == j and held[k]:
                for other, row, column in positions:
                    if column == j and row > j:
                        out[other] = True
    return out


def cross_matrix(values: sparse.spmatrix | np.ndarray) -> sparse.csr_matrix | np.ndarray:
    """A cross block as it is best held: sparse (CSR) when large and mostly zero, else dense.

    >>> type(cross_matrix(np.ones((3, 2)))).__name__
    'ndarray'
    """
    rows, cols = values.shape
    nnz = values.nnz if sparse.issparse(values) else int(np.count_nonzero(values))
    if rows * cols >= SPARSE_MIN_ENTRIES and nnz <= SPARSE_DENSITY * rows * cols:
        return sparse.csr_matrix(values)
    return values.toarray() if sparse.issparse(values) else np.asarray(values, dtype=float)


def level_transform(chol: np.ndarray, matrix: sparse.csr_matrix | np.ndarray, transpose: bool = False
                    ) -> sparse.csr_matrix | np.ndarray:
    """``blockdiag(F_l) @ matrix`` for a batch of q x q matrices ``chol`` (levels, q, q) and a
    matrix of levels x q rows: each level's q rows mixed by its own F_l (``transpose``: F_l').

    >>> level_transform(np.array([[[2.0]], [[3.0]]]), np.ones((2, 2))).tolist()
    [[2.0, 2.0], [3.0, 3.0]]
    """
    levels, q, _ = chol.shape
    f = np.swapaxes(chol, 1, 2) if transpose else chol
    if q == 1:
        scale = f[:, 0, 0]
        if sparse.issparse(matrix):
            out = matrix.tocsr(copy=True)
            out.data *= np.repeat(scale, np.diff(out.indptr))
            return out
        return matrix * scale[:, None]
    if sparse.issparse(matrix):
        rows = np.repeat(np.arange(levels * q).reshape(levels, q), q, axis=1).reshape(levels, q, q)
        cols = np.tile(np.arange(levels * q).reshape(levels, 1, q), (1, q, 1))
        mixer = sparse.csr_matrix((f.ravel(), (rows.ravel(), cols.ravel())), shape=(levels * q, levels * q))
        return (mixer @ matrix).tocsr()
    return (f @ matrix.reshape(levels, q, -1)).reshape(levels * q, -1)


def level_solve(chol: np.ndarray, matrix: sparse.csr_matrix | np.ndarray, transpose: bool = False
                ) -> sparse.csr_matrix | np.ndarray:
    """``blockdiag(L_l)^-1 @ matrix`` (``transpose``: ``blockdiag(L_l')^-1``) for lower-triangular
    factors ``chol`` (levels, q, q), each level's q rows solved with its own factor.

    >>> level_solve(np.array([[[2.0]], [[4.0]]]), np.ones((2, 1))).tolist()
    [[0.5], [0.25]]
    """
    levels, q, _ = chol.shape
    if q == 1:
        return level_transform(1.0 / chol, matrix)
    inverse = np.linalg.inv(chol)   # q x q triangular, small: the inverse is exact enough and batches
    return level_transform(inverse, matrix, transpose)


def level_dots(left: sparse.csr_matrix | np.ndarray, right: np.ndarray, q: int) -> np.ndarray:
    """(levels, q, q): out[l, a, b] = row (l, a) of ``left`` dot row (l, b) of ``right``, both
    with levels x q rows (the level-diagonal blocks of left @ right').

    >>> level_dots(np.array([[1.0, 2.0], [3.0, 4.0]]), np.array([[1.0, 0.0], [0.0, 1.0]]), 2).tolist()
    [[[1.0, 2.0], [3.0, 4.0]]]
    """
    rows = right.shape[0]
    levels = rows // q
    if not sparse.issparse(left):
        return left.reshape(levels, q, -1) @ np.swapaxes(right.reshape(levels, q, -1), 1, 2)
    out = np.empty((levels, q, q))
    order = np.arange(rows).reshape(levels, q)
    for b in range(q):
        shifted = right[np.repeat(order[:, b], q)]          # row (l, b) of right at every row (l, a)
        out[:, :, b] = np.asarray(left.multiply(shifted).sum(axis=1)).reshape(levels, q)
    return out


def gram(g: sparse.csr_matrix | np.ndarray) -> np.ndarray:
    """g'g as a dense matrix."""
    if sparse.issparse(g):
        return (g.T @ g).toarray()
    return g.T @ g


class BlockedCholesky:
    """H = [A C; C' D] factored: ``a`` (levels, q, q) the first block's level blocks, ``c``
    (levels q x r, dense or sparse) their cross-products with the rest, ``d`` (r x r) the rest.

    Raises ``numpy.linalg.LinAlgError`` where H is not (numerically) positive definite.

    >>> a = np.array([[[4.0]], [[9.0]]]); c = np.array([[2.0], [3.0]]); d = np.array([[5.0]])
    >>> h = BlockedCholesky(a, c, d)
    >>> full = np.array([[4.0, 0, 2], [0, 9, 3], [2, 3, 5]])
    >>> bool(np.isclose(h.logdet, np.linalg.slogdet(full)[1])), h.solve(np.ones(3)).round(4).tolist()
    (True, [0.2222, 0.0926, 0.0556])
    """

    def __init__(self, a: np.ndarray, c: sparse.csr_matrix | np.ndarray, d: np.ndarray) -> None:
        self.levels, self.q = a.shape[0], a.shape[1]
        self.r = d.shape[0]
        if self.q == 1:
            with np.errstate(invalid="ignore"):
                chol_a = np.sqrt(a)
            if not np.all(chol_a > 0):
                raise np.linalg.LinAlgError("a level's block is not positive definite")
        else:
            chol_a = np.linalg.cholesky(a)
        self.chol_a = chol_a
        self.logdet_first = 2.0 * float(np.log(np.diagonal(chol_a, axis1=1, axis2=2)).sum())
        self.g = level_solve(chol_a, c)                   # L^-1 C
        if self.r:
            chol, info = linalg.lapack.dpotrf(d - gram(self.g), lower=1, clean=1, overwrite_a=0)
            if info:
                raise np.linalg.LinAlgError("the Schur complement is not positive definite")
        else:
            chol = np.zeros((0, 0))
        self.chol = chol
        self.log_diagonal = np.log(np.diag(chol))          # of the Schur complement's factor

    @property
    def logdet(self) -> float:
        """log det H."""
        return self.logdet_first + 2.0 * float(self.log_diagonal.sum())

    def solve_rest(self, rhs: np.ndarray) -> np.ndarray:
        """S^-1 rhs (a vector or a matrix of right-hand sides)."""
        if not self.r:
            return np.zeros(rhs.shape)
        return linalg.lapack.dpotrs(self.chol, rhs, lower=1)[0]

    def s_inverse(self) -> np.ndarray:
        """S^-1, the rest's block of H^-1."""
        return self.solve_rest(np.eye(self.r))

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """H^-1 rhs for a vector or a matrix of right-hand sides (rows: first block, then the rest)."""
        vector = rhs.ndim == 1
        rhs = rhs[:, None] if vector else rhs
        kq = self.levels * self.q
        e = level_solve(self.chol_a, rhs[:kq])               # L^-1 b1
        if self.r:
            rest = self.solve_rest(rhs[kq:] - self.g.T @ e)
            e = e - self.g @ rest
            out = np.vstack([level_solve(self.chol_a, e, transpose=True), rest])
        else:
            out = level_solve(self.chol_a, e, transpose=True)
        return out[:, 0] if vector else out

    def inverse_parts(self, s_inv: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """P (levels, q, q): H^-1's diagonal blocks of the first block; K (levels q x r, dense):
        its cross block with the sign flipped (A^-1 C S^-1); S^-1 (r x r): the rest's block."""
        s_inv = self.s_inverse() if s_inv is None else s_inv
        inv_l = 1.0 / self.chol_a if self.q == 1 else np.linalg.inv(self.chol_a)
        base = np.swapaxes(inv_l, 1, 2) @ inv_l               # A_l^-1 = L^-T L^-1
        if not self.r:
            return base, np.zeros((self.levels * self.q, 0)), s_inv
        gs = np.asarray(self.g @ s_inv)                        # (L q, r): G S^-1
        k = level_solve(self.chol_a, gs, transpose=True)       # L^-T G S^-1 = A^-1 C S^-1
        g_dense = self.g.toarray() if sparse.issparse(self.g) else self.g
        inner = gs.reshape(self.levels, self.q, -1) @ np.swapaxes(g_dense.reshape(self.levels, self.q, -1), 1, 2)
        p = base + np.swapaxes(inv_l, 1, 2) @ inner @ inv_l
        return p, k, s_inv
