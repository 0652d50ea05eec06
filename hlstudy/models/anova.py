"""F tests of a linear mixed model's fixed terms and comparisons of nested fits.

:func:`anova` is lmerTest's ``anova(m, type = 3)`` (Kuznetsova, Brockhoff & Christensen 2017,
sec. 3-4): one F test per term, of the term's contrast matrix L, with Satterthwaite's
denominator df for an F built from q independent t statistics:

* type III contrasts as lmerTest builds them for treatment coding: the rows of
  ginv(X) X_full (X_full the over-parameterised design, every factor as full indicators),
  orthogonalised, higher-order terms first, against the columns of the terms that contain
  the term (SAS's containment: the same covariates, more factors, all of its factors); a
  model with one term gets the type I contrasts (rows of the normalised Doolittle factor of
  X'X);
* F = sum of the q squared t statistics of the eigen-rotated contrasts P'L over q; each has
  its own Satterthwaite df nu_m, and the F's df is 2E / (E - q), E = sum nu_m / (nu_m - 2)
  (the mean when they are equal, 2 when one is at most 2).

:func:`compare` is lme4's ``anova(m0, m1, ...)``: REML fits refitted by ML, the models in order
of their number of parameters, the likelihood-ratio chi-square of each against the one before.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from hlstudy.models.design import INTERCEPT, ModelError, model_matrix
from hlstudy.models.inference import satterthwaite_df
from hlstudy.models.kenward_roger import kr_test
from hlstudy.models.lmer import LinearMixedFit, lmer
from hlstudy.results import Result, json_ready

#: lmerTest's tolerance on the eigenvalues of Var(L beta) (sqrt of the machine epsilon).
EIGEN_EPS = np.sqrt(np.finfo(float).eps)


def zapsmall(x: np.ndarray, digits: int = 7) -> np.ndarray:
    """R's ``zapsmall``: round to ``digits`` significant digits of the largest entry.

    >>> zapsmall(np.array([1.0, 1e-12, 0.3333333333])).tolist()
    [1.0, 0.0, 0.3333333]
    """
    biggest = np.max(np.abs(x)) if x.size else 0.0
    places = max(0, digits - int(np.ceil(np.log10(biggest)))) if biggest > 0 else digits
    return np.round(x, places)


def doolittle_upper(x: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """The unit upper-triangular factor L' of the Doolittle decomposition x = L U (lmerTest's
    ``t(doolittle(x)$L)``), entries below ``eps`` set to 0.

    >>> doolittle_upper(np.array([[4.0, 2.0], [2.0, 3.0]])).tolist()
    [[1.0, 0.5], [0.0, 1.0]]
    """
    n = x.shape[0]
    lower, upper = np.eye(n), np.zeros((n, n))
    for i in range(n):
        upper[i, :] = x[i, :] - lower[i, :i] @ upper[:i, :]
        for j in range(i + 1, n):
            value = x[j, i] - lower[j, :i] @ upper[:i, i]
            lower[j, i] = 0.0 if abs(upper[i, i]) < eps else value / upper[i, i]
    lower[np.abs(lower) < eps] = 0.0
    return lower.T


def _columns_of(fit: LinearMixedFit) -> dict[str, list[int]]:
    out: dict[str, list[int]] = {label: [] for label in fit.model.formula.fixed_labels}
    for j, label in enumerate(fit.model.assign):
        if label != INTERCEPT:
            out[label].append(j)
    return out


def _contained_in(fit: LinearMixedFit) -> dict[str, list[str]]:
    """For each term, the terms that contain it (SAS's definition, lmerTest's ``containment``)."""
    terms = fit.model.formula.fixed
    numeric = {v for t in terms for v in t if v not in fit.model.levels}
    out = {}
    for small in terms:
        containing = []
        for big in terms:
            if set(small) <= set(big) and set(big) - set(small) and \
                    set(small) & numeric == set(big) & numeric:
                containing.append(":".join(big))
        out[":".join(small)] = containing
    return out


def type1_contrasts(fit: LinearMixedFit) -> dict[str, np.ndarray]:
    """Each term's rows of the normalised Doolittle factor of X'X (sequential, type I tests)."""
    x = fit.model.x.to_numpy(dtype=float)
    upper = doolittle_upper(x.T @ x) if x.shape[1] > 1 else np.ones((1, 1))
    return {term: upper[cols] for term, cols in _columns_of(fit).items()}


def type3_contrasts(fit: LinearMixedFit) -> dict[str, np.ndarray]:
    """Each term's type III contrast matrix (rows: hypotheses, columns: the coefficients)."""
    mf = fit.model
    x = mf.x.to_numpy(dtype=float)
    if x.shape[1] <= 1 or len(mf.formula.fixed) <= 1:
        return type1_contrasts(fit)
    parts = [np.ones((len(x), 1))] if mf.formula.intercept else []
    names = [INTERCEPT] if mf.formula.intercept else []
    for term in mf.formula.fixed:
        full = model_matrix(mf.frame, (term,), False, mf.levels)
        parts.append(full.to_numpy(dtype=float))
        names += list(full.columns)
    x_full = np.hstack(parts)
    basic = zapsmall(np.linalg.lstsq(x, x_full, rcond=None)[0].T)   # (full columns, coefficients)
    columns = _columns_of(fit)
    contained = _contained_in(fit)
    for term in sorted(mf.formula.fixed_labels, key=lambda t: -len(t.split(":"))):
        if contained[term] and columns[term]:
            others = [j for c in contained[term] for j in columns[c]]
            a, b = basic[:, others], basic[:, columns[term]]
            basic[:, columns[term]] = zapsmall(b - a @ np.linalg.lstsq(a, b, rcond=None)[0])
    rows = [names.index(c) for c in mf.x.columns]
    out = {}
    for term, cols in columns.items():
        contrast = basic[rows][:, cols].T
        out[term] = contrast[np.abs(contrast).sum(axis=1) > 1e-8]
    return out


