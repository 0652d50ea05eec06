"""The ordered beta mixed model (Kubinec 2023) as glmmTMB's ``ordbeta`` family fits it:
:func:`ordbeta`, for any lme4-style random part.

    y = (score - lo) / (hi - lo) in [0, 1];   eta = X beta + Z b,   b ~ N(0, Sigma),
    F the logistic function, cutpoints k1 < k2:
    P(y = 0) = 1 - F(eta - k1),   P(y = 1) = F(eta - k2),
    p(y) = [F(eta - k1) - F(eta - k2)] Beta(y; mu phi, (1 - mu) phi),  mu = F(eta), 0 < y < 1.

The slider's piles at its ends are the two discrete outcomes; the values between are beta
distributed with the same linear predictor.  When no rating lies at 0 (or at 100) the lower
(upper) cutpoint is not identified: it is left out (``k1 = -inf``, ``k2 = +inf``) and the
fit says so, rather than reporting a cutpoint that ran off to infinity.

The random effects are integrated out by the Laplace approximation of
:mod:`hlstudy.models.laplace` (exact gradient, SEs from the Hessian as glmmTMB's
``sdreport``); this module gives it the observation model (:class:`OrderedBetaFamily`).
``tests/R/ordbeta.R`` checks it against glmmTMB 1.1.5.

Reference: Kubinec, R. (2023). Ordered beta regression: a parsimonious, well-fitting model
for continuous data with lower and upper bounds. Political Analysis 31(4), 519-536.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import special

from hlstudy.display import agree, counted, named_vector, r_format
from hlstudy.models.design import ModelError, is_factor
from hlstudy.models.formula import parse_formula
from hlstudy.models.frame import ModelFrame, model_frame
from hlstudy.models.glmm import (
    LaplaceResult,
    average_effects,
    counterfactual_designs,
    random_part,
    standard_notes,
)
from hlstudy.models.laplace import LaplaceFit, Terms, fit_laplace
from hlstudy.provenance import Provenance, provenance_of
from hlstudy.results import Result, json_ready
from hlstudy.scale import SCORE_BOUNDS


@dataclass(frozen=True)
class _Observations:
    """The response split into its three kinds (row indices), with the middle values' logs."""

    y: np.ndarray
    zero: np.ndarray
    one: np.ndarray
    mid: np.ndarray
    log_y: np.ndarray      # log y of the middle values
    log_1my: np.ndarray    # log(1 - y) of the middle values

    @classmethod
    def of(cls, y: np.ndarray) -> _Observations:
        zero, one = np.flatnonzero(y == 0.0), np.flatnonzero(y == 1.0)
        mid = np.flatnonzero((y != 0.0) & (y != 1.0))
        return cls(y, zero, one, mid, np.log(y[mid]), np.log1p(-y[mid]))


def _logistic_terms(x: np.ndarray) -> tuple[np.ndarray, ...]:
    """F, f = F', f' of the logistic function at x."""
    big = special.expit(x)
    f = big * (1 - big)
    return big, f, f * (1 - 2 * big)


#: Shifts before the asymptotic series of the polygamma functions (x + 6 >= 6: error < 1e-11).
_POLYGAMMA_SHIFT = 6


def trigamma(x: np.ndarray) -> np.ndarray:
    """psi'(x) for x > 0: six steps of the recurrence psi'(x) = psi'(x + 1) + 1/x^2, then the
    asymptotic series (relative error below 1e-11; scipy's ``polygamma(1, x)`` is ~10x slower).

    >>> bool(np.allclose(trigamma(np.array([1e-3, 0.5, 7.0, 300.0])), special.polygamma(1, [1e-3, 0.5, 7.0, 300.0]),
    ...                  rtol=1e-11))
    True
    """
    out = np.zeros_like(x)
    z = x.copy()
    for _ in range(_POLYGAMMA_SHIFT):
        out += 1.0 / (z * z)
        z += 1.0
    w = 1.0 / (z * z)
    return out + 1.0 / z + w / 2 + w / z * (1.0 / 6 + w * (-1.0 / 30 + w * (1.0 / 42 + w * (-1.0 / 30 + w * 5.0 / 66))))


