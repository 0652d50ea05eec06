"""Small-sample inference for the crossed model: Satterthwaite t tests and a parametric
bootstrap likelihood-ratio test.

Satterthwaite degrees of freedom follow lmerTest (Kuznetsova, Brockhoff & Christensen 2017,
"lmerTest Package: Tests in Linear Mixed Effects Models", J Stat Softw 82(13)): with the
variance parameters ``varpar = (theta_rater, theta_character, sigma)``, ``A = 2 H^-1`` the
asymptotic covariance of their REML estimates (H the Hessian of the REML deviance), and
``C(varpar) = sigma^2 (R_X'R_X)^-1`` the covariance of the fixed effects,

    df_j = 2 C_jj^2 / (g_j' A g_j),   g_j = d C_jj / d varpar,

with H and g by numDeriv's Richardson extrapolation and H inverted over its eigenvalues above
1e-8 (a parameter on its boundary, a singular fit, included as lmerTest includes it).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy import special  # the t, normal and chi2 tails without importing scipy.stats (1-2 s)

from hlstudy.models.crossed import CrossedFit, deviance, fit_crossed, solve


def _varpar(fit: CrossedFit) -> np.ndarray:
    return np.array([*fit.theta, fit.sigma])


def _cov_beta(fit: CrossedFit, varpar: np.ndarray) -> np.ndarray:
    return varpar[-1] ** 2 * solve(fit.data, varpar[:-1], effects=False).rx_inv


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


def satterthwaite(fit: CrossedFit) -> tuple[np.ndarray, np.ndarray]:
    """Satterthwaite df and t-test p-values, one per fixed effect, for REML and ML fits alike
    (lmerTest's method: :func:`richardson_hessian` of the deviance in (theta, sigma), its
    Moore-Penrose inverse, :func:`richardson_jacobian` of Cov(beta); :func:`satterthwaite_df`).

    >>> import hlstudy as hl
    >>> df, p = satterthwaite(hl.mixed_model(hl.load_ratings(), groups=("rater_key", "char_id")).fit)
    >>> df.round(2).tolist()
    [26.04, 50.0]
    """
    varpar = _varpar(fit)
    _, cov_varpar, _, jacobian = varpar_inference(lambda v: deviance(fit.data, v, reml=fit.reml),
                                                  lambda v: _cov_beta(fit, v), varpar)
    cov_beta = _cov_beta(fit, varpar)
    df = satterthwaite_df(np.eye(fit.data.p), cov_beta, jacobian, cov_varpar)
    t = fit.beta / np.sqrt(np.diag(cov_beta))
    return df, 2.0 * special.stdtr(df, -np.abs(t))


def z_pvalues(fit: CrossedFit) -> np.ndarray:
    """Wald z-test p-values (what statsmodels MixedLM reports): anti-conservative here."""
    return 2.0 * special.ndtr(-np.abs(fit.beta / fit.se))


def parametric_bootstrap_lrt(y: np.ndarray, x: np.ndarray, a: np.ndarray, b: np.ndarray | list[np.ndarray],
                             drop: list[int], n_boot: int, seed: int) -> dict[str, float]:
    """Parametric-bootstrap likelihood-ratio test of dropping columns ``drop`` of ``x``.

    ML fits of the full and reduced models; the reduced model's estimates simulate
    ``n_boot`` data sets (seeded), both models are refitted to each, and
    p = (1 + #{LR* >= LR}) / (n_boot + 1).  Also returns the chi-square p of the LR.
    ``b`` may be several dense factors (a list of codes), as in :func:`fit_crossed`.
    """
    dense = list(b) if isinstance(b, list | tuple) else [b]
    factor_names = tuple(f"f{k}" for k in range(1 + len(dense)))
    keep = [j for j in range(x.shape[1]) if j not in drop]
    names = [f"x{j}" for j in range(x.shape[1])]
    full = fit_crossed(y, x, a, dense if len(dense) > 1 else b, names, factor_names=factor_names, reml=False)
    reduced = fit_crossed(y, x[:, keep], a, dense if len(dense) > 1 else b, [names[j] for j in keep],
                          factor_names=factor_names, reml=False)
    lr = reduced.criterion - full.criterion
    rng = np.random.default_rng(seed)
    var = list(reduced.variances.values())
    mean = x[:, keep] @ reduced.beta
    exceed = 0
    for _ in range(n_boot):
        y_star = mean + rng.normal(0, np.sqrt(var[0]), reduced.levels[0])[a]
        for k, codes in enumerate(dense):
            y_star = y_star + rng.normal(0, np.sqrt(var[1 + k]), reduced.levels[1 + k])[codes]
        y_star = y_star + rng.normal(0, np.sqrt(var[-1]), len(y))
        # Refits start from the fitted theta: the simulated data share the model's scale.
        lr_star = (fit_crossed(y_star, x[:, keep], a, dense if len(dense) > 1 else b, [names[j] for j in keep],
                               factor_names=factor_names, reml=False, starts=[reduced.theta]).criterion
                   - fit_crossed(y_star, x, a, dense if len(dense) > 1 else b, names, factor_names=factor_names,
                                 reml=False, starts=[full.theta]).criterion)
        exceed += lr_star >= lr - 1e-9
    return {"lr": float(lr), "p_boot": float((1 + exceed) / (n_boot + 1)),
            "p_chi2": float(special.chdtrc(len(drop), max(lr, 0.0))), "n_boot": int(n_boot), "seed": int(seed)}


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


def richardson_jacobian(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray) -> np.ndarray:
    """The Jacobian (outputs x inputs) of ``f`` at ``x`` by Richardson-extrapolated central
    differences (numDeriv's ``jacobian``: first step 1e-4 of each coordinate, 1e-4 at zero).

    >>> richardson_jacobian(lambda v: np.array([v[0] * v[1], v[1] ** 3]), np.array([2.0, 1.0])).round(8).tolist()
    [[1.0, 2.0], [0.0, 3.0]]
    """
    x = np.asarray(x, dtype=float)
    h0 = _first_steps(x, JACOBIAN_STEP)
    columns = []
    for i in range(len(x)):
        e = np.eye(len(x))[i]
        columns.append(_extrapolate([(np.ravel(f(x + e * h0[i] / 2**r)) - np.ravel(f(x - e * h0[i] / 2**r)))
                                     / (2 * h0[i] / 2**r) for r in range(RICHARDSON_R)]))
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
    jac = jacobian.reshape(p, p, -1)
    var = np.einsum("ci,ij,cj->c", contrasts, cov_beta, contrasts)
    grad = np.einsum("ci,ijk,cj->ck", contrasts, jac, contrasts)
    denom = np.einsum("ck,kl,cl->c", grad, cov_varpar, grad)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(denom > 0, 2.0 * var**2 / denom, np.inf)
