"""Satterthwaite's degrees of freedom as lmerTest computes them (Kuznetsova, Brockhoff &
Christensen 2017, "lmerTest Package: Tests in Linear Mixed Effects Models", J Stat Softw 82(13)).

With the variance parameters ``varpar = (theta, sigma)``, ``A = 2 H^+`` the asymptotic covariance
of their estimates (H the Hessian of the REML or ML deviance in varpar, H^+ its Moore-Penrose
inverse over the eigenvalues above 1e-8: a parameter on its boundary included, as lmerTest
includes it) and ``C(varpar)`` the covariance of the fixed effects,

    df(l) = 2 (l' C l)^2 / (g' A g),   g = d (l' C l) / d varpar.

lmerTest differentiates the deviance and C numerically (numDeriv's Richardson extrapolation);
:func:`hlstudy.lmer` differentiates the deviance's *exact* gradient (:mod:`hlstudy.models.pls`),
so H carries no rounding noise from second differences of a criterion of size ~10^4.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def central_hessian(f: Callable[[np.ndarray], float], x: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """The Hessian of ``f`` at ``x`` by central differences with one step per coordinate.

    >>> central_hessian(lambda v: v[0] ** 2 * v[1], np.array([1.0, 2.0]), np.array([1e-3, 1e-3])).round(6).tolist()
    [[4.0, 2.0], [2.0, 0.0]]
    """
    k = len(x)
    h = np.zeros((k, k))
    for i in range(k):
        for j in range(i, k):
            ei, ej = np.eye(k)[i] * steps[i], np.eye(k)[j] * steps[j]
            h[i, j] = h[j, i] = (f(x + ei + ej) - f(x + ei - ej) - f(x - ei + ej) + f(x - ei - ej)) / (
                4 * steps[i] * steps[j])
    return h


#: numDeriv's default steps (Gilbert & Varadhan, R package numDeriv), as lmerTest uses them:
#: a relative step ``d``, an absolute one ``eps`` where |x| < ``ZERO_TOL``, ``R`` halvings.
HESSIAN_STEP, JACOBIAN_STEP, ABSOLUTE_STEP, ZERO_TOL, RICHARDSON_R = 0.1, 1e-4, 1e-4, (2.220446e-16 / 7e-7) ** 0.5, 4


def _first_steps(x: np.ndarray, d: float) -> np.ndarray:
    return np.abs(d * x) + ABSOLUTE_STEP * (np.abs(x) < ZERO_TOL)


def _extrapolate(values: list) -> np.ndarray:
    """Richardson extrapolation of central differences at steps h, h/2, h/4, ..."""
    a = [np.asarray(v, dtype=float) for v in values]
    for m in range(1, len(a)):
        a = [(a[k + 1] * 4.0**m - a[k]) / (4.0**m - 1) for k in range(len(a) - 1)]
    return a[0]


def richardson_hessian(f: Callable[[np.ndarray], float], x: np.ndarray) -> np.ndarray:
    """The Hessian of ``f`` at ``x`` by Richardson-extrapolated central differences (numDeriv's
    ``hessian``: first step 10 % of each coordinate, 1e-4 at zero, four halvings).

    >>> richardson_hessian(lambda v: v[0] ** 2 * v[1] + np.exp(v[1]), np.array([1.0, 0.0])).round(5).tolist()
    [[0.0, 2.0], [2.0, 1.0]]
    """
    x = np.asarray(x, dtype=float)
    n, f0 = len(x), f(x)
    h0 = _first_steps(x, HESSIAN_STEP)
    diag = np.zeros(n)
    for i in range(n):
        e = np.eye(n)[i]
        estimates = [(f(x + e * h0[i] / 2**r) - 2 * f0 + f(x - e * h0[i] / 2**r)) / (h0[i] / 2**r) ** 2
                     for r in range(RICHARDSON_R)]
        diag[i] = _extrapolate(estimates)
    hess = np.diag(diag)
    for i in range(n):
        for j in range(i):
            estimates = []
            for r in range(RICHARDSON_R):
                h = h0 / 2**r
                step = np.eye(n)[i] * h[i] + np.eye(n)[j] * h[j]
                estimates.append((f(x + step) - 2 * f0 + f(x - step) - diag[i] * h[i] ** 2 - diag[j] * h[j] ** 2)
                                 / (2 * h[i] * h[j]))
            hess[i, j] = hess[j, i] = _extrapolate(estimates)
    return hess


def richardson_jacobian(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, step: float = JACOBIAN_STEP,
                        levels: int = RICHARDSON_R) -> np.ndarray:
    """The Jacobian (outputs x inputs) of ``f`` at ``x`` by Richardson-extrapolated central
    differences (numDeriv's ``jacobian``: first step ``step`` (1e-4) of each coordinate, 1e-4 at
    zero; ``levels`` halvings, numDeriv's 4).

    >>> richardson_jacobian(lambda v: np.array([v[0] * v[1], v[1] ** 3]), np.array([2.0, 1.0])).round(8).tolist()
    [[1.0, 2.0], [0.0, 3.0]]
    """
    x = np.asarray(x, dtype=float)
    h0 = _first_steps(x, step)
    columns = []
    for i in range(len(x)):
        e = np.eye(len(x))[i]
        columns.append(_extrapolate([(np.ravel(f(x + e * h0[i] / 2**r)) - np.ravel(f(x - e * h0[i] / 2**r)))
                                     / (2 * h0[i] / 2**r) for r in range(levels)]))
    return np.column_stack(columns)


def varpar_covariance(hessian: np.ndarray, tol: float = 1e-8) -> tuple[np.ndarray, int]:
    """lmerTest's asymptotic covariance of the variance parameters, 2 H^+ (H^+ the
    Moore-Penrose inverse over the eigenvalues above ``tol``), and how many eigenvalues were at
    or below it (a boundary fit, or one that has not converged).

    >>> varpar_covariance(np.array([[4.0, 0.0], [0.0, 0.0]]))
    (array([[0.5, 0. ],
           [0. , 0. ]]), 1)
    """
    values, vectors = np.linalg.eigh((hessian + hessian.T) / 2)
    keep = values > tol
    inverse = (vectors[:, keep] / values[keep]) @ vectors[:, keep].T
    return 2.0 * inverse, int((~keep).sum())


def varpar_inference(deviance: Callable[[np.ndarray], float], cov_beta: Callable[[np.ndarray], np.ndarray],
                     varpar: np.ndarray) -> tuple[np.ndarray, np.ndarray, int, np.ndarray]:
    """What lmerTest keeps for Satterthwaite's df at the optimum ``varpar`` = (theta, sigma): the
    Hessian of ``deviance``, the covariance of varpar (:func:`varpar_covariance`), how many of
    its eigenvalues were flat, and the Jacobian of ``cov_beta`` (p*p x k).

    >>> h, cov, flat, jac = varpar_inference(lambda v: float(v @ v), lambda v: np.array([[v[0] ** 2]]),
    ...                                      np.array([1.0]))
    >>> round(float(cov[0, 0]), 6), round(float(jac[0, 0]), 6)
    (1.0, 2.0)
    """
    hessian = richardson_hessian(deviance, varpar)
    cov_varpar, flat = varpar_covariance(hessian)
    return hessian, cov_varpar, flat, richardson_jacobian(cov_beta, varpar)


def satterthwaite_df(contrasts: np.ndarray, cov_beta: np.ndarray, jacobian: np.ndarray,
                     cov_varpar: np.ndarray) -> np.ndarray:
    """Satterthwaite's df of each contrast (a row of ``contrasts``): 2 V^2 / (g' A g) with
    V = l' C l, g = dV/dvarpar (``jacobian``: p*p x k, d vec(C) / d varpar) and A =
    ``cov_varpar`` (lmerTest's ``contest1D``).

    >>> satterthwaite_df(np.eye(1), np.array([[2.0]]), np.array([[1.0]]), np.array([[0.5]])).tolist()
    [16.0]
    """
    p = cov_beta.shape[0]
    if p == 0 or len(contrasts) == 0:
        return np.zeros(len(contrasts))
    jac = jacobian.reshape(p, p, -1)
    # each as matrix products (BLAS): einsum's three-operand loops take c p^2 k steps in C
    var = np.einsum("ci,ci->c", contrasts @ cov_beta, contrasts)
    grad = np.stack([np.einsum("ci,ci->c", contrasts @ jac[:, :, k], contrasts) for k in range(jac.shape[2])],
                    axis=1) if jac.shape[2] else np.zeros((len(contrasts), 0))
    denom = np.einsum("ck,ck->c", grad @ cov_varpar, grad)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(denom > 0, 2.0 * var**2 / denom, np.inf)