def tetragamma(x: np.ndarray) -> np.ndarray:
    """psi''(x) for x > 0, as :func:`trigamma` (psi''(x) = psi''(x + 1) - 2/x^3).

    >>> bool(np.allclose(tetragamma(np.array([1e-3, 0.5, 7.0, 300.0])), special.polygamma(2, [1e-3, 0.5, 7.0, 300.0]),
    ...                  rtol=1e-10))
    True
    """
    out = np.zeros_like(x)
    z = x.copy()
    for _ in range(_POLYGAMMA_SHIFT):
        out -= 2.0 / (z * z * z)
        z += 1.0
    w = 1.0 / (z * z)
    return out - w - w / z - w * w * (0.5 + w * (-1.0 / 6 + w * (1.0 / 6 + w * (-3.0 / 10 + w * 5.0 / 6))))


_TERM_NAMES = ("ll", "d1", "d2", "d3", "ll_k1", "d1_k1", "d2_k1", "ll_k2", "d1_k2", "d2_k2", "ll_lphi", "d1_lphi",
               "d2_lphi")


def observation_terms(eta: np.ndarray, obs: _Observations, k1: float, k2: float, log_phi: float,
                      order: int = 2) -> dict[str, np.ndarray]:
    """Per observation: the log-likelihood ``ll``, its first three derivatives in eta
    (``d1``, ``d2``, ``d3``) and, for the outer gradient, the derivatives of ``ll``, ``d1``
    and ``d2`` in k1, k2 and log phi (``*_k1``, ``*_k2``, ``*_lphi``).  ``order`` 0 computes
    ``ll`` alone, 1 also ``d1`` and ``d2`` (the inner Newton solve), 2 everything.

    >>> obs = _Observations.of(np.array([0.0, 0.4, 1.0]))
    >>> t = observation_terms(np.array([0.5, 0.5, 0.5]), obs, -2.0, 2.5, np.log(5.0))
    >>> bool(np.isclose(np.exp(t["ll"][0]) + np.exp(t["ll"][2]), 1 - special.expit(2.5) + special.expit(-2.0)))
    True
    """
    names = _TERM_NAMES[:1] if order == 0 else _TERM_NAMES[:3] if order == 1 else _TERM_NAMES
    out = {name: np.zeros(len(eta)) for name in names}
    full = order == 2
    has_k1, has_k2 = np.isfinite(k1), np.isfinite(k2)
    # the piles: P(y = 0) = 1 - F(eta - k1), P(y = 1) = F(eta - k2)
    if has_k1 and len(obs.zero):
        a = eta[obs.zero] - k1
        out["ll"][obs.zero] = -np.logaddexp(0.0, a)
        if order:
            big, f, f1 = _logistic_terms(a)
            out["d1"][obs.zero], out["d2"][obs.zero] = -big, -f
            if full:
                out["d3"][obs.zero] = -f1
                out["ll_k1"][obs.zero], out["d1_k1"][obs.zero], out["d2_k1"][obs.zero] = big, f, f1
    if has_k2 and len(obs.one):
        b = eta[obs.one] - k2
        out["ll"][obs.one] = -np.logaddexp(0.0, -b)
        if order:
            big, f, f1 = _logistic_terms(b)
            out["d1"][obs.one], out["d2"][obs.one] = 1 - big, -f
            if full:
                out["d3"][obs.one] = -f1
                out["ll_k2"][obs.one], out["d1_k2"][obs.one], out["d2_k2"][obs.one] = -(1 - big), f, f1
    mid = obs.mid
    if not len(mid):
        return out
    e = eta[mid]
    # the middle: [F(eta - k1) - F(eta - k2)] Beta(y; mu phi, (1 - mu) phi)
    ll = np.zeros(len(mid))
    d1, d2, d3 = (np.zeros(len(mid)) for _ in range(3)) if order else (None, None, None)
    if has_k1:
        a = e - k1
        ll -= np.logaddexp(0.0, -a)
        if order:
            big, f, f1 = _logistic_terms(a)
            d1 += 1 - big
            d2 -= f
            if full:
                d3 -= f1
                out["ll_k1"][mid], out["d1_k1"][mid], out["d2_k1"][mid] = -(1 - big), f, f1
    if has_k2:
        b = e - k2
        ll -= np.logaddexp(0.0, b)
        if order:
            big, f, f1 = _logistic_terms(b)
            d1 -= big
            d2 -= f
            if full:
                d3 -= f1
                out["ll_k2"][mid], out["d1_k2"][mid], out["d2_k2"][mid] = big, f, f1
    if has_k1 and has_k2:
        # F(a) - F(b) = F(a) (1 - F(b)) (1 - exp(-(k2 - k1))): stable on the log scale.
        gap = k2 - k1
        ll += np.log(-np.expm1(-gap))
        if full:
            ratio = 1.0 / np.expm1(gap)
            out["ll_k1"][mid] -= ratio
            out["ll_k2"][mid] += ratio
    phi = np.exp(log_phi)
    mu = special.expit(e)
    m = mu * (1 - mu)
    p, q = mu * phi, (1 - mu) * phi
    log_y, log_1my = obs.log_y, obs.log_1my
    ll += (special.gammaln(phi) - special.gammaln(p) - special.gammaln(q) + (p - 1) * log_y + (q - 1) * log_1my)
    out["ll"][mid] = ll
    if order == 0:
        return out
    digamma_p, digamma_q = special.digamma(p), special.digamma(q)
    dev = (log_y - log_1my) - (digamma_p - digamma_q)
    trigamma_p, trigamma_q = trigamma(p), trigamma(q)
    t1 = trigamma_p + trigamma_q
    m1 = m * (1 - 2 * mu)
    out["d1"][mid] = d1 + phi * m * dev
    out["d2"][mid] = d2 + phi * m1 * dev - phi ** 2 * m ** 2 * t1
    if order == 1:
        return out
    t1_diff = trigamma_p * mu - trigamma_q * (1 - mu)
    psi2_p, psi2_q = tetragamma(p), tetragamma(q)
    m2 = m * (1 - 6 * mu + 6 * mu ** 2)
    out["d3"][mid] = d3 + phi * m2 * dev - 3 * phi ** 2 * m * m1 * t1 - phi ** 3 * m ** 3 * (psi2_p - psi2_q)
    # d/d phi, then times phi for log phi.
    ll_phi = special.digamma(phi) - mu * digamma_p - (1 - mu) * digamma_q + mu * log_y + (1 - mu) * log_1my
    d1_phi = m * dev - phi * m * t1_diff
    d2_phi = (m1 * dev - phi * m1 * t1_diff - 2 * phi * m ** 2 * t1
              - phi ** 2 * m ** 2 * (mu * psi2_p + (1 - mu) * psi2_q))
    out["ll_lphi"][mid] = phi * ll_phi
    out["d1_lphi"][mid] = phi * d1_phi
    out["d2_lphi"][mid] = phi * d2_phi
    return out


