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

The comparisons of fits (lme4's ``anova(m0, m1)``) are :mod:`hlstudy.models.inference.comparison`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import pandas as pd
from scipy import special  # F tails without importing scipy.stats

from hlstudy.display import table_text
from hlstudy.models.design import INTERCEPT, ModelError, model_matrix
from hlstudy.models.formula import term_label
from hlstudy.models.inference.ddf import ddf_method
from hlstudy.models.inference.kenward_roger import KenwardRoger, kr_test
from hlstudy.models.inference.satterthwaite import satterthwaite_df
from hlstudy.provenance import Provenance
from hlstudy.results import Result, json_ready


class MixedFit(Protocol):
    """What the F tests read of a fit (:class:`hlstudy.models.lmer.MixedFit` has it all)."""

    beta: np.ndarray
    cov_beta: np.ndarray
    jacobian: np.ndarray
    cov_varpar: np.ndarray
    sigma: float
    model: Any          # hlstudy.models.lmer.ModelFrame: formula, frame, x, levels, assign
    provenance: Provenance

    @property
    def formula(self) -> str: ...

    def kenward_roger(self) -> KenwardRoger: ...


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


def _columns_of(fit: MixedFit) -> dict[str, list[int]]:
    return _columns_by_assign(fit.model)


def _columns_by_assign(mf: Any) -> dict[str, list[int]]:
    out: dict[str, list[int]] = {label: [] for label in mf.formula.fixed_labels}
    for j, label in enumerate(mf.assign):
        if label != INTERCEPT:
            out[label].append(j)
    return out


def _contained_in_model(mf: Any) -> dict[str, list[str]]:
    """For each term, the terms that contain it (SAS's definition, lmerTest's ``containment``)."""
    terms = mf.formula.fixed
    numeric = {v for t in terms for v in t if v not in mf.levels}
    out = {}
    for small in terms:
        containing = []
        for big in terms:
            if set(small) <= set(big) and set(big) - set(small) and \
                    set(small) & numeric == set(big) & numeric:
                containing.append(term_label(big))
        out[term_label(small)] = containing
    return out


def type1_contrasts(fit: MixedFit) -> dict[str, np.ndarray]:
    """Each term's rows of the normalised Doolittle factor of X'X (sequential, type I tests)."""
    x = fit.model.x.to_numpy(dtype=float)
    upper = doolittle_upper(x.T @ x) if x.shape[1] > 1 else np.ones((1, 1))
    return {term: upper[cols] for term, cols in _columns_of(fit).items()}


def type3_contrasts(fit: MixedFit) -> dict[str, np.ndarray]:
    """Each term's type III contrast matrix (rows: hypotheses, columns: the coefficients).

    The hypotheses are built in treatment coding (SAS's containment rule, as lmerTest) and
    carried to the fit's coding through the columns' linear relation (X = X_treatment M, so
    L beta_treatment = L M beta): with ``contr.sum`` or ``contr.poly`` the F tests are the same
    tests, as R's are whatever the coding.
    """
    mf = fit.model
    x = mf.x.to_numpy(dtype=float)
    if x.shape[1] <= 1 or len(mf.formula.fixed) <= 1:
        return type1_contrasts(fit)
    if all(kind == ("treatment", 1) for kind in mf.contrasts.values()):
        return _type3_treatment(mf, x)
    f = mf.formula
    treatment = model_matrix(mf.frame, f.fixed, f.intercept, mf.levels, bases=mf.bases).to_numpy(dtype=float)
    treatment = treatment[:, list(mf.kept)]
    relation = np.linalg.lstsq(treatment, x, rcond=None)[0]   # X = X_treatment M
    return {term: zapsmall(contrast @ relation) for term, contrast in _type3_treatment(mf, treatment).items()}


def _type3_treatment(mf: Any, x: np.ndarray) -> dict[str, np.ndarray]:
    """Type III contrasts of a treatment-coded design ``x`` of the model frame ``mf``."""
    parts = [np.ones((len(x), 1))] if mf.formula.intercept else []
    # each full column named with its term: two terms may give columns the same name
    names = [(INTERCEPT, INTERCEPT)] if mf.formula.intercept else []
    for term in mf.formula.fixed:
        full = model_matrix(mf.frame, (term,), False, mf.levels, bases=mf.bases)
        parts.append(full.to_numpy(dtype=float))
        names += [(term_label(term), c) for c in full.columns]
    x_full = np.hstack(parts)
    basic = zapsmall(np.linalg.lstsq(x, x_full, rcond=None)[0].T)   # (full columns, coefficients)
    columns = _columns_by_assign(mf)
    contained = _contained_in_model(mf)
    by_degree = sorted(mf.formula.fixed, key=lambda t: -len(t))
    for term in map(term_label, by_degree):
        if contained[term] and columns[term]:
            others = [j for c in contained[term] for j in columns[c]]
            a, b = basic[:, others], basic[:, columns[term]]
            basic[:, columns[term]] = zapsmall(b - a @ np.linalg.lstsq(a, b, rcond=None)[0])
    treatment_names = model_matrix(mf.frame, mf.formula.fixed, mf.formula.intercept, mf.levels,
                                   bases=mf.bases).columns[list(mf.kept)]
    rows = [names.index((term, c)) for term, c in zip(mf.assign, treatment_names, strict=True)]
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


def f_test(fit: MixedFit, contrast: np.ndarray) -> dict[str, float]:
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
            "p": float(special.fdtrc(q, den, f_value))}