def fstat_df(nu: np.ndarray, tol: float = 1e-8) -> float:
    """The df of an F that is the mean of q squared t statistics with df ``nu`` (lmerTest's
    ``get_Fstat_ddf``).

    >>> fstat_df(np.array([10.0])), fstat_df(np.array([10.0, 10.0])), round(fstat_df(np.array([10.0, 20.0])), 4)
    (10.0, 10.0, 13.0769)
    """
    if len(nu) == 1:
        return float(nu[0])
    if np.all(np.abs(np.diff(nu)) < tol):
        return float(np.mean(nu))
    if np.any(nu <= 2):
        return 2.0
    e = float(np.sum(nu / (nu - 2)))
    return 2 * e / (e - len(nu))


def f_test(fit: LinearMixedFit, contrast: np.ndarray) -> dict[str, float]:
    """The F test of L beta = 0 with Satterthwaite's df (lmerTest's ``contestMD``)."""
    contrast = np.atleast_2d(np.asarray(contrast, dtype=float))
    if contrast.shape[0] == 0:
        return {"sum_sq": np.nan, "mean_sq": np.nan, "num_df": 0, "den_df": np.nan, "F": np.nan, "p": np.nan}
    if contrast.shape[0] == 1:
        rotated, d, q = contrast, None, 1
    else:
        values, vectors = np.linalg.eigh(contrast @ fit.cov_beta @ contrast.T)
        order = np.argsort(values)[::-1]
        values, vectors = values[order], vectors[:, order]
        q = int((values > max(EIGEN_EPS * values[0], 0)).sum())
        rotated, d = (vectors.T @ contrast)[:q], values[:q]
    nu = satterthwaite_df(rotated, fit.cov_beta, fit.jacobian, fit.cov_varpar)
    estimate = rotated @ fit.beta
    variance = np.einsum("ci,ij,cj->c", rotated, fit.cov_beta, rotated) if d is None else d
    f_value = float(np.sum(estimate**2 / variance) / q)
    den = fstat_df(nu)
    mean_sq = f_value * fit.sigma**2
    return {"sum_sq": mean_sq * q, "mean_sq": mean_sq, "num_df": q, "den_df": den, "F": f_value,
            "p": float(stats.f.sf(f_value, q, den))}


@dataclass(frozen=True)
class AnovaTable(Result):
    """F tests of a fit's fixed terms (:func:`anova`); ``table``: one row per term with
    ``sum_sq``, ``mean_sq``, ``num_df``, ``den_df``, ``F``, ``p`` (lmerTest's columns)."""

    formula: str
    type: int
    table: pd.DataFrame
    simulated: bool = False
    ddf: str = "satterthwaite"

    def to_dict(self) -> dict:
        """The table as a JSON-ready dict."""
        return json_ready({"formula": self.formula, "type": self.type, "ddf": self.ddf,
                           "terms": {str(k): {c: float(v) for c, v in row.items()}
                                     for k, row in self.table.iterrows()}, "simulated": self.simulated})

    def summary(self) -> str:
        """The table laid out like lmerTest's ``anova()``."""
        roman = {1: "I", 2: "II", 3: "III"}[self.type]
        method = "Satterthwaite's" if self.ddf == "satterthwaite" else "Kenward-Roger's"
        lines = [f"Type {roman} Analysis of Variance Table with {method} method"]
        if self.simulated:
            lines.insert(0, "SIMULATED DATA")
        width = max([4, *(len(str(t)) for t in self.table.index)])
        lines.append(f"{'':<{width}} {'Sum Sq':>10} {'Mean Sq':>10} {'NumDF':>5} {'DenDF':>8} {'F value':>8} "
                     f"{'Pr(>F)':>9}")
        for term, r in self.table.iterrows():
            lines.append(f"{str(term):<{width}} {r['sum_sq']:>10.4g} {r['mean_sq']:>10.4g} {int(r['num_df']):>5d} "
                         f"{r['den_df']:>8.3f} {r['F']:>8.4f} {r['p']:>9.3g}")
        return "\n".join(lines)