class OrderedBetaFamily:
    """The ordered beta observation model for :func:`hlstudy.models.laplace.fit_laplace`: its
    parameters psi are (log phi, then the identified cutpoints k1, k2); the optimiser sees
    (log phi, k1, log(k2 - k1)) so that the cutpoints stay ordered."""

    def __init__(self, y: np.ndarray) -> None:
        self.obs = _Observations.of(np.asarray(y, dtype=float))
        self.has_k1, self.has_k2 = bool(len(self.obs.zero)), bool(len(self.obs.one))
        self.names = ("lphi",) + (("k1",) if self.has_k1 else ()) + (("k2",) if self.has_k2 else ())
        self.n_params = len(self.names)

    def cutpoints(self, psi: np.ndarray) -> tuple[float, float]:
        """(k1, k2) from psi, infinite where not identified."""
        rest = list(psi[1:])
        k1 = float(rest.pop(0)) if self.has_k1 else -np.inf
        k2 = float(rest.pop(0)) if self.has_k2 else np.inf
        return k1, k2

    def terms(self, eta: np.ndarray, psi: np.ndarray, order: int = 2) -> Terms:
        k1, k2 = self.cutpoints(psi)
        t = observation_terms(eta, self.obs, k1, k2, float(psi[0]), order)
        if order < 2:
            return Terms(t["ll"], t["d1"], t["d2"])
        return Terms(t["ll"], t["d1"], t["d2"], t["d3"], *(np.column_stack([t[f"{kind}_{n}"] for n in self.names])
                                                         for kind in ("ll", "d1", "d2")))

    @property
    def _both(self) -> bool:
        return self.has_k1 and self.has_k2

    def to_internal(self, psi: np.ndarray) -> np.ndarray:
        z = np.asarray(psi, dtype=float).copy()
        if self._both:
            z[2] = np.log(max(psi[2] - psi[1], 1e-8))
        return z

    def to_natural(self, z: np.ndarray) -> np.ndarray:
        psi = np.asarray(z, dtype=float).copy()
        if self._both:
            psi[2] = z[1] + np.exp(z[2])
        return psi

    def jacobian(self, z: np.ndarray) -> np.ndarray:
        jac = np.eye(len(z))
        if self._both:
            jac[2, 1], jac[2, 2] = 1.0, np.exp(z[2])
        return jac

    def internal_bounds(self) -> list[tuple[float | None, float | None]]:
        return [(-10.0, 15.0)] + [(None, None)] * (self.n_params - 1)

    def start(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(beta, psi) from the data's moments: the intercept at the middle values' mean logit."""
        y = self.obs.y
        mid = y[self.obs.mid]
        mean = float(np.clip(mid.mean() if len(mid) else 0.5, 0.02, 0.98))
        var = float(mid.var()) if len(mid) > 1 else mean * (1 - mean) / 3
        phi = max(mean * (1 - mean) / max(var, 1e-6) - 1, 0.5)
        beta, _, _, _ = np.linalg.lstsq(x, np.full(len(y), special.logit(mean)), rcond=None)
        cuts = []
        if self.has_k1:
            cuts.append(special.logit(mean) - special.logit(1 - np.clip(len(self.obs.zero) / len(y), 1e-3, 0.5)))
        if self.has_k2:
            cuts.append(special.logit(mean) - special.logit(np.clip(len(self.obs.one) / len(y), 1e-3, 0.5)))
        return beta, np.array([np.log(phi), *cuts])


def expected_value(eta: np.ndarray, k1: float, k2: float) -> np.ndarray:
    """E[y | eta] of the ordered beta model: P(y = 1) + P(0 < y < 1) mu.

    >>> expected_value(np.array([0.0]), -np.inf, np.inf).tolist()
    [0.5]
    """
    upper = special.expit(eta - k2) if np.isfinite(k2) else np.zeros_like(eta)
    lower = special.expit(eta - k1) if np.isfinite(k1) else np.ones_like(eta)
    return upper + (lower - upper) * special.expit(eta)


def expected_value_derivative(eta: np.ndarray, k1: float, k2: float) -> np.ndarray:
    """d E[y | eta] / d eta of the ordered beta model (:func:`expected_value`'s derivative).

    >>> expected_value_derivative(np.array([0.0]), -np.inf, np.inf).tolist()
    [0.25]
    """
    big = special.expit(eta)
    upper = special.expit(eta - k2) if np.isfinite(k2) else np.zeros_like(eta)
    lower = special.expit(eta - k1) if np.isfinite(k1) else np.ones_like(eta)
    return upper * (1 - upper) + (lower * (1 - lower) - upper * (1 - upper)) * big + (lower - upper) * big * (1 - big)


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


@dataclass(frozen=True, repr=False)
class OrderedBetaMixedFit(LaplaceResult, Result):
    """A fitted ordered beta mixed model (:func:`ordbeta`), as glmmTMB's ``ordbeta`` family fits it.

    Attributes
    ----------
    fixed : DataFrame
        Per coefficient (R's names), logit scale: ``estimate``, ``se``, ``z``, ``p`` (Wald, as
        glmmTMB's summary), ``estimable``.
    ame : DataFrame
        Per main-effect coefficient: the average marginal effect on the score scale (points;
        per unit of a numeric term) with ``se``, ``ci_low``, ``ci_high`` (delta method).
    """

    model: ModelFrame
    fit: LaplaceFit
    bounds: tuple[float, float]
    has_k1: bool
    has_k2: bool
    n_at_bounds: tuple[int, int]
    ame: pd.DataFrame
    provenance: Provenance = Provenance()

    @property
    def phi(self) -> float:
        """The beta part's precision (glmmTMB's ``sigma``)."""
        return float(np.exp(self.fit.psi[0]))

    @property
    def cutpoints(self) -> tuple[float, float]:
        """glmmTMB's two cutpoints (psi); -inf / +inf where no score lies at that bound."""
        rest = list(self.fit.psi[1:])
        return (float(rest.pop(0)) if self.has_k1 else -np.inf, float(rest.pop(0)) if self.has_k2 else np.inf)

    def notes(self) -> list[str]:
        lo, hi = self.bounds
        out = standard_notes(self.model, self.fit, self.fixed, "scores")
        if not self.has_k1:
            out.append(f"no score at {lo:g}: the lower cutpoint is not identified and is left out (P = 0)")
        if not self.has_k2:
            out.append(f"no score at {hi:g}: the upper cutpoint is not identified and is left out (P = 0)")
        return out

    def to_dict(self) -> dict:
        """The fit as a JSON-ready dict (a coefficient not estimable has null estimate and SE)."""
        return json_ready({
            "family": "ordbeta", "formula": self.formula, "bounds": list(self.bounds),
            "fixed": {str(k): {"estimate": r.estimate, "se": r.se, "z": r.z, "p": r.p, "estimable": r.estimable}
                      for k, r in self.fixed.iterrows()},
            "varcorr": [{"grp": r.grp, "var1": r.var1, "var2": r.var2, "vcov": r.vcov, "sdcor": r.sdcor}
                        for r in self.varcorr.itertuples()],
            "phi": self.phi, "cutpoints": [k if np.isfinite(k) else None for k in self.cutpoints],
            "loglik": self.loglik, "aic": self.aic, "nobs": self.nobs, "ngroups": self.ngroups,
            "n_at_lower": self.n_at_bounds[0], "n_at_upper": self.n_at_bounds[1],
            "dropped_rows": self.model.dropped_rows, "singular": self.fit.singular,
            "ame": {str(t): {"estimate": r.estimate, "se": r.se, "ci_low": r.ci_low, "ci_high": r.ci_high}
                    for t, r in self.ame.iterrows()},
            "notes": self.notes(), "simulated": self.provenance.simulated,
        })

    def display(self) -> str:
        """The fit as glmmTMB's ``print()`` shows it (the response rescaled to 0-1 by the bounds,
        as the R call has it): formula, fit statistics, random-effect SDs, the precision, the
        cutpoints (as glmmTMB prints them, on the probability scale) and the fixed effects (4
        significant digits).  glmmTMB prints a logLik of -452.0818 here for its -452.081854.

        >>> import pandas as pd, hlstudy as hl
        >>> print(hl.ordbeta("score ~ case + (1 | rater) + (1 | character)", pd.read_csv("tests/R/data_ordbeta.csv")))
        Formula:          score ~ case + (1 | rater) + (1 | character)
              AIC       BIC    logLik  df.resid
         918.1637  953.1341 -452.0819      1085
        Random-effects (co)variances:
        <BLANKLINE>
        Conditional model:
         Groups    Name        Std.Dev.
         rater     (Intercept) 0.7677
         character (Intercept) 0.4452
        <BLANKLINE>
        Number of obs: 1092 / Conditional model: rater, 21; character, 52
        <BLANKLINE>
        Dispersion parameter for ordbeta family (): 4.16
        <BLANKLINE>
        lower cutoff estimate: 0.0982, 0.885
        <BLANKLINE>
        Fixed Effects:
        <BLANKLINE>
        Conditional model:
          (Intercept)  caseUppercase
               1.0304         0.3637
        """
        lines = [f"Formula:          {self.formula}"]
        if self.provenance.simulated:
            lines.insert(0, "SIMULATED DATA: these ratings come from hlstudy's simulator, not from raters")
        cells = r_format(np.round([self.aic, self.bic, self.loglik], 4), 7)
        lines += named_vector(["AIC", "BIC", "logLik", "df.resid"],
                              [c.strip() for c in cells] + [str(self.nobs - self.n_parameters)])
        order = list(dict.fromkeys(r.group_name for r in self.model.formula.random))   # glmmTMB keeps the formula's
        groups = sorted(self.ngroups.items(), key=lambda kv: order.index(kv[0]) if kv[0] in order else len(order))
        lines += ["Random-effects (co)variances:", "", "Conditional model:", *self.varcorr_lines(order=order), "",
                  f"Number of obs: {self.nobs} / Conditional model: " + "; ".join(f"{k}, {v}" for k, v in groups),
                  "",
                  f"Dispersion parameter for ordbeta family (): {self.phi:.3g}", "",
                  "lower cutoff estimate: " + ", ".join(f"{special.expit(k):.3g}" for k in self.fit.psi[1:]), "",
                  "Fixed Effects:", "", "Conditional model:", *self.fixed_vector_lines(self.fixed["estimate"])]
        lines += [f"Note: {n}" for n in self.notes()]
        return "\n".join(lines)

    def summary(self) -> str:
        """The fit as text laid out like glmmTMB's ``summary()``, with the AMEs in points."""
        k1, k2 = self.cutpoints
        lines = [" Family: ordbeta  ( logit )", f"Formula: {self.formula}", "",
                 f"     AIC   logLik\n {self.aic:8.1f} {self.loglik:8.1f}", "", "Random effects:",
                 f" {'Groups':<12} {'Name':<14} {'Variance':>9} {'Std.Dev.':>9} Corr"]
        if self.provenance.simulated:
            lines.insert(0, "SIMULATED DATA: these ratings come from hlstudy's simulator, not from raters")
        for r in self.varcorr.itertuples():
            if pd.isna(r.var2):
                lines.append(f" {r.grp:<12} {r.var1:<14} {r.vcov:>9.4f} {r.sdcor:>9.4f}")
            else:
                lines.append(f" {'':<12} {r.var1 + ' x ' + r.var2:<34} {r.sdcor:>6.2f}")
        lines += [f"Number of obs: {self.nobs}, groups: " + "; ".join(f"{k}, {v}" for k, v in self.ngroups.items()),
                  "", f"Dispersion parameter for ordbeta family (): {self.phi:.3g}", "",
                  f"Cutpoints: {k1:.4f}, {k2:.4f}  (scores at the bounds: {self.n_at_bounds[0]} at the lower, "
                  f"{self.n_at_bounds[1]} at the upper)", "", "Conditional model:",
                  f"{'':<16}{'Estimate':>10} {'Std. Error':>11} {'z value':>8} {'Pr(>|z|)':>9}"]
        for name, r in self.fixed.iterrows():
            lines.append(f"{str(name):<16}" + (f"{r.estimate:>10.4f} {r.se:>11.4f} {r.z:>8.2f} {r.p:>9.3g}"
                                               if r.estimable else f"{'not estimable':>30}"))
        lines += ["", "Average marginal effects on the score scale (points, 95 % CI):"]
        for name, r in self.ame.iterrows():
            lines.append(f"{str(name):<16}{r.estimate:>10.3f}  [{r.ci_low:.3f}, {r.ci_high:.3f}]")
        lines += [f"Note: {n}" for n in self.notes()]
        return "\n".join(lines)


def bounded_response(values: pd.Series, name: str, bounds: tuple[float, float]) -> np.ndarray:
    """The response rescaled to [0, 1], refused with the reason where it does not fit the bounds.

    >>> bounded_response(pd.Series([0.0, 50, 100]), "score", (0, 100)).tolist()
    [0.0, 0.5, 1.0]
    """
    lo, hi = (float(v) for v in bounds)
    if not hi > lo:
        raise ModelError(f"bounds {tuple(bounds)}: the upper bound must exceed the lower")
    if is_factor(values):
        raise ModelError(f"the response {name!r} is not numeric (dtype {values.dtype}); the ordered beta model "
                         "needs scores between the bounds")
    y = values.to_numpy(dtype=float)
    bad = np.flatnonzero(~np.isfinite(y) | (y < lo) | (y > hi))
    if len(bad):
        i = int(bad[0])
        raise ModelError(f"{counted(len(bad), 'value')} of {name!r} {agree(len(bad), 'lies', 'lie')} outside "
                         f"the bounds {lo:g}-{hi:g} (first: row "
                         f"{values.index[i]}, {y[i]:g}); the ordered beta model needs every score within them")
    if (lo, hi) == SCORE_BOUNDS and y.max() <= 1.0 and y.min() >= 0.0:
        raise ModelError(f"every value of {name!r} lies within 0-1 while the bounds are 0-100: these look like "
                         "proportions; pass bounds=(0, 1) (or rescale the scores to 0-100)")
    if np.ptp(y) == 0:
        raise ModelError(f"every value of the response {name!r} is {y[0]:g}: there is no variation to model")
    return (y - lo) / (hi - lo)


def ordbeta(formula: str, data: pd.DataFrame, *, bounds: tuple[float, float] = SCORE_BOUNDS,
            contrasts: dict[str, str] | None = None) -> OrderedBetaMixedFit:
    """Fit an ordered beta mixed model with lme4-style random terms (glmmTMB's ``ordbeta`` family).

    The equivalent R call is ``glmmTMB(y ~ ..., family = ordbeta, data)`` with ``y`` the score
    rescaled to 0-1 by the bounds.

    Parameters
    ----------
    formula : str
        ``score ~ fixed terms + (1 + x | subject) + (1 | item)``: R's formula language;
        random intercepts and (correlated or ``||`` uncorrelated) slopes, crossed or nested.
    data : DataFrame
        One row per score; a row with a missing value in a column the formula uses is left
        out and counted.
    bounds : (float, float)
        The scale's ends (default 0-100), where scores pile up.
    contrasts : dict, optional
        A factor's coding by its name (R's ``contrasts = list(cond = "contr.sum")``), as :func:`hlstudy.lmer`.

    Returns
    -------
    OrderedBetaMixedFit
        ``.fixed``, ``.varcorr``, ``.phi``, ``.cutpoints``, ``.loglik``, ``.nobs``, ``.ame``
        (points), ``.summary()``, ``.to_dict()``, ``.notes()``.

    Examples
    --------
    >>> import hlstudy as hl
    >>> m = hl.ordbeta("score ~ case + (1 | rater_key) + (1 | char_id)", hl.load_ratings())
    >>> m.fixed.index.tolist(), m.cutpoints
    (['(Intercept)', 'caseUppercase'], (-inf, inf))
    """
    f = parse_formula(formula)
    if f.offsets:
        raise ModelError(f"{', '.join(f.offsets)}: hl.ordbeta fits no offset yet (hl.lmer does); add the variable "
                         "as a fixed effect, or fit the model in R")
    model = model_frame(f, data, gaussian=False, contrasts=contrasts)
    y = bounded_response(model.frame[f.response], f.response, bounds)
    x = model.x.to_numpy(dtype=float)
    family = OrderedBetaFamily(y)
    beta0, psi0 = family.start(x)
    blocks = [g.block for g in model.factors]
    fit = fit_laplace(x, blocks, model.n_theta, family, psi0, beta0)
    width = float(bounds[1]) - float(bounds[0])
    ame = _formula_ames(model, fit, family, width)
    return OrderedBetaMixedFit(model, fit, (float(bounds[0]), float(bounds[1])), family.has_k1, family.has_k2,
                               (len(family.obs.zero), len(family.obs.one)), ame, provenance_of(data))


def _formula_ames(model: ModelFrame, fit: LaplaceFit, family: OrderedBetaFamily, width: float) -> pd.DataFrame:
    """AMEs in points of each main-effect term's coefficients at the fitted random effects."""
    offset = random_part(model, fit.modes)
    p, nt = len(fit.beta), len(fit.theta)
    index = np.r_[np.arange(p), p + nt + 1 + np.arange(len(fit.psi) - 1)]
    params, cov = np.concatenate([fit.beta, fit.psi[1:]]), fit.cov[np.ix_(index, index)]

    def cutpoints(values: np.ndarray) -> tuple[float, float]:
        rest = list(values[p:])
        return (rest.pop(0) if family.has_k1 else -np.inf), (rest.pop(0) if family.has_k2 else np.inf)

    def expected(values: np.ndarray, design: np.ndarray) -> np.ndarray:
        return width * expected_value(design @ values[:p] + offset, *cutpoints(values))

    def derivative(values: np.ndarray, design: np.ndarray) -> np.ndarray:
        return width * expected_value_derivative(design @ values[:p] + offset, *cutpoints(values))

    if np.any(~np.isfinite(cov)):
        cov = np.where(np.isfinite(cov), cov, np.nan)
    return average_effects(counterfactual_designs(model), params, cov, expected, derivative)