#: lmerTest's names of :attr:`AnovaTable.table`'s columns.
R_COLUMNS = ("Sum Sq", "Mean Sq", "NumDF", "DenDF", "F value", "Pr(>F)")


@dataclass(frozen=True, repr=False)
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
                           "terms": {str(k): {c: (int(v) if c == "num_df" else float(v)) for c, v in row.items()}
                                     for k, row in self.table.iterrows()}, "simulated": self.simulated})

    def display(self) -> str:
        """The table as lmerTest's ``anova()`` prints it.

        >>> import pandas as pd, hlstudy as hl
        >>> d = pd.read_csv("tests/R/data_slopes.csv")
        >>> print(hl.anova(hl.lmer("score ~ case * feat + (1 | rater) + (1 | character)", d)))
        Type III Analysis of Variance Table with Satterthwaite's method
                   Sum Sq Mean Sq NumDF  DenDF F value   Pr(>F)
        case       164.71  164.71     1 47.770  0.7310 0.396835
        feat      2577.96 2577.96     1 47.616 11.4408 0.001445 **
        case:feat  121.41  121.41     1 47.612  0.5388 0.466522
        ---
        Signif. codes:  0 '***' 0.001 '**' 0.01 '*' 0.05 '.' 0.1 ' ' 1
        """
        roman = {1: "I", 2: "II", 3: "III"}[self.type]
        method = "Satterthwaite's" if self.ddf == "satterthwaite" else "Kenward-Roger's"
        lines = [f"Type {roman} Analysis of Variance Table with {method} method"]
        if self.simulated:
            lines.insert(0, "SIMULATED DATA")
        if len(self.table) == 0:
            return "\n".join(lines + ["(no fixed terms to test)"])
        return "\n".join(lines + table_text(self.r_table(), 5, p_column="Pr(>F)", integers=["NumDF"],
                                                  tests=["F value"]))

    def summary(self) -> str:
        """The table as text (:meth:`display`)."""
        return self.display()

    def r_table(self) -> pd.DataFrame:
        """:attr:`table` with lmerTest's column names."""
        return self.table.rename(columns=dict(zip(self.table.columns, R_COLUMNS, strict=True)))

    def html_tables(self) -> list[tuple[str, pd.DataFrame]]:
        return [("", self.r_table())]


def anova(fit: MixedFit, *others: MixedFit, type: int = 3, ddf: str = "satterthwaite"  # noqa: A002
          ) -> AnovaTable:
    """Type III (or type I) F tests of ``fit``'s fixed terms with Satterthwaite's df, or with
    ``ddf="Kenward-Roger"`` pbkrtest's scaled F and df (lmerTest's ``anova(m, ddf = "Kenward-Roger")``;
    the ddf in any case R spells it).  Given several fits, ``anova(m0, m1)`` is R's likelihood-ratio
    test of nested models: :func:`hlstudy.compare`.

    >>> import pandas as pd, hlstudy as hl
    >>> d = pd.read_csv("tests/R/data_slopes.csv")
    >>> t = anova(hl.lmer("score ~ case * feat + (1 + case | rater) + (1 | character)", d)).table
    >>> t.index.tolist(), t["num_df"].tolist()
    (['case', 'feat', 'case:feat'], [1, 1, 1])
    """
    if others:
        from hlstudy.models.inference.comparison import compare  # comparison imports the engine, which imports this

        return compare(fit, *others)
    if not hasattr(fit, "model") or not hasattr(fit, "beta"):
        raise ModelError(f"anova takes a fitted model (hl.lmer(...)), not a {fit.__class__.__name__}")
    if not hasattr(fit, "cov_beta"):
        raise ModelError(f"hl.anova gives lmerTest's F tests of a linear mixed model; for a {fit.__class__.__name__} "
                         "use hl.joint_tests(fit) (emmeans' joint_tests: Wald tests of every term), or "
                         "hl.anova(smaller, larger) for a likelihood-ratio test")
    ddf = ddf_method(ddf)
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
                          "p": float(special.fdtrc(test["num_df"], test["den_df"], test["F"]))}
    else:
        raise ModelError(f"unknown ddf {ddf!r}: choose 'satterthwaite' or 'kenward-roger'")
    columns = ["sum_sq", "mean_sq", "num_df", "den_df", "F", "p"]
    table = pd.DataFrame.from_dict(rows, orient="index", columns=columns) if rows else \
        pd.DataFrame(columns=columns).astype({"num_df": int})
    table.index.name = "term"
    return AnovaTable(fit.formula, type, table, fit.provenance.simulated, ddf)
