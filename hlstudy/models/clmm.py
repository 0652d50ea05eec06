"""Cumulative link mixed models in lme4's formula language, as ``ordinal::clmm`` fits them.

``hl.clmm("rating ~ temp + contact + (1 | judge)", wine)`` fits what
``ordinal::clmm(rating ~ temp + contact + (1 | judge), data = wine)`` fits:

    link P(Y <= j | b) = alpha_j - (x beta + z b),   b ~ N(0, Sigma),   j = 1 .. J-1

* the response: an ordered categorical (its categories in order, unused ones dropped), or
  numbers / booleans (their values present, in order); text without an order is refused,
  since the alphabet is rarely the scale's order;
* the fixed part without an intercept (the thresholds take its place), coded as R codes it
  (treatment contrasts, R's column names), so the coefficients read as clmm prints them and
  a positive one means higher answers;
* thresholds ``flexible`` (``1|2``, ``2|3``, ...), ``equidistant`` (``threshold.1``,
  ``spacing``) or ``symmetric`` (``central``/``central.1``, ``central.2``, ``spacing.k``), with
  ordinal's Jacobian from thresholds to their parameters;
* random terms as lme4 reads them, crossed or nested (``(1 | a) + (1 | a:b)``), intercepts or
  slopes; the Laplace approximation (``nagq=1``, clmm's default) or, for one scalar random
  term, adaptive Gauss-Hermite quadrature (``nagq > 1``), both by
  :mod:`hlstudy.models.laplace`; Wald z tests from the Hessian over all parameters.

``tests/R/clmm.R`` checks it against ordinal 2022.11 on ordinal's own data sets.

Reference: Christensen, R. H. B. (2019). Cumulative link models for ordinal regression with
the R package ordinal.  https://cran.r-project.org/package=ordinal
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pandas as pd
from scipy import special

from hlstudy.models.design import INTERCEPT, ModelError, is_factor
from hlstudy.models.formula import parse_formula
from hlstudy.models.frame import ModelFrame, fixed_design, model_frame
from hlstudy.models.glmm import (
    LaplaceResult,
    random_intercept_variance,
    standard_errors,
    standard_notes,
    wald_table,
)
from hlstudy.models.laplace import LaplaceFit, Terms, fit_laplace
from hlstudy.models.limits import check
from hlstudy.provenance import Provenance, provenance_of
from hlstudy.results import Result, json_ready

LINKS = ("logit", "probit")
THRESHOLDS = ("flexible", "equidistant", "symmetric")
#: More distinct numbers than this in a numeric response: it is a measurement, not an ordinal answer.
MAX_NUMERIC_LEVELS = 30


def threshold_structure(n_levels: int, threshold: str) -> tuple[np.ndarray, list[str], list[tuple]]:
    """ordinal's ``makeThresholds``: the (J-1) x K matrix from the K threshold parameters to
    the thresholds, their names, and how each parameter stays in order (``("free",)``,
    ``("positive",)`` or ``("after", k)``: above parameter k).

    >>> jac, names, _ = threshold_structure(4, "symmetric")
    >>> jac.tolist(), names
    ([[1.0, -1.0], [1.0, 0.0], [1.0, 1.0]], ['central', 'spacing.1'])
    """
    j = n_levels - 1
    if threshold not in THRESHOLDS:
        raise ModelError(f"threshold {threshold!r}: one of {', '.join(THRESHOLDS)}")
    if threshold != "flexible" and j < 2:
        raise ModelError(f"{threshold} thresholds need a response with at least 3 levels ({n_levels} here)")
    if threshold == "flexible":
        return np.eye(j), [], [("free",)] + [("after", k) for k in range(j - 1)]
    if threshold == "equidistant":
        return np.column_stack([np.ones(j), np.arange(j)]), ["threshold.1", "spacing"], [("free",), ("positive",)]
    if j % 2:
        k = (j + 1) // 2
        jac = np.zeros((j, k))
        jac[:, 0] = 1.0
        for s in range(1, k):
            jac[k - 1 - s, s], jac[k - 1 + s, s] = -1.0, 1.0
        names = ["central"] + [f"spacing.{s}" for s in range(1, k)]
        order = [("free",), ("positive",)] + [("after", s) for s in range(1, k - 1)]
        return jac, names, order
    half = j // 2
    k = half + 1
    jac = np.zeros((j, k))
    jac[:half, 0], jac[half:, 1] = 1.0, 1.0
    for s in range(1, half):
        jac[half - 1 - s, 1 + s], jac[half + s, 1 + s] = -1.0, 1.0
    names = ["central.1", "central.2"] + [f"spacing.{s}" for s in range(1, half)]
    order = [("free",), ("after", 0)] + ([("positive",)] + [("after", s) for s in range(2, k - 1)] if half > 1 else [])
    return jac, names, order


def _cdf(link: str, x: np.ndarray) -> np.ndarray:
    """The link's distribution function F at x."""
    return special.expit(x) if link == "logit" else special.ndtr(x)


