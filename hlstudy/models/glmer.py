"""Generalised linear mixed models as lme4's ``glmer`` fits them: :func:`glmer`, binomial (logit,
probit, cloglog) and Poisson (log) responses with lme4-style random terms.

    eta = X beta + offset + Z b,   b ~ N(0, Sigma),   mu = g^-1(eta)
    binomial: n y ~ Binomial(n, mu)   (y the proportion of n trials; 0/1 answers: n = 1)
    poisson:  y ~ Poisson(mu)

The random effects are integrated out by the Laplace approximation of
:mod:`hlstudy.models.laplace` (or, for one scalar random term, adaptive Gauss-Hermite
quadrature, lme4's ``nAGQ``) at the exact conditional modes.  As lme4 does, the approximation's
log-determinant takes the expected (Fisher) weights (dmu/deta)^2 / V(mu) - the observed ones
for the canonical logit and log links, not for probit and cloglog - and the log-likelihood is
the family's full one (the binomial coefficients included), so ``logLik``, AIC and BIC are
lme4's.  The fixed effects' standard errors come from the Hessian of that likelihood in
(beta, theta), as lme4's ``vcov`` (``use.hessian = TRUE``) does.

``tests/R/glmer.R`` checks it against lme4 1.1 on lme4's cbpp, grouseticks and VerbAgg and two
seeded data sets.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pandas as pd
from scipy import special

from hlstudy.display import SIGNIF_CODES, named_vector, r_format, table_text
from hlstudy.models.design import ModelError, is_factor
from hlstudy.models.formula import parse_formula
from hlstudy.models.frame import ModelFrame, linear_predictor, model_frame
from hlstudy.models.glmm import LaplaceResult, standard_notes
from hlstudy.models.laplace import LaplaceFit, LaplaceProblem, Terms, fit_laplace
from hlstudy.models.transforms import learn, with_calls
from hlstudy.provenance import Provenance, provenance_of
from hlstudy.results import Result, json_ready

#: Each family's links, its default first (R's ``binomial()``, ``poisson()``).
LINKS = {"binomial": ("logit", "probit", "cloglog"), "poisson": ("log",)}
#: lme4's ``isSingular`` tolerance on theta.
SINGULAR_TOL = 1e-4
#: Binomial trials whose successes n y are further than this from a whole number (R's warning).
WHOLE_TOL = 1e-6
_CBIND = re.compile(r"^\s*cbind\s*\((?P<args>.*)\)\s*$")


def _log_ndtr_ratio(eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """phi(eta) / Phi(eta) and phi(eta) / (1 - Phi(eta)), without underflow in the tails."""
    log_phi = -0.5 * eta ** 2 - 0.5 * np.log(2 * np.pi)
    return np.exp(log_phi - special.log_ndtr(eta)), np.exp(log_phi - special.log_ndtr(-eta))


def link_parts(link: str, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A binomial link's pieces at ``eta``: mu, r1 = mu'/mu, r0 = mu'/(1 - mu), s2 = mu''/mu',
    s3 = mu'''/mu' (mu' = dmu/deta), each computed where it does not underflow.

    >>> [round(float(v[0]), 4) for v in link_parts("logit", np.array([0.0]))]
    [0.5, 0.5, 0.5, 0.0, -0.5]
    """
    if link == "logit":
        mu = special.expit(eta)
        return mu, special.expit(-eta), mu, 1 - 2 * mu, 1 - 6 * mu + 6 * mu ** 2
    if link == "probit":
        r1, r0 = _log_ndtr_ratio(eta)
        return special.ndtr(eta), r1, r0, -eta, eta ** 2 - 1
    if link == "cloglog":
        e = np.exp(np.minimum(eta, 700.0))
        mu = -np.expm1(-e)
        with np.errstate(divide="ignore", invalid="ignore"):
            r1 = np.where(eta < -30, 1.0 - e / 2, np.exp(eta - e) / mu)   # e / (1 - exp(-e)) -> 1 as e -> 0
        return mu, r1, e, 1 - e, (1 - e) ** 2 - e
    raise ModelError(f"link {link!r}: the binomial family takes {', '.join(LINKS['binomial'])}")


