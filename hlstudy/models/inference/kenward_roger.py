"""Kenward & Roger's (1997) small-sample inference for a REML fit: the adjusted covariance of the
fixed effects and the F test's scaling and df, as pbkrtest computes them (Halekoh & Højsgaard
2014, "A Kenward-Roger approximation and parametric bootstrap methods for tests in linear
mixed models - the R package pbkrtest", J Stat Softw 59(9)).

With V = sum_r gamma_r G_r the marginal covariance of y (gamma: each random term's variances
and covariances, then the residual variance; G_r = dV/dgamma_r), Phi = (X'V^-1X)^-1,
P_r = -X'V^-1 G_r V^-1 X, Q_rs = X'V^-1 G_r V^-1 G_s V^-1 X and W = 2 I^-1 (I the expected
information of gamma, from tr(V^-1 G_r V^-1 G_s), Q and P):

    Phi_A = Phi + 2 Phi [sum_rs W_rs (Q_rs - P_r Phi P_s)] Phi

and for a contrast L of rank q, A1 and A2 from Theta = L'(L Phi L')^-1 L give the df and the
scaling of the Wald F built on Phi_A.  Everything here is dense in the n observations (n x n
matrices), as in pbkrtest, so it stops at :data:`MAX_OBSERVATIONS` (emmeans' own
``pbkrtest.limit`` is 3,000) with a message pointing to Satterthwaite's df.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg

from hlstudy.models.design import ModelError

#: pbkrtest works with n x n matrices; beyond this many observations Satterthwaite's df are the tool.
MAX_OBSERVATIONS = 5000


@dataclass(frozen=True)
class KenwardRoger:
    """Phi_A and the parts the df need: P_r and W (pbkrtest's ``vcovAdj`` attributes)."""

    phi: np.ndarray      # the unadjusted covariance of beta
    phi_a: np.ndarray    # the adjusted one
    p: list[np.ndarray]
    w: np.ndarray


def kenward_roger(x: np.ndarray, phi: np.ndarray, matrices: list[np.ndarray], gamma: np.ndarray) -> KenwardRoger:
    """pbkrtest's ``vcovAdj``: Phi_A and its parts from the fixed-effects design ``x`` (n x p), the
    REML covariance of beta ``phi``, the derivative matrices G_r of V and their parameters gamma
    (V = sum gamma_r G_r; :meth:`hlstudy.models.lmer.LinearMixedFit.kenward_roger` builds them).

    >>> x = np.ones((4, 1)); g = [np.kron(np.eye(2), np.ones((2, 2))), np.eye(4)]
    >>> kr = kenward_roger(x, np.array([[0.75]]), g, np.array([1.0, 1.0]))
    >>> round(float(kr.phi_a[0, 0]), 4) >= 0.75
    True
    """
    n = x.shape[0]
    if n > MAX_OBSERVATIONS:
        raise ModelError(f"Kenward-Roger's method works with {n} x {n} matrices here (as pbkrtest does) and stops "
                         f"at {MAX_OBSERVATIONS:,} observations: use Satterthwaite's df")
    g = matrices
    v = sum(gm * gr for gm, gr in zip(gamma, g, strict=True))
    v_inv = linalg.cho_solve(linalg.cho_factor(v), np.eye(len(v)))
    tt = v_inv @ x
    hh = [gr @ v_inv for gr in g]
    oo = [h @ x for h in hh]
    k = len(g)
    p_list = [-(o.T @ tt + (o.T @ tt).T) / 2 for o in oo]
    q_mat = {(r, s): oo[r].T @ v_inv @ oo[s] for r in range(k) for s in range(r, k)}
    info = np.empty((k, k))
    for r in range(k):
        for s in range(r, k):
            trace = float(np.sum(hh[r].T * hh[s]))
            info[r, s] = info[s, r] = (trace - 2 * float(np.sum(phi * q_mat[r, s]))
                                       + float(np.sum((phi @ p_list[r]) * (p_list[s] @ phi))))
    w = 2 * (np.linalg.inv(info) if np.min(np.abs(np.linalg.eigvalsh(info))) > 1e-10 else np.linalg.pinv(info))
    w = (w + w.T) / 2
    u = np.zeros_like(phi)
    for r in range(k - 1):
        for s in range(r + 1, k):
            u += w[r, s] * (q_mat[r, s] - p_list[r] @ phi @ p_list[s])
    u = u + u.T
    for r in range(k):
        u += w[r, r] * (q_mat[r, r] - p_list[r] @ phi @ p_list[r])
    return KenwardRoger(phi, phi + 2 * phi @ u @ phi, p_list, w)


def kr_test(kr: KenwardRoger, contrast: np.ndarray, beta: np.ndarray) -> dict[str, float]:
    """The Kenward-Roger F test of L beta = 0: ``F`` (scaled), ``num_df``, ``den_df``, ``scaling``
    (pbkrtest's ``KRmodcomp``; one row of L: the t test's df)."""
    contrast = np.atleast_2d(contrast)
    q = int(np.linalg.matrix_rank(contrast))
    phi = kr.phi
    theta = contrast.T @ np.linalg.solve(contrast @ phi @ contrast.T, contrast)
    theta_phi = theta @ phi
    a1 = a2 = 0.0
    k = len(kr.p)
    for i in range(k):
        for j in range(i, k):
            e = 1.0 if i == j else 2.0
            ui = theta_phi @ kr.p[i] @ phi
            uj = theta_phi @ kr.p[j] @ phi
            a1 += e * kr.w[i, j] * np.trace(ui) * np.trace(uj)
            a2 += e * kr.w[i, j] * float(np.sum(ui * uj.T))
    b = (a1 + 6 * a2) / (2 * q)
    g = ((q + 1) * a1 - (q + 4) * a2) / ((q + 2) * a2)
    c1 = g / (3 * q + 2 * (1 - g))
    c2 = (q - g) / (3 * q + 2 * (1 - g))
    c3 = (q + 2 - g) / (3 * q + 2 * (1 - g))
    v0 = 1 + c1 * b
    v0 = 0.0 if abs(v0) < 1e-10 else v0
    v1, v2 = 1 - c2 * b, 1 - c3 * b
    ratio = 1.0 if abs(1 - a2 / q) < 1e-14 and abs(v1) < 1e-14 else (1 - a2 / q) / v1
    rho = ratio**2 * v0 / v2 / q
    df2 = 4 + (q + 2) / (q * rho - 1)
    scaling = 1.0 if abs(df2 - 2) < 1e-2 else df2 * (1 - a2 / q) / (df2 - 2)
    lb = contrast @ beta
    wald = float(lb @ np.linalg.solve(contrast @ kr.phi_a @ contrast.T, lb))
    return {"F": scaling * wald / q, "F_unscaled": wald / q, "num_df": q, "den_df": float(df2), "scaling": scaling}
