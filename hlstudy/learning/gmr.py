"""Step 4 of the learner: a Gaussian mixture over ``[t, x, y, force, t_norm]`` per stroke
and Gaussian mixture regression (GMR) of the last four on ``t``.

EM is scikit-learn's ``GaussianMixture`` algorithm (full covariances, ``reg_covar`` = 1e-6
added to the diagonal, as the authors add 1e-6 I), written out in
:func:`expectation_maximisation` with the components stacked (the same steps and stopping
rule; scikit-learn itself runs the ``init="kmeans"`` option).  Where the authors start EM from K random data
rows, unseeded, and always run 100 iterations, we start from a *time-binned*
initialisation (Calinon's standard for trajectory GMMs): the training rows are cut into K
equal spans of ``t`` and each span's mean and covariance start one component.  It is
deterministic, puts every component on the trajectory in time order, and EM then stops
when the mean log-likelihood per sample gains less than 1e-3 nats (at most 100
iterations).  Measured on all 52 characters: tol 1e-6 / 1e-4 / 1e-3 give median
mean |dx| 0.254 / 0.252 / 0.263 mm against the published files, in 27.9 / 24.5 / 16.9 s;
the differences are far inside the spread between seeds of the authors' own code.  ``init="kmeans"``
gives scikit-learn's k-means initialisation with ``n_init`` seeded restarts instead.

GMR (Ghahramani & Jordan 1994; Calinon 2007) is written out here: for query ``t``,
``h_k(t) ∝ w_k N(t; mu_k,t, S_k,tt)``, the conditional means
``m_k(t) = mu_k,o + S_k,ot S_k,tt^-1 (t - mu_k,t)``, the mean ``sum_k h_k m_k`` and the
covariance ``sum_k h_k (S_k,oo - S_k,ot S_k,tt^-1 S_k,to + m_k m_k^T) - m m^T`` (the law of
total covariance over components).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.special import logsumexp

N_COMPONENTS = 20
REG_COVAR = 1e-6
MAX_ITER = 100
TOL = 1e-3


@dataclass(frozen=True)
class Mixture:
    """Weights (K,), means (K, D), covariances (K, D, D) of a fitted mixture."""

    weights: np.ndarray
    means: np.ndarray
    covariances: np.ndarray
    n_iter: int = 0
    converged: bool = True


def time_binned_init(data: np.ndarray, n_components: int, reg_covar: float = REG_COVAR
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Weights, means and precisions from K equal spans of column 0 (time).

    >>> w, m, p = time_binned_init(np.column_stack([np.arange(10.0), np.arange(10.0) ** 2]), 2)
    >>> w.tolist(), m[:, 0].tolist()
    ([0.5, 0.5], [2.0, 7.0])
    """
    t = data[:, 0]
    edges = np.linspace(t.min(), t.max(), n_components + 1)
    label = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, n_components - 1)
    dim = data.shape[1]
    weights = np.empty(n_components)
    means = np.empty((n_components, dim))
    precisions = np.empty((n_components, dim, dim))
    overall = np.cov(data, rowvar=False) + reg_covar * np.eye(dim)
    for k in range(n_components):
        rows = data[label == k]
        weights[k] = max(len(rows), 1)
        means[k] = rows.mean(axis=0) if len(rows) else data[np.argmin(np.abs(t - edges[k:k + 2].mean()))]
        cov = np.cov(rows, rowvar=False) + reg_covar * np.eye(dim) if len(rows) > dim else overall
        precisions[k] = np.linalg.inv(cov)
    return weights / weights.sum(), means, precisions


def fit_mixture(data: np.ndarray, n_components: int = N_COMPONENTS, init: str = "time", seed: int = 0,
                n_init: int = 3) -> Mixture:
    """EM for a full-covariance Gaussian mixture on ``data`` (rows = samples, column 0 = t).

    >>> rng = np.random.default_rng(0); t = np.repeat(np.linspace(0, 1, 50), 4)
    >>> m = fit_mixture(np.column_stack([t, np.sin(3 * t) + 0.01 * rng.normal(size=t.size)]), 4)
    >>> m.means.shape
    (4, 2)
    """
    n_components = min(n_components, len(data))
    if init == "time":
        return expectation_maximisation(np.asarray(data, dtype=float), *time_binned_init(data, n_components))
    if init != "kmeans":
        raise ValueError(f"init must be 'time' or 'kmeans', not {init!r}")
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.mixture import GaussianMixture

    model = GaussianMixture(n_components, covariance_type="full", reg_covar=REG_COVAR, max_iter=MAX_ITER,
                            tol=TOL, init_params="kmeans", n_init=n_init, random_state=seed)
    with warnings.catch_warnings():
        # Not converging within MAX_ITER is reported on the result (``converged``), not warned.
        warnings.simplefilter("ignore", ConvergenceWarning)
        model.fit(data)
    return Mixture(model.weights_, model.means_, model.covariances_, int(model.n_iter_), bool(model.converged_))