def inverse_link(link: str, eta: np.ndarray) -> np.ndarray:
    """mu = g^-1(eta) (the response scale: a probability, or a Poisson mean).

    >>> inverse_link("log", np.array([0.0])).tolist(), inverse_link("probit", np.array([0.0])).tolist()
    ([1.0], [0.5])
    """
    return np.exp(eta) if link == "log" else link_parts(link, eta)[0]


def inverse_link_derivative(link: str, eta: np.ndarray) -> np.ndarray:
    """dmu/deta (the delta method's slope on the response scale).

    >>> [inverse_link_derivative(link, np.array([0.0])).tolist() for link in ("logit", "log")]
    [[0.25], [1.0]]
    """
    if link == "log":
        return np.exp(eta)
    mu, r1, *_ = link_parts(link, eta)
    return r1 * mu


@dataclass(frozen=True)
class BinomialFamily:
    """n y ~ Binomial(n, mu), mu = g^-1(eta + offset); the Laplace engine's observation model."""

    y: np.ndarray          # proportions
    trials: np.ndarray     # n per row (the prior weights)
    link: str
    offset: np.ndarray
    n_params: int = 0

    @cached_property
    def log_choose(self) -> np.ndarray:
        """log C(n, n y): the binomial coefficients lme4's log-likelihood includes."""
        k = np.round(self.trials * self.y)
        return special.gammaln(self.trials + 1) - special.gammaln(k + 1) - special.gammaln(self.trials - k + 1)

    def terms(self, eta: np.ndarray, psi: np.ndarray, order: int = 2) -> Terms:
        eta = eta + self.offset
        y, n = self.y, self.trials
        if self.link == "logit":
            log_mu, log_1m = -np.logaddexp(0.0, -eta), -np.logaddexp(0.0, eta)
        elif self.link == "probit":
            log_mu, log_1m = special.log_ndtr(eta), special.log_ndtr(-eta)
        else:
            e = np.exp(np.minimum(eta, 700.0))
            log_mu, log_1m = np.log(-np.expm1(-e)), -e
        ll = n * (np.where(y > 0, y * log_mu, 0.0) + np.where(y < 1, (1 - y) * log_1m, 0.0)) + self.log_choose
        if order == 0:
            return Terms(ll, None, None)  # type: ignore[arg-type]
        mu, r1, r0, s2, s3 = link_parts(self.link, eta)
        a, b = y * r1 - (1 - y) * r0, y * r1 ** 2 + (1 - y) * r0 ** 2
        d1 = n * a
        d2 = n * (s2 * a - b)
        w = n * r1 * r0    # the Fisher weight (dmu/deta)^2 / (mu (1 - mu))
        if self.link == "logit":   # canonical: observed = expected, d3 = -dw
            return Terms(ll, d1, d2, -w * (1 - 2 * mu) if order > 1 else None)
        dw = w * (2 * s2 - (r1 - r0))
        d3 = n * (2 * (y * r1 ** 3 - (1 - y) * r0 ** 3) - 3 * s2 * b + s3 * a) if order > 1 else None
        return Terms(ll, d1, d2, d3, w=w, dw=dw)

    def mean(self, eta: np.ndarray) -> np.ndarray:
        return inverse_link(self.link, eta)

    def variance(self, mu: np.ndarray) -> np.ndarray:
        return mu * (1 - mu) / self.trials

    def to_internal(self, psi: np.ndarray) -> np.ndarray:
        return psi

    def to_natural(self, z: np.ndarray) -> np.ndarray:
        return z

    def jacobian(self, z: np.ndarray) -> np.ndarray:
        return np.eye(0)

    def internal_bounds(self) -> list[tuple[float | None, float | None]]:
        return []

    def glm_working(self, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """IRLS's working response and weights at ``eta`` (the offset excluded), for the start."""
        mu, r1, r0, _, _ = link_parts(self.link, eta + self.offset)
        w = self.trials * r1 * r0
        mu_eta = r1 * mu
        return eta + (self.y - mu) / np.maximum(mu_eta, 1e-12), w

    def start_eta(self) -> np.ndarray:
        """R's ``binomial()$initialize``: mu = (n y + 1/2) / (n + 1)."""
        mu = (self.trials * self.y + 0.5) / (self.trials + 1)
        if self.link == "logit":
            return special.logit(mu) - self.offset
        if self.link == "probit":
            return special.ndtri(mu) - self.offset
        return np.log(-np.log1p(-mu)) - self.offset


@dataclass(frozen=True)
class PoissonFamily:
    """y ~ Poisson(mu), mu = exp(eta + offset), each row weighted by its prior weight."""

    y: np.ndarray
    weights: np.ndarray
    offset: np.ndarray
    link: str = "log"
    n_params: int = 0

    def terms(self, eta: np.ndarray, psi: np.ndarray, order: int = 2) -> Terms:
        eta = eta + self.offset
        mu = np.exp(np.minimum(eta, 700.0))
        ll = self.weights * (self.y * eta - mu - special.gammaln(self.y + 1))
        if order == 0:
            return Terms(ll, None, None)  # type: ignore[arg-type]
        wmu = self.weights * mu
        return Terms(ll, self.weights * (self.y - mu), -wmu, -wmu if order > 1 else None)

    def mean(self, eta: np.ndarray) -> np.ndarray:
        return np.exp(eta)

    def variance(self, mu: np.ndarray) -> np.ndarray:
        return mu / self.weights

    to_internal = BinomialFamily.to_internal
    to_natural = BinomialFamily.to_natural
    jacobian = BinomialFamily.jacobian
    internal_bounds = BinomialFamily.internal_bounds

    def glm_working(self, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        mu = np.exp(eta + self.offset)
        return eta + (self.y - mu) / mu, self.weights * mu

    def start_eta(self) -> np.ndarray:
        """R's ``poisson()$initialize``: mu = y + 0.1."""
        return np.log(self.y + 0.1) - self.offset


def glm_start(x: np.ndarray, family: BinomialFamily | PoissonFamily, iterations: int = 25) -> np.ndarray:
    """The fixed effects of the GLM without random effects (IRLS, as ``glm.fit``): the start of
    the mixed fit (lme4's first stage starts there too)."""
    eta = family.start_eta()
    beta = np.zeros(x.shape[1])
    for _ in range(iterations):
        z, w = family.glm_working(eta)
        w = np.where(np.isfinite(w), np.maximum(w, 1e-10), 1e-10)
        sw = np.sqrt(w)
        new, *_ = np.linalg.lstsq(x * sw[:, None], z * sw, rcond=None)
        if np.max(np.abs(new - beta)) < 1e-10:
            beta = new
            break
        beta = new
        eta = x @ beta
    return beta


def binomial_response(values: pd.Series, name: str, weights: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Proportions and trials of a binomial response as R's ``binomial()`` reads it: 0/1 numbers,
    booleans, a factor or text of two values (the first level a failure), or proportions with
    ``weights`` the numbers of trials.

    >>> binomial_response(pd.Series(["no", "yes", "yes"]), "a", None)[0].tolist()
    [0.0, 1.0, 1.0]
    >>> binomial_response(pd.Series([0.25, 1.0]), "p", np.array([4.0, 2.0]))[1].tolist()
    [4.0, 2.0]
    """
    if values.dtype == bool:
        y = values.to_numpy(dtype=float)
    elif is_factor(values):
        levels = (list(values.cat.categories) if isinstance(values.dtype, pd.CategoricalDtype)
                  else sorted(values.astype(str).unique()))
        if len(levels) != 2:
            raise ModelError(f"the response {name!r} has {len(levels)} values ({', '.join(map(str, levels[:5]))}): a "
                             "binomial response is 0/1, two values (the first a failure), cbind(successes, failures) "
                             "or proportions with weights=")
        y = (values.astype(str) == str(levels[1])).to_numpy(dtype=float)
    else:
        y = values.to_numpy(dtype=float)
    trials = np.ones(len(y)) if weights is None else np.asarray(weights, dtype=float)
    if np.any((y < 0) | (y > 1)):
        first = int(np.flatnonzero((y < 0) | (y > 1))[0])
        raise ModelError(f"the response {name!r} has {y[first]:g} (row {first + 1}): a binomial response lies within "
                         "0-1 (0/1 answers or proportions; counts go in cbind(successes, failures))")
    if weights is None and np.any((y > 0) & (y < 1)):
        raise ModelError(f"the response {name!r} holds proportions: give the number of trials of each row as "
                         "weights= (or write cbind(successes, failures))")
    if np.any(~np.isfinite(trials) | (trials < 0)):
        raise ModelError("weights must be finite, non-negative numbers of trials")
    successes = y * trials
    if np.any(np.abs(successes - np.round(successes)) > WHOLE_TOL):
        raise ModelError(f"{name!r} times weights is not a whole number of successes in every row (R: 'non-integer "
                         "#successes in a binomial glm!')")
    return y, trials


def _split_arguments(text: str) -> list[str]:
    depth, start, parts = 0, 0, []
    for i, ch in enumerate(text):
        depth += ch == "("
        depth -= ch == ")"
        if ch == "," and depth == 0:
            parts.append(text[start:i].strip())
            start = i + 1
    parts.append(text[start:].strip())
    return parts


def _column(expression: str, data: pd.DataFrame) -> np.ndarray:
    """A column, or an expression of columns (``size - incidence``) as R evaluates it."""
    if expression in data.columns:
        return pd.to_numeric(data[expression], errors="coerce").to_numpy(dtype=float)
    call = f"I({expression})"
    return with_calls(data, {call: learn(call, data)})[call].to_numpy(dtype=float)


def readable_formula(formula: str) -> str:
    """The formula as the formula reader takes it: a ``cbind(successes, failures)`` response as one
    back-quoted name (its columns are counts); any other formula unchanged.

    >>> readable_formula("cbind(k, n - k) ~ x + (1 | g)")
    '`cbind(k, n - k)` ~ x + (1 | g)'
    """
    left, sep, right = formula.partition("~")
    return f"`{left.strip()}` ~{right}" if sep and _CBIND.match(left) else formula


def _cbind_response(formula: str, data: pd.DataFrame) -> tuple[str, pd.DataFrame, np.ndarray | None]:
    """``cbind(successes, failures) ~ ...`` as a proportion column (named by the call, back-quoted
    in the formula the engine reads) and the trials as weights; other formulas unchanged."""
    left, sep, right = formula.partition("~")
    match = _CBIND.match(left)
    if not sep or not match:
        return formula, data, None
    args = _split_arguments(match.group("args"))
    if len(args) != 2:
        raise ModelError(f"{left.strip()}: cbind() takes two columns, the successes and the failures")
    successes, failures = (_column(a, data) for a in args)
    trials = successes + failures
    if np.any((successes < 0) | (failures < 0)):
        raise ModelError(f"{left.strip()}: successes and failures must not be negative")
    name = left.strip()
    with np.errstate(invalid="ignore", divide="ignore"):
        proportion = np.where(trials > 0, successes / trials, 0.0)
    proportion = np.where(np.isfinite(successes) & np.isfinite(failures), proportion, np.nan)
    return readable_formula(formula), data.assign(**{name: proportion}), trials


class GeneralizedLinearMixedFit(LaplaceResult, Result):
    """A fitted generalised linear mixed model (:func:`glmer`), as lme4's ``glmerMod``.

    Attributes
    ----------
    fixed : DataFrame
        Per coefficient (R's names), on the link scale: ``estimate``, ``se``, ``z``, ``p`` (Wald,
        as ``summary(glmer)``), ``ci_low``, ``ci_high`` (Wald 95 %), ``estimable``.
    varcorr : DataFrame
        R's ``as.data.frame(VarCorr(m))`` (no residual row: the family has no residual scale).
    ranef : DataFrame
        The conditional modes and their conditional SDs (``grpvar``, ``term``, ``grp``, ``condval``,
        ``condsd``: lme4's ``as.data.frame(ranef(m, condVar = TRUE))``).
    """

    def __init__(self, model: ModelFrame, fit: LaplaceFit, family: BinomialFamily | PoissonFamily,
                 family_name: str, formula_text: str, provenance: Provenance | None = None) -> None:
        self.model, self.fit, self.family, self.family_name = model, fit, family, family_name
        self.formula_text, self.provenance = formula_text, provenance or Provenance()

    @property
    def formula(self) -> str:
        """The formula as given (a ``cbind`` response as written)."""
        return self.formula_text

    @property
    def link(self) -> str:
        return self.family.link

    @property
    def nagq(self) -> int:
        """1: the Laplace approximation; more: adaptive Gauss-Hermite nodes."""
        return self.fit.nagq

    @property
    def n_parameters(self) -> int:
        return len(self.fit.beta) + len(self.fit.theta)

    @property
    def deviance(self) -> float:
        """-2 logLik (what ``summary(glmer)`` prints as deviance)."""
        return -2.0 * self.loglik

    @property
    def df_resid(self) -> int:
        return self.nobs - self.n_parameters

    @property
    def converged(self) -> bool:
        """Whether the optimiser ended at a stationary point (its Newton steps on the exact gradient
        shrank below 1e-12; lme4's ``checkConv`` asks its finite-difference gradient for 2e-3).  A
        singular fit is judged by :attr:`singular`, as lme4 does."""
        return bool(self.fit.converged)

    @property
    def singular(self) -> bool:
        """lme4's ``isSingular``: a diagonal entry of theta below 1e-4."""
        return bool(self.fit.singular or np.any(np.abs(self._theta_diagonal()) < SINGULAR_TOL))

    @cached_property
    def ranef(self) -> pd.DataFrame:
        """The conditional modes and their conditional SDs, one row per grouping factor, term column
        and level (``grpvar``, ``term``, ``grp``, ``condval``, ``condsd``: lme4's
        ``as.data.frame(ranef(m, condVar = TRUE))``, the SDs from the approximation's Fisher-weighted
        H at the modes, as lme4's)."""
        frame = LaplaceResult.ranef.fget(self)
        frame["condsd"] = np.concatenate([sd[:, j] for sd, g in zip(self._conditional_sds(), self.model.factors,
                                                                    strict=True) for j in range(len(g.columns))])
        return frame

    def _conditional_sds(self) -> list[np.ndarray]:
        """Per grouping factor (levels x q): sqrt(diag(Lambda H^-1 Lambda')) at the optimum."""
        blocks = [g.block for g in self.model.factors]
        problem = LaplaceProblem(self.model.x.to_numpy(dtype=float), blocks, self.family, self.model.n_theta)
        _, _, terms, h, parts, _ = problem.modes(self.fit.beta, self.fit.theta, self.fit.psi)
        first_inverse, _, rest_inverse = problem.det_factor(terms, h, parts).inverse_parts()
        out = []
        for i, block in enumerate(blocks):
            lam = block.factor(self.fit.theta)
            if i == problem.first:
                cov = first_inverse
            else:
                at = problem.starts[i] - problem.kq + block.q * np.arange(block.levels)[:, None] + np.arange(block.q)
                cov = rest_inverse[at[:, :, None], at[:, None, :]]
            out.append(np.sqrt(np.einsum("ij,ljk,ik->li", lam, cov, lam)))
        return out

    def _theta_diagonal(self) -> np.ndarray:
        out = []
        for g in self.model.factors:
            template = g.block.template
            out += [self.fit.theta[template[i, i]] for i in range(template.shape[0]) if template[i, i] >= 0]
        return np.array(out)

    def linear_predictor(self, newdata: pd.DataFrame | None = None, re_form: str | None = None) -> np.ndarray:
        """eta of ``newdata`` (default: the rows fitted), offsets included."""
        return linear_predictor(self.model, self.fit.beta, self.fit.modes, newdata, re_form)

    def predict(self, newdata: pd.DataFrame | None = None, type: str = "link",  # noqa: A002 - R's name
                re_form: str | None = None) -> np.ndarray:
        """Predictions (lme4's ``predict``): ``type="link"`` the linear predictor, ``"response"``
        the probability or mean; ``re_form`` as :meth:`hlstudy.models.lmer.LinearMixedFit.predict`
        (``"NA"``: the population level; a level not seen in the fit gets no random effect)."""
        if type not in ("link", "response"):
            raise ModelError(f"type {type!r}: predict takes 'link' or 'response'")
        eta = self.linear_predictor(newdata, re_form)
        return eta if type == "link" else inverse_link(self.link, eta)

    @property
    def fitted(self) -> np.ndarray:
        """The fitted probabilities or means of the rows fitted (lme4's ``fitted``)."""
        return self.predict(type="response")

    def pearson_residuals(self) -> np.ndarray:
        """(y - mu) / sqrt(V(mu)) of the rows fitted (``residuals(m, "pearson")``)."""
        mu = self.fitted
        with np.errstate(invalid="ignore", divide="ignore"):   # mu at 0 or 1 (separation): NaN, as R gives
            return (self.family.y - mu) / np.sqrt(self.family.variance(mu))

    def simulate(self, rng: np.random.Generator) -> np.ndarray:
        """One response drawn from the fitted model (lme4's ``simulate``): new random effects from
        their fitted covariances, then the family; a binomial row gives its proportion of trials."""
        eta = self.model.x.to_numpy(dtype=float) @ self.fit.beta + self.family.offset
        for g in self.model.factors:
            b = rng.standard_normal((g.block.levels, g.block.q)) @ g.block.factor(self.fit.theta).T
            eta = eta + (g.block.z * b[g.block.codes]).sum(axis=1)
        mu = inverse_link(self.link, eta)
        if self.family_name == "poisson":
            return rng.poisson(mu).astype(float)
        trials = self.family.trials
        return np.where(trials > 0, rng.binomial(trials.astype(int), mu) / np.maximum(trials, 1), 0.0)

    # --- reporting -------------------------------------------------------------------------
    def notes(self) -> list[str]:
        return standard_notes(self.model, self.fit, self.fixed, "answers" if self.family_name == "binomial"
                              else "counts")

    def _method(self) -> str:
        return ("Laplace Approximation" if self.nagq <= 1
                else f"Adaptive Gauss-Hermite Quadrature, nAGQ = {self.nagq}")

    def to_dict(self) -> dict:
        """The fit as a JSON-ready dict (a coefficient not estimable has null estimate and SE)."""
        return json_ready({
            "family": self.family_name, "link": self.link, "formula": self.formula, "nagq": self.nagq,
            "fixed": {str(k): {"estimate": r.estimate, "se": r.se, "z": r.z, "p": r.p, "estimable": r.estimable}
                      for k, r in self.fixed.iterrows()},
            "varcorr": [{"grp": r.grp, "var1": r.var1, "var2": r.var2, "vcov": r.vcov, "sdcor": r.sdcor}
                        for r in self.varcorr.itertuples()],
            "loglik": self.loglik, "aic": self.aic, "bic": self.bic, "deviance": self.deviance,
            "df_resid": self.df_resid, "nobs": self.nobs, "ngroups": self.ngroups,
            "dropped_rows": self.model.dropped_rows, "singular": self.singular,
            "notes": self.notes(), "simulated": self.provenance.simulated,
        })

    def _statistics(self) -> tuple[list[str], list[str]]:
        cells = r_format(np.round([self.aic, self.bic, self.loglik, self.deviance], 4), 7)
        return ["AIC", "BIC", "logLik", "deviance", "df.resid"], [c.strip() for c in cells] + [str(self.df_resid)]

    def display(self) -> str:
        """The fit as lme4's ``print(m)`` shows it: method, family, formula, fit statistics, the
        random-effect SDs, the counts and the fixed effects."""
        lines = [f"Generalized linear mixed model fit by maximum likelihood ({self._method()}) [glmerMod]",
                 f" Family: {self.family_name}  ( {self.link} )", f"Formula: {self.formula}"]
        if self.provenance.simulated:
            lines.insert(0, "SIMULATED DATA: these answers come from hlstudy's simulator, not from raters")
        names, values = self._statistics()
        lines += named_vector(names, values)
        lines += ["Random effects:", *self.varcorr_lines(), self.obs_line(), "Fixed Effects:",
                  *self.fixed_vector_lines(self.fixed["estimate"])]
        lines += [f"note: {n}" for n in self.notes()]
        return "\n".join(lines)

    def summary(self) -> str:
        """The fit as text, laid out like lme4's ``summary(glmer)``."""
        lines = [f"Generalized linear mixed model fit by maximum likelihood ({self._method()}) [glmerMod]",
                 f" Family: {self.family_name}  ( {self.link} )", f"Formula: {self.formula}", ""]
        if self.provenance.simulated:
            lines.insert(0, "SIMULATED DATA: these answers come from hlstudy's simulator, not from raters")
        names = ["AIC", "BIC", "logLik", "deviance", "df.resid"]
        values = [f"{v:.1f}" for v in (self.aic, self.bic, self.loglik, self.deviance)] + [str(self.df_resid)]
        widths = [max(len(a), len(b)) + 1 for a, b in zip(names, values, strict=True)]
        lines += ["".join(f"{a:>{w}}" for a, w in zip(names, widths, strict=True)),
                  "".join(f"{b:>{w}}" for b, w in zip(values, widths, strict=True)), ""]
        quantiles = np.nanquantile(self.pearson_residuals(), [0, 0.25, 0.5, 0.75, 1])
        lines += ["Scaled residuals:", "     Min       1Q   Median       3Q      Max",
                  " ".join(f"{v:>8.4f}" for v in quantiles), "", "Random effects:",
                  *self.varcorr_lines(("Variance", "Std.Dev.")), self.obs_line(), "", "Fixed effects:"]
        fixed = self.fixed
        table = pd.DataFrame({"Estimate": fixed["estimate"], "Std. Error": fixed["se"], "z value": fixed["z"],
                              "Pr(>|z|)": fixed["p"]}, index=[str(i) for i in fixed.index])
        lines += table_text(table, 4, p_column="Pr(>|z|)", tests=["z value"], legend=False)
        lines += ["---", SIGNIF_CODES]
        lines += [f"note: {n}" for n in self.notes()]
        return "\n".join(lines)


def glmer(formula: str, data: pd.DataFrame, *, family: str = "binomial", link: str | None = None, nagq: int = 1,
          weights: str | np.ndarray | pd.Series | None = None, contrasts: dict[str, str] | None = None
          ) -> GeneralizedLinearMixedFit:
    """Fit a generalised linear mixed model written in lme4's formula language (R: ``lme4::glmer``).

    Parameters
    ----------
    formula : str
        ``answer ~ fixed terms + (1 | rater) + (1 | stimulus)``: R's formula language, random
        intercepts and slopes, crossed or nested; a binomial response may be
        ``cbind(successes, failures)``; ``offset(log(exposure))`` adds a known term.
    data : DataFrame
        One row per observation; a row with a missing value in a column the formula uses is
        left out and counted.
    family : {"binomial", "poisson"}
        The response's distribution.
    link : str, optional
        binomial: ``"logit"`` (default), ``"probit"``, ``"cloglog"``; poisson: ``"log"``.
    nagq : int
        1: the Laplace approximation (lme4's default); more: adaptive Gauss-Hermite quadrature
        with that many nodes (one scalar random term only, as lme4).
    weights : column name or array, optional
        Prior weights: for a binomial response of proportions, the numbers of trials (lme4's
        ``weights``).
    contrasts : dict, optional
        A factor's coding by its name (R's ``contrasts = list(cond = "contr.sum")``).

    Returns
    -------
    GeneralizedLinearMixedFit
        ``.fixed`` (estimate, se, z, p), ``.varcorr``, ``.ranef``, ``.loglik``, ``.aic``, ``.bic``,
        ``.deviance``, ``.predict(type="link"|"response", re_form=...)``, ``.simulate(rng)``,
        ``.summary()``.

    Examples
    --------
    >>> import pandas as pd, hlstudy as hl
    >>> cbpp = pd.read_csv("tests/R/lme4_data/cbpp.csv", dtype={"period": str, "herd": str})
    >>> m = hl.glmer("cbind(incidence, size - incidence) ~ period + (1 | herd)", cbpp)
    >>> m.fixed["estimate"].round(4).tolist(), round(m.loglik, 4)
    ([-1.3985, -0.9923, -1.1287, -1.5803], -92.0263)
    """
    family = str(family).lower()
    if family not in LINKS:
        raise ModelError(f"family {family!r}: hl.glmer fits {', '.join(LINKS)} (a Gaussian response: hl.lmer)")
    link = LINKS[family][0] if link is None else str(link).lower()
    if link not in LINKS[family]:
        raise ModelError(f"link {link!r}: the {family} family takes {', '.join(LINKS[family])}")
    if not isinstance(data, pd.DataFrame):
        raise ModelError("hl.glmer(formula, data): the formula first, then the data frame")
    engine_formula, frame, trials = _cbind_response(formula, data)
    if trials is not None and weights is not None:
        raise ModelError("cbind(successes, failures) gives the trials already: leave out weights=")
    if trials is not None and family != "binomial":
        raise ModelError("cbind(successes, failures) is a binomial response: use family='binomial'")
    prior = None
    if weights is not None:
        prior = (pd.to_numeric(frame[weights], errors="coerce").to_numpy(dtype=float) if isinstance(weights, str)
                 else np.asarray(weights, dtype=float))
        if len(prior) != len(frame):
            raise ModelError(f"weights has {len(prior)} values for {len(frame)} rows")
    elif trials is not None:
        prior = trials
    name = "(weights)"
    if prior is not None:
        frame = frame.assign(**{name: prior})
    f = parse_formula(engine_formula)
    model = model_frame(f, frame, gaussian=False, contrasts=contrasts)
    kept = model.frame
    if prior is not None:   # rows the formula's columns dropped are dropped from the weights too
        kept_weights = frame.loc[kept.index, name].to_numpy(dtype=float)
        if np.any(~np.isfinite(kept_weights)):
            raise ModelError("weights has missing values in rows the model uses")
    else:
        kept_weights = None
    offset = np.zeros(len(kept)) if model.offset is None else np.asarray(model.offset, dtype=float)
    response = kept[f.response]
    if family == "binomial":
        y, n = binomial_response(response, f.response, kept_weights)
        fam: BinomialFamily | PoissonFamily = BinomialFamily(y, n, link, offset)
    else:
        if is_factor(response):
            raise ModelError(f"the response {f.response!r} is not numeric: a Poisson response is counts")
        y = response.to_numpy(dtype=float)
        if np.any(y < 0) or np.any(np.abs(y - np.round(y)) > WHOLE_TOL):
            raise ModelError(f"the response {f.response!r} has values that are not counts (whole numbers >= 0)")
        fam = PoissonFamily(y, np.ones(len(y)) if kept_weights is None else kept_weights, offset)
    x = model.x.to_numpy(dtype=float)
    beta0 = glm_start(x, fam)
    blocks = [g.block for g in model.factors]
    fit = fit_laplace(x, blocks, model.n_theta, fam, np.zeros(0), beta0, nagq=int(nagq))
    return GeneralizedLinearMixedFit(model, fit, fam, family, formula.strip(), provenance_of(data))