def anova(fit: LinearMixedFit, *, type: int = 3, ddf: str = "satterthwaite") -> AnovaTable:  # noqa: A002
    """Type III (or type I) F tests of ``fit``'s fixed terms with Satterthwaite's df, or with
    ``ddf="kenward-roger"`` pbkrtest's scaled F and df (lmerTest's ``anova(m, ddf = "Kenward-Roger")``).

    >>> import pandas as pd, hlstudy as hl
    >>> d = pd.read_csv("tests/R/data_slopes.csv")
    >>> t = anova(hl.lmer("score ~ case * feat + (1 + case | rater) + (1 | character)", d)).table
    >>> t.index.tolist(), t["num_df"].tolist()
    (['case', 'feat', 'case:feat'], [1, 1, 1])
    """
    if type not in (1, 3):
        raise ModelError(f"anova type {type!r}: hlstudy computes type 3 (lmerTest's default) and type 1 tests")
    contrasts = type3_contrasts(fit) if type == 3 else type1_contrasts(fit)
    if ddf == "satterthwaite":
        rows = {term: f_test(fit, contrast) for term, contrast in contrasts.items()}
    elif ddf == "kenward-roger":
        kr = fit.kenward_roger()
        rows = {}
        for term, contrast in contrasts.items():
            test = kr_test(kr, contrast, fit.beta)
            mean_sq = test["F_unscaled"] * fit.sigma**2
            rows[term] = {"sum_sq": mean_sq * test["num_df"], "mean_sq": mean_sq, "num_df": test["num_df"],
                          "den_df": test["den_df"], "F": test["F"],
                          "p": float(stats.f.sf(test["F"], test["num_df"], test["den_df"]))}
    else:
        raise ModelError(f"unknown ddf {ddf!r}: choose 'satterthwaite' or 'kenward-roger'")
    columns = ["sum_sq", "mean_sq", "num_df", "den_df", "F", "p"]
    table = pd.DataFrame.from_dict(rows, orient="index", columns=columns) if rows else \
        pd.DataFrame(columns=columns).astype({"num_df": int})
    table.index.name = "term"
    return AnovaTable(fit.formula, type, table, fit.provenance.simulated, ddf)


@dataclass(frozen=True)
class Comparison(Result):
    """Nested fits compared by likelihood ratio (:func:`compare`); ``table``: one row per model, in
    order of parameters, with npar, AIC, BIC, logLik, deviance, Chisq, Df, p (lme4's columns)."""

    table: pd.DataFrame
    refitted: bool

    def to_dict(self) -> dict:
        """The table as a JSON-ready dict."""
        rows = [{k: (None if isinstance(v, float) and np.isnan(v) else v) for k, v in row.items()}
                for row in self.table.reset_index().to_dict(orient="records")]
        return json_ready({"refitted_with_ml": self.refitted, "models": rows})


def _nested(small: LinearMixedFit, large: LinearMixedFit) -> bool:
    fixed = set(small.model.x.columns) <= set(large.model.x.columns)
    random = all(any(g.name == h.name and set(g.columns) <= set(h.columns) for h in large.model.factors)
                 for g in small.model.factors)
    return fixed and random and small.model.formula.response == large.model.formula.response