def _density_terms(link: str, x: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """f, f' and (order 2) f'' of the link's distribution at x, zero at +-inf."""
    finite = np.isfinite(x)
    xs = np.where(finite, x, 0.0)
    if link == "logit":
        big = special.expit(xs)
        f = np.where(finite, big * (1 - big), 0.0)
        return f, f * (1 - 2 * big), f * (1 - 6 * big + 6 * big ** 2) if order > 1 else None
    f = np.where(finite, np.exp(-0.5 * xs ** 2) / np.sqrt(2 * np.pi), 0.0)
    return f, -xs * f, (xs ** 2 - 1) * f if order > 1 else None


class CumulativeLinkFamily:
    """The cumulative link observation model for :func:`hlstudy.models.laplace.fit_laplace`:
    its parameters are the threshold parameters (``threshold_structure``)."""

    def __init__(self, codes: np.ndarray, n_levels: int, link: str, threshold: str) -> None:
        if link not in LINKS:
            raise ModelError(f"link {link!r}: one of {', '.join(LINKS)}")
        self.codes, self.n_levels, self.link = np.asarray(codes, dtype=np.int64), n_levels, link
        self.jac, names, self.order = threshold_structure(n_levels, threshold)
        self.n_params = self.jac.shape[1]
        self.rows = np.arange(len(self.codes))
        self.has_upper = self.codes < n_levels - 1
        self.has_lower = self.codes > 0

    def thresholds(self, tau: np.ndarray) -> np.ndarray:
        """alpha_1 .. alpha_{J-1} from the threshold parameters."""
        return self.jac @ tau

    def terms(self, eta: np.ndarray, tau: np.ndarray, order: int = 2) -> Terms:
        alpha = self.thresholds(tau)
        cuts = np.concatenate([[-np.inf], alpha, [np.inf]])
        u, lo = cuts[self.codes + 1] - eta, cuts[self.codes] - eta
        # both in the upper tail: the difference of the survival functions keeps the digits
        upper_tail = (u + lo) > 0
        prob = np.where(upper_tail, _cdf(self.link, -lo) - _cdf(self.link, -u),
                        _cdf(self.link, u) - _cdf(self.link, lo))
        with np.errstate(divide="ignore"):
            ll = np.log(prob)
        if order == 0:
            return Terms(ll, np.zeros_like(ll), np.zeros_like(ll))
        f_u, f1_u, f2_u = _density_terms(self.link, u, order)
        f_l, f1_l, f2_l = _density_terms(self.link, lo, order)
        p1 = -(f_u - f_l) / prob
        p2 = (f1_u - f1_l) / prob
        d1, d2 = p1, p2 - p1 ** 2
        if order == 1:
            return Terms(ll, d1, d2)
        p3 = -(f2_u - f2_l) / prob
        d3 = p3 - 3 * p1 * p2 + 2 * p1 ** 3
        n, k = len(eta), len(alpha)
        ll_a, d1_a, d2_a = (np.zeros((n, k)) for _ in range(3))
        up, low = self.has_upper, self.has_lower
        # the upper threshold alpha_y: dP = f(u), dP1 = -f'(u), dP2 = f''(u) (all over P)
        g, g1, g2 = f_u / prob, -f1_u / prob, f2_u / prob
        dd1 = g1 - d1 * g
        dd2 = g2 - p2 * g - 2 * d1 * dd1
        ll_a[self.rows[up], self.codes[up]] = g[up]
        d1_a[self.rows[up], self.codes[up]] = dd1[up]
        d2_a[self.rows[up], self.codes[up]] = dd2[up]
        # the lower threshold alpha_{y-1}: dP = -f(l), dP1 = f'(l), dP2 = -f''(l)
        g, g1, g2 = -f_l / prob, f1_l / prob, -f2_l / prob
        dd1 = g1 - d1 * g
        dd2 = g2 - p2 * g - 2 * d1 * dd1
        ll_a[self.rows[low], self.codes[low] - 1] = g[low]
        d1_a[self.rows[low], self.codes[low] - 1] = dd1[low]
        d2_a[self.rows[low], self.codes[low] - 1] = dd2[low]
        return Terms(ll, d1, d2, d3, ll_a @ self.jac, d1_a @ self.jac, d2_a @ self.jac)

    def to_natural(self, z: np.ndarray) -> np.ndarray:
        tau = np.empty(len(z))
        for i, rule in enumerate(self.order):
            tau[i] = z[i] if rule[0] == "free" else np.exp(z[i]) + (tau[rule[1]] if rule[0] == "after" else 0.0)
        return tau

    def to_internal(self, tau: np.ndarray) -> np.ndarray:
        z = np.empty(len(tau))
        for i, rule in enumerate(self.order):
            gap = tau[i] - (tau[rule[1]] if rule[0] == "after" else 0.0)
            z[i] = tau[i] if rule[0] == "free" else np.log(max(gap, 1e-6))
        return z

    def jacobian(self, z: np.ndarray) -> np.ndarray:
        jac = np.zeros((len(z), len(z)))
        for i, rule in enumerate(self.order):
            if rule[0] == "free":
                jac[i, i] = 1.0
            else:
                jac[i, i] = np.exp(z[i])
                if rule[0] == "after":
                    jac[i] += jac[rule[1]] * (np.arange(len(z)) != i)
        return jac

    def internal_bounds(self) -> list[tuple[float | None, float | None]]:
        return [(None, None) if rule[0] == "free" else (-30.0, 10.0) for rule in self.order]

    def start(self) -> np.ndarray:
        """Threshold parameters from the answers' cumulative shares (no covariates)."""
        shares = np.bincount(self.codes, minlength=self.n_levels).cumsum()[:-1] / len(self.codes)
        quantile = special.logit if self.link == "logit" else special.ndtri
        alpha = quantile(np.clip(shares, 0.01, 0.99))
        alpha = np.maximum.accumulate(alpha + 1e-3 * np.arange(len(alpha)))
        tau, *_ = np.linalg.lstsq(self.jac, alpha, rcond=None)
        z = self.to_internal(tau)
        return self.to_natural(np.where(np.isfinite(z), z, 0.0))


def _ordinal_response(values: pd.Series, name: str) -> tuple[np.ndarray, tuple[str, ...], list[str]]:
    """Each row's category code (0..J-1), the categories present as text, and what was dropped."""
    if isinstance(values.dtype, pd.CategoricalDtype):
        if not values.cat.ordered:
            raise ModelError(f"the response {name!r} is categorical without an order: make it ordered "
                             f"(pd.Categorical(values, categories=[lowest, ..., highest], ordered=True))")
        present = [c for c in values.cat.categories if (values == c).any()]
        unused = [str(c) for c in values.cat.categories if c not in present]
        codes = pd.Categorical(values, categories=present, ordered=True).codes
        return np.asarray(codes, dtype=np.int64), tuple(str(c) for c in present), unused
    if pd.api.types.is_bool_dtype(values):
        levels = sorted(values.unique().tolist())
        return np.searchsorted(levels, values.to_numpy()), tuple("TRUE" if v else "FALSE" for v in levels), []
    if is_factor(values):
        raise ModelError(f"the response {name!r} is text: its order is not known (the alphabet is rarely a scale's "
                         "order); give numbers, or an ordered pd.Categorical with the categories from lowest to "
                         "highest")
    numbers = values.to_numpy(dtype=float)
    levels = np.unique(numbers)
    if len(levels) > MAX_NUMERIC_LEVELS:
        raise ModelError(f"the response {name!r} has {len(levels)} distinct numbers: that is a measurement, not "
                         f"ordered categories (at most {MAX_NUMERIC_LEVELS}); model it with hl.lmer or hl.ordbeta")
    return np.searchsorted(levels, numbers), tuple(f"{v:g}" for v in levels), []


@dataclass(frozen=True, repr=False)
class CumulativeLinkMixedFit(LaplaceResult, Result):
    """A fitted cumulative link mixed model (:func:`clmm`).

    Attributes
    ----------
    coefficients : DataFrame
        clmm's coefficient table: the threshold parameters, then the fixed effects, with
        ``estimate``, ``se``, ``z``, ``p`` and ``estimable``.
    """

    model: ModelFrame
    fit: LaplaceFit
    levels: tuple[str, ...]
    link: str
    threshold: str
    threshold_names: tuple[str, ...]
    jac: np.ndarray
    unused_levels: tuple[str, ...] = ()
    provenance: Provenance = Provenance()

    @property
    def fixed_names(self) -> list[str]:
        return [c for c in self.model.x.columns if c != INTERCEPT]

    @property
    def beta(self) -> np.ndarray:
        """The fixed effects (clmm's ``beta``)."""
        return self.fit.beta

    @property
    def alpha(self) -> np.ndarray:
        """The thresholds alpha_1 .. alpha_{J-1} (for flexible thresholds, the parameters)."""
        return self.jac @ self.fit.psi

    @cached_property
    def coefficients(self) -> pd.DataFrame:
        p, nt = len(self.fit.beta), len(self.fit.theta)
        se = standard_errors(self.fit.cov)
        names = list(self.threshold_names) + self.fixed_names
        estimates = np.concatenate([self.fit.psi, self.fit.beta])
        errors = np.concatenate([se[p + nt:], se[:p]])
        return wald_table(names, estimates, errors)

    @property
    def thresholds(self) -> pd.DataFrame:
        """The threshold parameters' rows of :attr:`coefficients`."""
        return self.coefficients.iloc[:len(self.threshold_names)]

    @property
    def fixed(self) -> pd.DataFrame:
        """The fixed effects' rows of :attr:`coefficients` (log cumulative odds of a higher answer)."""
        return self.coefficients.iloc[len(self.threshold_names):]

    def predict(self, newdata: pd.DataFrame | None = None, type: str = "prob",  # noqa: A002 - R's name
                random: str = "zero") -> pd.DataFrame | pd.Series:
        """Predicted answer probabilities (``type="prob"``: one column per category) or the most
        probable category (``type="class"``) for ``newdata`` (default: the rows fitted).

        ``random="zero"``: at random effects 0 (a typical rater, clmm's convention for new
        data); ``"average"``: averaged over the random-intercept distribution (what a new,
        unknown rater answers; Gauss-Hermite over the summed intercept variance).
        """
        if type not in ("prob", "class"):
            raise ModelError(f"type {type!r}: 'prob' or 'class'")
        if random not in ("zero", "average"):
            raise ModelError(f"random {random!r}: 'zero' or 'average'")
        data = self.model.frame if newdata is None else newdata
        x = fixed_design(self.model, data)
        eta = x[:, [c != INTERCEPT for c in self.model.x.columns]] @ self.fit.beta
        sd = np.sqrt(random_intercept_variance(self.model, self.fit.theta)) if random == "average" else 0.0
        probs = category_probabilities(self.alpha, eta, self.link, sd)
        frame = pd.DataFrame(probs, index=data.index, columns=list(self.levels))
        return frame if type == "prob" else frame.idxmax(axis=1)

    def notes(self) -> list[str]:
        out = standard_notes(self.model, self.fit, self.coefficients, "answers")
        if self.unused_levels:
            out.append(f"response categories without an answer were dropped: {', '.join(self.unused_levels)}")
        return out

    def to_dict(self) -> dict:
        """The fit as a JSON-ready dict (estimates of a term not estimable are null)."""
        coefficients = {str(k): {"estimate": r.estimate, "se": r.se, "z": r.z, "p": r.p, "estimable": r.estimable}
                        for k, r in self.coefficients.iterrows()}
        return json_ready({
            "formula": self.formula, "link": self.link, "threshold": self.threshold,
            "approximation": "Laplace" if self.fit.nagq <= 1 else f"adaptive Gauss-Hermite, {self.fit.nagq} nodes",
            "levels": list(self.levels), "coefficients": coefficients,
            "varcorr": [{"grp": r.grp, "var1": r.var1, "var2": r.var2, "vcov": r.vcov, "sdcor": r.sdcor}
                        for r in self.varcorr.itertuples()],
            "loglik": self.loglik, "aic": self.aic, "nobs": self.nobs, "ngroups": self.ngroups,
            "dropped_rows": self.model.dropped_rows, "singular": self.fit.singular,
            "notes": self.notes(), "simulated": self.provenance.simulated,
        })

    def display(self) -> str:
        """The fit as ordinal's ``print(clmm(...))`` shows it: the approximation, formula, fit
        statistics, random effects, coefficients and thresholds (4 significant digits).

        >>> import pandas as pd, hlstudy as hl
        >>> wine = pd.read_csv("tests/R/ordinal_data/wine.csv")
        >>> print(hl.clmm("rating ~ temp + contact + (1 | judge)", wine))
        Cumulative Link Mixed Model fitted with the Laplace approximation
        <BLANKLINE>
        formula: rating ~ temp + contact + (1 | judge)
        <BLANKLINE>
         link  threshold nobs logLik AIC
         logit flexible  72   -81.57 177.13
        <BLANKLINE>
        Random effects:
         Groups Name        Variance Std.Dev.
         judge  (Intercept) 1.279    1.131
        Number of groups:  judge 9
        <BLANKLINE>
        Coefficients:
          tempwarm contactyes
             3.063      1.835
        <BLANKLINE>
        Thresholds:
           1|2    2|3    3|4    4|5
        -1.624  1.513  4.229  6.089
        """
        approx = ("the Laplace approximation" if self.fit.nagq <= 1
                  else f"the adaptive Gauss-Hermite quadrature approximation with {self.fit.nagq} quadrature points")
        lines = [f"Cumulative Link Mixed Model fitted with {approx}", "", f"formula: {self.formula}", ""]
        if self.provenance.simulated:
            lines.insert(0, "SIMULATED DATA: these answers come from hlstudy's simulator, not from raters")
        stats = [["link", self.link], ["threshold", self.threshold], ["nobs", str(self.nobs)],
                 ["logLik", f"{self.loglik:.2f}"], ["AIC", f"{self.aic:.2f}"]]
        widths = [max(len(a), len(b)) for a, b in stats]
        lines += [" " + " ".join(a.ljust(w) for (a, _), w in zip(stats, widths, strict=True)).rstrip(),
                  " " + " ".join(b.ljust(w) for (_, b), w in zip(stats, widths, strict=True)).rstrip(), ""]
        lines += ["Random effects:", *self.varcorr_lines(("Variance", "Std.Dev.")),
                  "Number of groups:  " + " ".join(f"{k} {v}" for k, v in self.ngroups.items()), "",
                  "Coefficients:", *self.fixed_vector_lines(self.fixed["estimate"], gap=1), "",
                  "Thresholds:", *self.fixed_vector_lines(self.thresholds["estimate"], gap=1)]
        lines += [f"Note: {n}" for n in self.notes()]
        return "\n".join(lines)

    def summary(self) -> str:
        """The fit as text, laid out like ``summary(clmm(...))``."""
        approx = ("the Laplace approximation" if self.fit.nagq <= 1
                  else f"the adaptive Gauss-Hermite quadrature approximation with {self.fit.nagq} quadrature points")
        lines = [f"Cumulative Link Mixed Model fitted with {approx}", "", f"formula: {self.formula}"]
        if self.provenance.simulated:
            lines.insert(0, "SIMULATED DATA: these answers come from hlstudy's simulator, not from raters")
        lines += ["", " link  threshold   nobs logLik  AIC",
                  f" {self.link:<5} {self.threshold:<11} {self.nobs:<4} {self.loglik:.2f} {self.aic:.2f}", "",
                  "Random effects:", f" {'Groups':<10} {'Name':<14} {'Variance':>9} {'Std.Dev.':>9} Corr"]
        for r in self.varcorr.itertuples():
            if pd.isna(r.var2):
                lines.append(f" {r.grp:<10} {r.var1:<14} {r.vcov:>9.4f} {r.sdcor:>9.4f}")
        lines.append("Number of groups:  " + ", ".join(f"{k} {v}" for k, v in self.ngroups.items()))

        def rows(frame: pd.DataFrame, with_p: bool) -> list[str]:
            head = f"{'':<16}{'Estimate':>10} {'Std. Error':>11} {'z value':>8}"
            out = [head + (f" {'Pr(>|z|)':>9}" if with_p else "")]
            for name, r in frame.iterrows():
                if not r.estimable:
                    out.append(f"{str(name):<16}{'not estimable':>31}")
                    continue
                out.append(f"{str(name):<16}{r.estimate:>10.4f} {r.se:>11.4f} {r.z:>8.3f}"
                           + (f" {r.p:>9.3g}" if with_p else ""))
            return out

        lines += ["", "Coefficients:"] + rows(self.fixed, True)
        lines += ["", "Threshold coefficients:"] + rows(self.thresholds, False)
        lines += [f"Note: {n}" for n in self.notes()]
        return "\n".join(lines)


def category_probabilities(alpha: np.ndarray, eta: np.ndarray, link: str = "logit", sd: float = 0.0,
                           nodes: int = 40) -> np.ndarray:
    """P(answer = category) per row of eta, at random effect 0 (``sd=0``) or averaged over
    a N(0, sd^2) random intercept by Gauss-Hermite.

    >>> category_probabilities(np.array([-1.0, 1.0]), np.array([0.0])).round(3).tolist()
    [[0.269, 0.462, 0.269]]
    """
    cuts = np.concatenate([[-np.inf], np.asarray(alpha, dtype=float), [np.inf]])
    z, w = (np.array([0.0]), np.array([np.sqrt(np.pi)])) if sd == 0 else np.polynomial.hermite.hermgauss(nodes)
    shift = np.sqrt(2.0) * sd * z
    cdf = _cdf(link, cuts[None, None, :] - np.asarray(eta, dtype=float)[:, None, None] - shift[None, :, None])
    return np.einsum("k,nkj->nj", w / np.sqrt(np.pi), np.diff(cdf, axis=2))


def clmm(formula: str, data: pd.DataFrame, *, link: str = "logit", threshold: str = "flexible",
         nagq: int = 1,
         contrasts: dict[str, str] | None = None) -> CumulativeLinkMixedFit:
    """Fit a cumulative link mixed model (``ordinal::clmm``).

    Parameters
    ----------
    formula : str
        ``answer ~ fixed terms + (1 | group) + ...``: R's formula language (factors,
        numbers, interactions; random intercepts or slopes, crossed or nested).  The
        response: ordered categories, or numbers / booleans.
    data : DataFrame
        One row per answer; a row with a missing value in a column the formula uses is left
        out and counted.
    link : "logit" or "probit"
    threshold : "flexible", "equidistant" or "symmetric"
    nagq : int
        1: the Laplace approximation (clmm's default); more: adaptive Gauss-Hermite
        quadrature with that many nodes (a single scalar random term only, as in clmm).
    contrasts : dict, optional
        A factor's coding by its name (R's ``contrasts = list(cond = "contr.sum")``), as :func:`hlstudy.lmer`.

    Returns
    -------
    CumulativeLinkMixedFit
        ``.coefficients`` (thresholds then fixed effects: estimate, se, z, p), ``.varcorr``,
        ``.loglik``, ``.aic``, ``.nobs``, ``.predict(newdata, type="prob")``, ``.summary()``,
        ``.to_dict()``, ``.notes()``.

    Examples
    --------
    >>> import hlstudy as hl
    >>> q = hl.load_questionnaires()
    >>> m = hl.clmm("score ~ item + (1 | rater)", q[q["table"] == "collaboration"])
    >>> m.coefficients.index[:4].tolist()
    ['1|2', '2|3', '3|4', '4|5']
    """
    if isinstance(nagq, bool) or not isinstance(nagq, int | np.integer) or nagq < 1:
        raise ModelError(f"nagq {nagq!r}: a whole number of quadrature nodes, at least 1")
    check("nagq", int(nagq), f"nagq={int(nagq)}", "5 to 25 nodes are accurate for a study's models")
    f = parse_formula(formula)
    if not f.intercept:
        raise ModelError(f"{f.text!r} removes the intercept: in a cumulative link model the thresholds take its "
                         "place, so leave out '0 +' / '- 1'")
    if f.offsets:
        raise ModelError(f"{', '.join(f.offsets)}: hl.clmm fits no offset yet (hl.lmer does); add the variable "
                         "as a fixed effect, or fit the model in R")
    model = model_frame(f, data, gaussian=False, contrasts=contrasts)
    codes, levels, unused = _ordinal_response(model.frame[f.response], f.response)
    if len(levels) < 2:
        raise ModelError(f"every answer in {f.response!r} is {levels[0]}: there is no variation to model")
    family = CumulativeLinkFamily(codes, len(levels), link, threshold)
    keep = [j for j, c in enumerate(model.x.columns) if c != INTERCEPT]
    x = model.x.to_numpy(dtype=float)[:, keep]
    blocks = [g.block for g in model.factors]
    fit = fit_laplace(x, blocks, model.n_theta, family, family.start(), nagq=nagq)
    jac, names, _ = threshold_structure(len(levels), threshold)
    if threshold == "flexible":
        names = [f"{levels[i]}|{levels[i + 1]}" for i in range(len(levels) - 1)]
    return CumulativeLinkMixedFit(model, fit, levels, link, threshold, tuple(names), jac, tuple(unused),
                                  provenance_of(data))
