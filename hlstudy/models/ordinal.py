"""Cumulative link mixed model for Likert answers, as ``ordinal::clmm`` fits it (Christensen).

    logit P(answer <= j | rater r) = alpha_j - x beta - u_r,   u_r ~ N(0, s^2),   j = 1 .. J-1

One random intercept per rater: the Hessian in the random effects is diagonal, so the inner
Newton solve for the modes runs for all raters at once.  The rater integral is approximated
by Laplace (``nagq=1``, clmm's default) or by adaptive Gauss-Hermite quadrature with
``nagq`` nodes around each mode (clmm's ``nAGQ > 1``).  The outer optimisation runs over
(alpha_1, log gaps of the thresholds, beta, log s) by L-BFGS with central-difference
gradients; standard errors come from the Hessian in (alpha, beta, log s), as clmm reports
them.  ``tests/R/likert.R`` checks it against ordinal 2022.11.16.

Reference: Christensen, R. H. B. (2019). Cumulative link models for ordinal regression with
the R package ordinal.  https://cran.r-project.org/package=ordinal
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import linalg, optimize, special, stats

from hlstudy.models.design import ModelError, design_matrix
from hlstudy.models.inference import central_hessian
from hlstudy.models.ordbeta import LOG_SD_FLOOR
from hlstudy.provenance import Provenance, provenance_of
from hlstudy.results import Result


def _interval_terms(upper: np.ndarray, lower: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """log(F(upper) - F(lower)) and its first two derivatives in a shift of both arguments
    (d/du with upper = alpha_y - eta - u, so d upper / du = -1)."""
    big_u, big_l = special.expit(upper), special.expit(lower)
    f_u, f_l = big_u * (1 - big_u), big_l * (1 - big_l)
    # F(a) - F(b) = F(a) (1 - F(b)) (1 - exp(b - a)), stable in both tails
    with np.errstate(divide="ignore", invalid="ignore"):
        log_p = (special.log_expit(upper) + special.log_expit(-lower) + np.log(-np.expm1(lower - upper)))
    prob = np.exp(log_p)
    ratio = (f_u - f_l) / prob
    d1 = -ratio
    d2 = (f_u * (1 - 2 * big_u) - f_l * (1 - 2 * big_l)) / prob - ratio ** 2
    return log_p, d1, d2


@dataclass(frozen=True)
class CumulativeLinkFit:
    """The engine's result; :class:`hlstudy.models.LikertModel` presents it.

    ``theta`` is (alpha_1 .. alpha_{J-1}, beta, log s); ``cov`` its covariance."""

    levels: tuple
    names: tuple[str, ...]
    theta: np.ndarray
    cov: np.ndarray
    loglik: float
    modes: np.ndarray
    n: int
    n_raters: int
    nagq: int
    converged: bool

    @property
    def thresholds(self) -> np.ndarray:
        return self.theta[:len(self.levels) - 1]

    @property
    def beta(self) -> np.ndarray:
        j = len(self.levels) - 1
        return self.theta[j:j + len(self.names)]

    @property
    def sd(self) -> float:
        return float(np.exp(self.theta[-1]))


class _Problem:
    def __init__(self, codes: np.ndarray, x: np.ndarray, raters: np.ndarray, n_levels: int, nagq: int) -> None:
        self.codes, self.x, self.raters = codes, x, raters
        self.n_levels, self.nagq = n_levels, nagq
        self.n_raters = int(raters.max()) + 1
        self.modes = np.zeros(self.n_raters)
        self.nodes, self.weights = np.polynomial.hermite.hermgauss(nagq) if nagq > 1 else (None, None)

    def split(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        j = self.n_levels - 1
        return theta[:j], theta[j:j + self.x.shape[1]], float(theta[-1])

    def _bounds(self, alpha: np.ndarray, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        cuts = np.concatenate([[-np.inf], alpha, [np.inf]])
        return cuts[self.codes + 1] - eta, cuts[self.codes] - eta

    def loglik(self, theta: np.ndarray, tol: float = 1e-12, max_iter: int = 100) -> float:
        """The Laplace (or adaptive Gauss-Hermite) log-likelihood at theta."""
        alpha, beta, log_sd = self.split(theta)
        if np.any(np.diff(alpha) <= 0):
            return -np.inf
        prec = np.exp(-2 * log_sd)
        upper, lower = self._bounds(alpha, self.x @ beta)
        r, n_r = self.raters, self.n_raters

        def per_rater(u: np.ndarray):
            log_p, d1, d2 = _interval_terms(upper - u[r], lower - u[r])
            value = np.bincount(r, weights=log_p, minlength=n_r) - 0.5 * prec * u ** 2
            grad = np.bincount(r, weights=d1, minlength=n_r) - prec * u
            hess = -np.bincount(r, weights=d2, minlength=n_r) + prec
            return value, grad, hess

        u = self.modes.copy()
        value, grad, hess = per_rater(u)
        for _ in range(max_iter):
            step = grad / hess
            if np.max(np.abs(step)) < tol:
                break
            t = np.ones(n_r)
            while True:  # step halving, rater by rater
                new_value, new_grad, new_hess = per_rater(u + t * step)
                worse = new_value < value - 1e-12 * np.abs(value)
                if not worse.any() or t.min() < 1e-8:
                    break
                t = np.where(worse, t / 2, t)
            u, value, grad, hess = u + t * step, new_value, new_grad, new_hess
        self.modes = u
        # value holds sum log p - u^2 s^-2 / 2; the normal density's constant and the curvature:
        if self.nagq <= 1:
            return float(np.sum(value - log_sd - 0.5 * np.log(hess)))
        scale = np.sqrt(2.0 / hess)
        points = u[:, None] + scale[:, None] * self.nodes[None, :]
        logs = np.empty_like(points)
        for k in range(self.nagq):
            log_p, _, _ = _interval_terms(upper - points[r, k], lower - points[r, k])
            logs[:, k] = np.bincount(r, weights=log_p, minlength=n_r) - 0.5 * prec * points[:, k] ** 2
        total = special.logsumexp(logs + np.log(self.weights) + self.nodes ** 2, axis=1)
        return float(np.sum(total + np.log(scale) - log_sd - 0.5 * np.log(2 * np.pi)))


def fit_cumulative_link(codes: np.ndarray, x: np.ndarray, raters: np.ndarray, levels: list, names: list[str],
                        nagq: int = 1) -> CumulativeLinkFit:
    """Fit the cumulative logit model with a random rater intercept.

    ``codes`` are 0..J-1 (the answer's rank among ``levels``), ``x`` the design without an
    intercept (the thresholds take its place), ``raters`` integer codes.

    >>> rng = np.random.default_rng(0)
    >>> raters = np.repeat(np.arange(30), 4)
    >>> latent = rng.normal(0, 1, 30)[raters] + rng.logistic(size=120)
    >>> codes = np.digitize(latent, [-2, -0.5, 0.5, 2])
    >>> fit = fit_cumulative_link(codes, np.zeros((120, 0)), raters, [1, 2, 3, 4, 5], [])
    >>> fit.thresholds.round(1).tolist()
    [-1.9, -0.7, 0.3, 1.7]
    """
    from threadpoolctl import threadpool_limits

    codes = np.asarray(codes, dtype=int)
    j = len(levels) - 1
    if j < 1:
        raise ModelError("an ordinal model needs answers in at least two categories")
    problem = _Problem(codes, np.asarray(x, dtype=float), np.asarray(raters), len(levels), nagq)
    p = problem.x.shape[1]
    shares = np.bincount(codes, minlength=len(levels)).cumsum()[:-1] / len(codes)
    alpha0 = special.logit(np.clip(shares, 0.01, 0.99))
    alpha0 = np.maximum.accumulate(alpha0 + 1e-3 * np.arange(j))
    start = np.concatenate([[alpha0[0]], np.log(np.maximum(np.diff(alpha0), 0.1)), np.zeros(p), [np.log(0.5)]])

    def natural(z: np.ndarray) -> np.ndarray:
        return np.concatenate([z[0] + np.concatenate([[0.0], np.cumsum(np.exp(z[1:j]))]), z[j:]])

    def objective(z: np.ndarray) -> float:
        return -problem.loglik(natural(z))

    def gradient(z: np.ndarray) -> np.ndarray:
        steps = 1e-6 * np.maximum(1.0, np.abs(z))
        out = np.empty_like(z)
        for i, h in enumerate(steps):
            e = np.zeros_like(z)
            e[i] = h
            out[i] = (objective(z + e) - objective(z - e)) / (2 * h)
        return out

    bounds = [(None, None)] * (j + p) + [(LOG_SD_FLOOR, 5.0)]
    with threadpool_limits(1):
        result = optimize.minimize(objective, start, jac=gradient, method="L-BFGS-B", bounds=bounds,
                                   options={"maxiter": 1000, "ftol": 1e-15, "gtol": 1e-8})
        theta = natural(result.x)
        loglik = problem.loglik(theta)
        modes = problem.modes.copy()
        free = np.arange(len(theta)) if theta[-1] > LOG_SD_FLOOR + 1e-6 else np.arange(len(theta) - 1)

        def embedded(v: np.ndarray) -> float:
            full = theta.copy()
            full[free] = v
            return -problem.loglik(full)

        hess = central_hessian(embedded, theta[free], 1e-4 * np.maximum(1.0, np.abs(theta[free])))
    cov = np.full((len(theta), len(theta)), np.nan)
    try:
        cov[np.ix_(free, free)] = linalg.inv(hess)
    except linalg.LinAlgError:
        pass
    return CumulativeLinkFit(tuple(levels), tuple(names), theta, cov, float(loglik), modes, len(codes),
                             problem.n_raters, nagq, bool(result.success))


def answer_probabilities(fit: CumulativeLinkFit, eta: np.ndarray, nodes: int = 40) -> np.ndarray:
    """P(answer = level) for each linear predictor, averaged over the rater distribution
    (Gauss-Hermite): what a new rater's answers look like, one row per eta.

    >>> fit = CumulativeLinkFit((1, 2, 3), (), np.array([-1.0, 1.0, np.log(1e-6)]), np.eye(3), 0.0,
    ...                         np.zeros(1), 1, 1, 1, True)
    >>> answer_probabilities(fit, np.array([0.0])).round(3).tolist()
    [[0.269, 0.462, 0.269]]
    """
    z, w = np.polynomial.hermite.hermgauss(nodes)
    u = np.sqrt(2.0) * fit.sd * z
    cuts = np.concatenate([[-np.inf], fit.thresholds, [np.inf]])
    cdf = special.expit(cuts[None, None, :] - eta[:, None, None] - u[None, :, None])
    probs = np.diff(cdf, axis=2)
    return np.einsum("k,nkj->nj", w / np.sqrt(np.pi), probs)


@dataclass(frozen=True)
class LikertModel(Result):
    """A cumulative link mixed model of Likert answers, ``answer ~ item + (1 | rater)``.

    Attributes
    ----------
    thresholds : DataFrame
        ``estimate``, ``se``, ``z``, ``p`` per threshold (``1|2``, ``2|3``, ...), logit scale.
    items : DataFrame
        Per item other than the reference (R's names, ``item<name>``): ``estimate`` (log
        odds of a higher answer than the reference item), ``se``, ``z``, ``p``, ``ci_low``,
        ``ci_high``.
    """

    fit: CumulativeLinkFit
    thresholds: pd.DataFrame
    items: pd.DataFrame
    item_column: str
    item_levels: tuple[str, ...]
    notes: tuple[str, ...] = ()
    provenance: Provenance = Provenance()

    @property
    def reference(self) -> str:
        """The reference item (the first of the codebook's order)."""
        return self.item_levels[0]

    @property
    def sd_rater(self) -> float:
        """The SD of the raters' random intercepts (logit scale)."""
        return self.fit.sd

    @property
    def loglik(self) -> float:
        """The Laplace (or adaptive Gauss-Hermite) log-likelihood, as clmm's ``logLik``."""
        return self.fit.loglik

    def predicted_shares(self) -> pd.DataFrame:
        """The model's share of each answer per item for a new rater (rows: items in order,
        columns: the answer levels), to set beside the observed shares."""
        eta = np.concatenate([[0.0], self.fit.beta])
        probs = answer_probabilities(self.fit, eta)
        return pd.DataFrame(probs, index=pd.Index(list(self.item_levels), name=self.item_column),
                            columns=list(self.fit.levels))

    def to_dict(self) -> dict:
        """The fit as plain numbers (the ``hlstudy likert --json`` document)."""
        def rows(frame: pd.DataFrame) -> dict:
            return {str(k): {"estimate": float(r.estimate), "se": float(r.se), "p": float(r.p)}
                    for k, r in frame.iterrows()}

        return {"model": f"answer ~ {self.item_column} + (1 | rater), logit link",
                "approximation": "Laplace" if self.fit.nagq <= 1 else f"adaptive Gauss-Hermite, {self.fit.nagq} nodes",
                "reference": self.reference, "n": self.fit.n, "n_raters": self.fit.n_raters,
                "thresholds": rows(self.thresholds), "items": rows(self.items), "sd_rater": self.sd_rater,
                "loglik": self.loglik, "notes": list(self.notes), "simulated": self.provenance.simulated}

    def summary(self) -> str:
        """The fit as text laid out like ``summary(clmm(...))``."""
        approx = "Laplace" if self.fit.nagq <= 1 else f"Adaptive Gauss-Hermite quadrature ({self.fit.nagq} nodes)"
        lines = ["Cumulative Link Mixed Model fitted with the " + approx, "",
                 f"formula: answer ~ {self.item_column} + (1 | rater)", "",
                 " link  threshold nobs logLik", f" logit flexible  {self.fit.n:<4} {self.loglik:.2f}", "",
                 "Random effects:", " Groups Name        Variance Std.Dev.",
                 f" rater  (Intercept) {self.sd_rater ** 2:.4f}   {self.sd_rater:.4f}",
                 f"Number of groups:  rater {self.fit.n_raters}", "", "Coefficients:",
                 f"{'':<22}{'Estimate':>9} {'Std. Error':>10} {'z value':>8} {'Pr(>|z|)':>9}"]
        for name, r in self.items.iterrows():
            lines.append(f"{str(name):<22}{r.estimate:>9.4f} {r.se:>10.4f} {r.z:>8.3f} {r.p:>9.3g}")
        lines += ["", "Threshold coefficients:", f"{'':<6}{'Estimate':>9} {'Std. Error':>10} {'z value':>8}"]
        for name, r in self.thresholds.iterrows():
            lines.append(f"{str(name):<6}{r.estimate:>9.4f} {r.se:>10.4f} {r.z:>8.3f}")
        lines += [f"Note: {n}" for n in self.notes]
        return "\n".join(lines)


def _level_text(value: object) -> str:
    number = float(value)
    return f"{number:g}"


def likert_model(data: pd.DataFrame, *, answer: str = "answer", item: str = "item", rater: str = "rater",
                 items: list[str] | None = None, nagq: int = 1) -> LikertModel:
    """Fit ``answer ~ item + (1 | rater)``, a cumulative logit mixed model (``ordinal::clmm``).

    Parameters
    ----------
    data : DataFrame
        One row per answer (a questionnaire frame: ``hl.load_questionnaires()``).
    answer, item, rater : str
        The columns of the answer (ordered numbers, e.g. 1-5), the item, the rater.
    items : list of str, optional
        The items in order; the first is the reference (default: the order in which the
        items first appear, the codebook's order for a loaded questionnaire).
    nagq : int
        1: the Laplace approximation (clmm's default); more: adaptive Gauss-Hermite
        quadrature with that many nodes per rater.

    Returns
    -------
    LikertModel
        ``.thresholds``, ``.items``, ``.sd_rater``, ``.loglik``, ``.predicted_shares()``,
        ``.summary()``, ``.to_dict()``.  Rows without an answer are left out, and a note says
        how many.

    Examples
    --------
    >>> import hlstudy as hl
    >>> q = hl.load_questionnaires()
    >>> m = hl.likert_model(q[q["table"] == "influencing_factors"])
    >>> m.reference, m.items.index.tolist()
    ('q_position', ['itemq_sequence', 'itemq_force', 'itemq_speed'])
    >>> round(float(m.items.loc["itemq_speed", "estimate"]), 2)
    -2.21
    """
    for column in (answer, item, rater):
        if column not in data.columns:
            raise ModelError(f"no column {column!r} in the data (columns: {list(data.columns)})")
    values = pd.to_numeric(data[answer], errors="coerce")
    bad = data[answer].notna() & values.isna()
    if bad.any():
        i = int(np.flatnonzero(bad.to_numpy())[0])
        raise ModelError(f"answer {data[answer].iloc[i]!r} (row {i + 1}, column {answer!r}) is not a number")
    notes = []
    keep = values.notna().to_numpy()
    if not keep.all():
        notes.append(f"{int((~keep).sum())} row(s) without an answer are left out")
    frame = data.loc[keep].assign(**{answer: values[keep]})
    order = list(items) if items is not None else list(dict.fromkeys(frame[item].astype(str)))
    unknown = sorted(set(frame[item].astype(str)) - set(order))
    if unknown:
        raise ModelError(f"item(s) {unknown} are not in the given order {order}")
    order = [i for i in order if i in set(frame[item].astype(str))]
    if len(order) < 2:
        raise ModelError(f"{len(order)} item: the model compares at least two items")
    frame = frame.assign(**{item: pd.Categorical(frame[item].astype(str), categories=order, ordered=True)})
    levels = sorted(frame[answer].unique().tolist())
    if len(levels) < 2:
        raise ModelError(f"every answer is {levels[0]:g}: there is no variation to model")
    if frame[rater].astype(str).nunique() < 2:
        raise ModelError("1 rater: the rater variance needs at least 2 raters")
    design = design_matrix(frame, [item]).iloc[:, 1:]
    codes = np.searchsorted(levels, frame[answer].to_numpy())
    fit = fit_cumulative_link(codes, design.to_numpy(), pd.factorize(frame[rater].astype(str))[0],
                              [_level_text(v) for v in levels], list(design.columns), nagq=nagq)
    se = np.sqrt(np.diag(fit.cov))
    j = len(levels) - 1

    def table(estimates: np.ndarray, errors: np.ndarray, names: list[str]) -> pd.DataFrame:
        z = estimates / errors
        return pd.DataFrame({"estimate": estimates, "se": errors, "z": z, "p": 2 * stats.norm.sf(np.abs(z)),
                             "ci_low": estimates - 1.959964 * errors, "ci_high": estimates + 1.959964 * errors},
                            index=pd.Index(names, name="term"))

    names = [f"{fit.levels[i]}|{fit.levels[i + 1]}" for i in range(j)]
    return LikertModel(fit, table(fit.thresholds, se[:j], names).drop(columns=["ci_low", "ci_high"]),
                       table(fit.beta, se[j:j + len(fit.names)], list(fit.names)), item, tuple(order),
                       tuple(notes), provenance_of(data))