def compare(*fits: LinearMixedFit, data: pd.DataFrame | None = None, method: str = "lrt",
            n_boot: int = 1000, seed: int = 1) -> Comparison:
    """Likelihood-ratio tests of nested fits, as lme4's ``anova(m0, m1, ...)``: REML fits refitted
    by ML (on ``data``, default: each fit's own rows), models ordered by their number of
    parameters, each tested against the one before (chi-square on the difference in parameters).

    ``method="bootstrap"`` (two fits): the p of a parametric bootstrap instead (pbkrtest's
    ``PBmodcomp``): ``n_boot`` responses simulated from the smaller ML fit (seeded), both models
    refitted to each, p = (1 + #{LR* >= LR}) / (n_boot + 1) - for a variance tested on its
    boundary, where the chi-square p is conservative.

    >>> import pandas as pd, hlstudy as hl
    >>> d = pd.read_csv("tests/R/lme4_data/sleepstudy.csv")
    >>> c = compare(hl.lmer("Reaction ~ Days + (1 | Subject)", d), hl.lmer("Reaction ~ Days + (Days | Subject)", d))
    >>> c.table["Df"].tolist()[1], round(float(c.table["Chisq"].iloc[1]), 2)
    (2.0, 42.14)
    """
    if len(fits) < 2:
        raise ModelError("compare needs at least two fits of the same data")
    if len({f.nobs for f in fits}) > 1:
        raise ModelError(f"the fits use different numbers of observations ({', '.join(str(f.nobs) for f in fits)}): "
                         "models were not all fitted to the same data; drop the incomplete rows first")
    refitted = any(f.reml for f in fits)
    ml = [lmer(f.formula, f.model.frame if data is None else data, reml=False, inference=False) if f.reml else f
          for f in fits]
    order = sorted(range(len(ml)), key=lambda i: ml[i].n_parameters)
    ml = [ml[i] for i in order]
    for small, large in zip(ml, ml[1:], strict=False):
        if not _nested(small, large):
            raise ModelError(f"{small.formula!r} is not nested in {large.formula!r} (fixed columns and random "
                             "terms of the smaller model must all be in the larger one): a likelihood-ratio "
                             "test needs nested models; compare AIC or BIC instead")
    loglik = np.array([f.loglik for f in ml])
    npar = np.array([f.n_parameters for f in ml], dtype=float)
    chisq = np.concatenate([[np.nan], 2 * np.maximum(0, np.diff(loglik))])
    df = np.concatenate([[np.nan], np.diff(npar)])
    with np.errstate(invalid="ignore"):
        p = np.where(np.isnan(df), np.nan, stats.chi2.sf(chisq, np.where(np.isnan(df), 1, df)))
    table = pd.DataFrame({"npar": npar.astype(int), "AIC": [f.aic for f in ml], "BIC": [f.bic for f in ml],
                          "logLik": loglik, "deviance": [f.criterion for f in ml], "Chisq": chisq, "Df": df,
                          "p": p}, index=pd.Index([f.formula for f in ml], name="model"))
    if method == "bootstrap":
        if len(ml) != 2:
            raise ModelError("the parametric bootstrap compares two fits: pass the smaller and the larger")
        table["p_boot"] = [np.nan, _bootstrap_p(ml[0], ml[1], float(chisq[1]), n_boot, seed)]
        table.attrs.update(n_boot=int(n_boot), seed=int(seed))
    elif method != "lrt":
        raise ModelError(f"unknown method {method!r}: choose 'lrt' or 'bootstrap'")
    return Comparison(table, refitted)


def _bootstrap_p(small: LinearMixedFit, large: LinearMixedFit, observed: float, n_boot: int, seed: int) -> float:
    if small.model.frame.index.tolist() != large.model.frame.index.tolist():
        raise ModelError("the two fits use different rows: drop the incomplete rows first")
    rng = np.random.default_rng(seed)
    response = small.model.formula.response
    frame = large.model.frame.copy()
    exceed = 0
    for _ in range(n_boot):
        frame[response] = small.simulate(rng)
        lr = 2 * (lmer(large.formula, frame, reml=False, inference=False).loglik
                  - lmer(small.formula, frame, reml=False, inference=False).loglik)
        exceed += lr >= observed - 1e-9
    return float((1 + exceed) / (n_boot + 1))


@dataclass(frozen=True)
class LikelihoodRatio(Result):
    """A likelihood-ratio test of two nested fits by ML (:func:`likelihood_ratio`)."""

    smaller: str
    larger: str
    deviance_smaller: float
    deviance_larger: float
    df: int
    chisq: float
    p: float

    def to_dict(self) -> dict:
        """The test as a JSON-ready dict."""
        return json_ready(dict(self.__dict__))


def likelihood_ratio(smaller: LinearMixedFit, larger: LinearMixedFit, data: pd.DataFrame | None = None
                     ) -> LikelihoodRatio:
    """:func:`compare` of two nested fits as one test (a variance tested on its boundary makes the
    chi-square p conservative).

    >>> import hlstudy as hl
    >>> r = hl.load_ratings()
    >>> a = hl.lmer("score ~ case + (1 | rater_key) + (1 | char_id)", r)
    >>> b = hl.lmer("score ~ case + (1 + case | rater_key) + (1 | char_id)", r)
    >>> likelihood_ratio(a, b).df
    2
    """
    table = compare(smaller, larger, data=data).table
    if table.index[0] != smaller.formula:
        raise ModelError(f"{larger.formula!r} has no more parameters than {smaller.formula!r}: not nested")
    return LikelihoodRatio(smaller.formula, larger.formula, float(table["deviance"].iloc[0]),
                           float(table["deviance"].iloc[1]), int(table["Df"].iloc[1]), float(table["Chisq"].iloc[1]),
                           float(table["p"].iloc[1]))