def expectation_maximisation(data: np.ndarray, weights: np.ndarray, means: np.ndarray, precisions: np.ndarray,
                             reg_covar: float = REG_COVAR, max_iter: int = MAX_ITER, tol: float = TOL) -> Mixture:
    """EM for a full-covariance mixture from given weights, means and precisions, step for
    step as scikit-learn's ``GaussianMixture.fit`` runs it from ``weights_init``,
    ``means_init`` and ``precisions_init`` (the same E and M steps, the same regularisation,
    stopping rule and final parameters), with the K components stacked into single array
    operations: a (K, D, D) Cholesky instead of K small calls per iteration, and the sums
    over samples as products with the samples' outer products.  The parameters agree with
    scikit-learn's to rounding (1e-10 here), the iteration counts are the same.

    >>> rng = np.random.default_rng(0); x = np.column_stack([np.linspace(0, 1, 200), rng.normal(size=200)])
    >>> w, m, p = time_binned_init(x, 3)
    >>> ours = expectation_maximisation(x, w, m, p)
    >>> from sklearn.mixture import GaussianMixture
    >>> skl = GaussianMixture(3, reg_covar=REG_COVAR, tol=TOL, weights_init=w, means_init=m,
    ...                       precisions_init=p).fit(x)
    >>> bool(np.allclose(ours.means, skl.means_, atol=1e-10)), ours.n_iter == skl.n_iter_
    (True, True)
    """
    n, dim = data.shape
    eye = np.eye(dim)
    try:
        precision = np.asarray(precisions, dtype=float)
        np.linalg.cholesky(precision)
    except np.linalg.LinAlgError:
        raise ValueError("a starting precision matrix of the mixture is not positive definite") from None
    # Centred once, so that the expanded quadratic forms below lose no digits; every product
    # over the n samples is then one matrix product with the samples' outer products.
    centre = data.mean(axis=0)
    x = data - centre
    outer = (x[:, :, None] * x[:, None, :]).reshape(n, dim * dim)          # (n, D*D)
    means = means - centre
    lower_bound, converged, n_iter = -np.inf, False, 0
    log_2pi = dim * np.log(2 * np.pi)
    for n_iter in range(1, max_iter + 1):  # noqa: B007 - n_iter is the count of iterations run
        previous = lower_bound
        # E step: (x - mu)' P (x - mu) = x'Px - 2 mu'Px + mu'P mu, and log|P|^(1/2)
        log_det = 0.5 * np.linalg.slogdet(precision)[1]
        p_mu = np.matmul(precision, means[:, :, None])[:, :, 0]                 # (K, D)
        quad = outer @ precision.reshape(-1, dim * dim).T - 2 * x @ p_mu.T + np.sum(means * p_mu, axis=1)
        weighted = -0.5 * (log_2pi + quad) + log_det + np.log(weights)
        # log-sum-exp over components, written out (scipy's costs 30x more at this size)
        top = weighted.max(axis=1, keepdims=True)
        with np.errstate(under="ignore"):
            shifted = np.exp(weighted - top)
        total = shifted.sum(axis=1, keepdims=True)
        log_norm = (top + np.log(total))[:, 0]
        resp = shifted / total
        # M step
        nk = resp.sum(axis=0) + 10 * np.finfo(float).eps
        means = (resp.T @ x) / nk[:, None]
        second = (resp.T @ outer).reshape(-1, dim, dim) / nk[:, None, None]
        covariances = second - means[:, :, None] * means[:, None, :] + reg_covar * eye
        weights = nk / nk.sum()
        try:
            cov_chol = np.linalg.cholesky(covariances)
        except np.linalg.LinAlgError:
            raise ValueError("a mixture component's covariance collapsed (a singleton or repeated samples); "
                             "use fewer components") from None
        inv_chol = np.linalg.solve(cov_chol, np.broadcast_to(eye, covariances.shape))
        precision = np.matmul(inv_chol.transpose(0, 2, 1), inv_chol)
        lower_bound = float(log_norm.mean())
        if abs(lower_bound - previous) < tol:
            converged = True
            break
    means = means + centre
    return Mixture(weights, means, covariances, int(n_iter), converged)


def regress(mixture: Mixture, query: np.ndarray, in_dim: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """GMR of all other dimensions on dimension ``in_dim``: means (n, D-1), covariances (n, D-1, D-1).

    >>> m = Mixture(np.array([1.0]), np.array([[0.0, 1.0]]), np.array([[[1.0, 0.5], [0.5, 1.0]]]))
    >>> mean, cov = regress(m, np.array([2.0]))
    >>> float(mean[0, 0]), float(cov[0, 0, 0])
    (2.0, 0.75)
    """
    query = np.asarray(query, dtype=float)
    out = [d for d in range(mixture.means.shape[1]) if d != in_dim]
    mu_t = mixture.means[:, in_dim]                                   # (K,)
    mu_o = mixture.means[:, out]                                      # (K, O)
    s_tt = mixture.covariances[:, in_dim, in_dim]                     # (K,)
    s_ot = mixture.covariances[:, out, in_dim]                        # (K, O)
    s_oo = mixture.covariances[:, out][:, :, out]                     # (K, O, O)
    diff = query[:, None] - mu_t[None, :]                             # (n, K)
    log_h = np.log(mixture.weights)[None, :] - 0.5 * (np.log(2 * np.pi * s_tt)[None, :] + diff ** 2 / s_tt[None, :])
    h = np.exp(log_h - logsumexp(log_h, axis=1, keepdims=True))       # (n, K)
    gain = s_ot / s_tt[:, None]                                       # (K, O)
    cond_means = mu_o[None, :, :] + diff[:, :, None] * gain[None, :, :]   # (n, K, O)
    cond_cov = s_oo - np.einsum("ko,kp->kop", gain, s_ot)             # (K, O, O)
    mean = np.einsum("nk,nko->no", h, cond_means)
    second = np.einsum("nk,kop->nop", h, cond_cov) + np.einsum("nk,nko,nkp->nop", h, cond_means, cond_means)
    cov = second - np.einsum("no,np->nop", mean, mean)
    return mean, cov
