"""What the formula models fitted by the Laplace engine share (:func:`hlstudy.glmer`,
:func:`hlstudy.clmm`, :func:`hlstudy.ordbeta`): the random-effect covariances in R's ``VarCorr`` layout, the Wald
table with the terms that cannot be estimated marked as such, the notes a reader needs, and
the linear predictor of new data.

A coefficient is *not estimable* when the likelihood keeps rising as it runs off to infinity
(complete or quasi-complete separation: e.g. every answer of one group in the top category):
the optimiser then stops somewhere far out with a huge or non-finite standard error.  Such a
coefficient is reported as +-inf with SE, z and p missing, and a note names it, rather than a
large number that looks like a finding.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cached_property

import numpy as np
import pandas as pd
from scipy import special  # normal tails without importing scipy.stats

from hlstudy.display import agree, counted
from hlstudy.models.design import INTERCEPT, ModelError
from hlstudy.models.fitted import MixedFit
from hlstudy.models.formula import term_label
from hlstudy.models.frame import ModelFrame, fixed_design, term_covariance, varcorr_frame
from hlstudy.models.laplace import LaplaceFit

#: The normal quantile of a two-sided 95 % interval.
Z_95 = 1.959963984540054
#: On the logit scale an estimate beyond this (an odds ratio above 22,000) with an SE larger
#: than itself is a coefficient running off to infinity (separation), not a finding.
SEPARATION_ESTIMATE = 10.0


def varcorr(model: ModelFrame, theta: np.ndarray) -> pd.DataFrame:
    """R's ``as.data.frame(VarCorr(m))`` without a residual row: per term its variances, then its
    covariances (``sdcor``: SDs and correlations)."""
    return varcorr_frame(model.layout, lambda term: term_covariance(term, theta))


class LaplaceResult(MixedFit):
    """What a formula model fitted by the Laplace engine reports alike (``model``: its
    :class:`~hlstudy.models.frame.ModelFrame`; ``fit``: its :class:`~hlstudy.models.laplace.LaplaceFit`)."""

    model: ModelFrame
    fit: LaplaceFit

    @property
    def loglik(self) -> float:
        """The Laplace (or adaptive Gauss-Hermite) log-likelihood (R's ``logLik``)."""
        return self.fit.loglik

    @property
    def n_parameters(self) -> int:
        """Fixed effects, variance parameters and the family's parameters."""
        return len(self.fit.beta) + len(self.fit.theta) + len(self.fit.psi)

    @cached_property
    def fixed(self) -> pd.DataFrame:
        """The fixed effects' Wald table (:func:`wald_table`; the intercept never marked as running off)."""
        se = standard_errors(self.fit.cov)[:len(self.fit.beta)]
        return wald_table(list(self.model.x.columns), self.fit.beta, se,
                          check=np.array([c != INTERCEPT for c in self.model.x.columns]))

    @property
    def singular(self) -> bool:
        """A random-effect SD at zero."""
        return self.fit.singular

    @cached_property
    def varcorr(self) -> pd.DataFrame:
        """The random effects' variances, SDs and correlations (``VarCorr``; the model's scale)."""
        return varcorr(self.model, self.fit.theta)

    @property
    def ranef(self) -> pd.DataFrame:
        """The conditional modes, one row per grouping factor, term column and level
        (``grpvar``, ``term``, ``grp``, ``condval``)."""
        frames = []
        for g, modes in zip(self.model.factors, self.fit.modes, strict=True):
            for j, column in enumerate(g.columns):
                frames.append(pd.DataFrame({"grpvar": g.name, "term": column, "grp": list(g.levels),
                                            "condval": modes[:, j]}))
        return pd.concat(frames, ignore_index=True)

    def random_part(self) -> np.ndarray:
        """Z b of each row fitted: the random effects' share of the linear predictor."""
        return random_part(self.model, self.fit.modes)


def standard_errors(cov: np.ndarray) -> np.ndarray:
    """sqrt(diag(cov)), NaN where the variance is not a positive number (a non-positive Hessian).

    >>> standard_errors(np.diag([4.0, -1.0, np.nan])).tolist()
    [2.0, nan, nan]
    """
    diag = np.diag(cov)
    return np.sqrt(np.where(np.isfinite(diag) & (diag >= 0), diag, np.nan))


def wald_table(names: list[str], estimates: np.ndarray, se: np.ndarray, *, check: np.ndarray | None = None
               ) -> pd.DataFrame:
    """``estimate``, ``se``, ``z``, ``p`` (two-sided Wald), ``ci_low``, ``ci_high`` (Wald 95 %,
    R's ``confint(m, method = "Wald")``) and ``estimable`` per coefficient; where ``check`` is True,
    a coefficient running off to infinity is reported as +-inf with SE, z, p and interval missing.

    >>> wald_table(["a", "b"], np.array([1.0, 25.0]), np.array([0.5, 900.0])).round(3).values.tolist()
    [[1.0, 0.5, 2.0, 0.046, 0.02, 1.98, True], [inf, nan, nan, nan, nan, nan, False]]
    """
    estimates, se = np.asarray(estimates, dtype=float), np.asarray(se, dtype=float)
    check = np.ones(len(names), dtype=bool) if check is None else np.asarray(check, dtype=bool)
    runaway = check & ((np.abs(estimates) > SEPARATION_ESTIMATE) & (~np.isfinite(se) | (se > np.abs(estimates))))
    estimable = ~runaway & np.isfinite(se)
    est = np.where(runaway, np.sign(estimates) * np.inf, estimates)
    se_out = np.where(estimable, se, np.nan)
    z = est / se_out
    half = Z_95 * se_out
    return pd.DataFrame({"estimate": est, "se": se_out, "z": z, "p": 2 * special.ndtr(-np.abs(z)),
                         "ci_low": est - half, "ci_high": est + half, "estimable": estimable},
                        index=pd.Index(list(names), name="term"))


def standard_notes(model: ModelFrame, fit: LaplaceFit, table: pd.DataFrame, response: str) -> list[str]:
    """Dropped rows and columns, coefficients not estimable, a zero variance, a doubtful optimum."""
    out = list(model.formula.notes)
    if model.dropped_rows:
        out.append(f"{counted(model.dropped_rows, 'observation')} with a missing value in a column the formula uses "
                   f"{agree(model.dropped_rows, 'was', 'were')} "
                   "left out (R's na.omit)")
    if model.aliased:
        out.append(f"fixed-effect model matrix is rank deficient so dropping {counted(len(model.aliased), 'column')}: "
                   f"{', '.join(model.aliased)}")
    for name, row in table.iterrows():
        if not row.estimable:
            out.append(f"{name} is not estimable: " + (
                f"its estimate runs off to {'+' if row.estimate > 0 else '-'}infinity (complete or quasi-complete "
                f"separation: some group's {response} sit all at one end); drop or merge that group"
                if np.isinf(row.estimate) else "its standard error is not finite (a flat or non-positive Hessian)"))
    if fit.singular:
        out.append("boundary (singular) fit: a random-effect SD is zero or a correlation is +-1; simplify the "
                   "random effects")
    if not np.isfinite(fit.gradient) or fit.gradient > 1e-3:
        out.append(f"the log-likelihood's gradient at the optimum is {fit.gradient:.2g}: the optimum is doubtful")
    return out


def random_intercept_variance(model: ModelFrame, theta: np.ndarray) -> float:
    """The summed variance of the random intercepts (what a new member of every group adds to
    eta); an error for slopes, whose contribution depends on the row."""
    total = 0.0
    for term in model.layout:
        if term.columns != ("(Intercept)",):
            raise ModelError(f"{term.term.label} has slopes: averaging over the random effects needs intercepts only")
        total += float(term_covariance(term, theta)[0, 0])
    return total


def average_effects(designs: dict, params: np.ndarray, cov: np.ndarray,
                    expected: Callable[[np.ndarray, np.ndarray], np.ndarray],
                    derivative: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> pd.DataFrame:
    """Average marginal effects with delta-method 95 % intervals.

    ``designs`` maps a coefficient to ``("contrast", design at the level, design at the
    reference)`` or ``("slope", the observed design, its derivative in the covariate)``
    (:func:`counterfactual_designs`); ``expected(params, design)`` gives each row's expected
    score, ``derivative(params, design)`` its derivative in the linear predictor, so that a
    slope's AME is exact, mean(dE/deta * dX/dx beta), not a difference in x; ``cov`` is the
    covariance of ``params`` (the fixed effects first).  The delta method's gradient is
    Richardson-extrapolated: the intervals carry no rounding of nested differences.

    >>> designs = {"x": ("contrast", np.array([[1.0, 1.0]]), np.array([[1.0, 0.0]]))}
    >>> e = average_effects(designs, np.array([0.0, 2.0]), np.eye(2) * 0.01, lambda b, x: x @ b,
    ...                     lambda b, x: np.ones(len(x)))
    >>> e.round(3).values.tolist()
    [[2.0, 0.1, 1.804, 2.196]]
    """
    from hlstudy.models.inference.satterthwaite import richardson_jacobian

    rows = {}
    for name, (kind, first, second) in designs.items():
        if kind == "contrast":
            def effect(values: np.ndarray, up=first, down=second) -> np.ndarray:
                return np.array([np.mean(expected(values, up) - expected(values, down))])
        else:
            def effect(values: np.ndarray, design=first, slope=second) -> np.ndarray:
                return np.array([np.mean(derivative(values, design) * (slope @ values[:slope.shape[1]]))])

        estimate = float(effect(params)[0])
        grad = richardson_jacobian(effect, params, 1e-3, 2)[0]
        se = float(np.sqrt(grad @ cov @ grad)) if np.all(np.isfinite(cov)) else float("nan")
        rows[name] = {"estimate": estimate, "se": se, "ci_low": estimate - Z_95 * se, "ci_high": estimate + Z_95 * se}
    frame = pd.DataFrame.from_dict(rows, orient="index", columns=["estimate", "se", "ci_low", "ci_high"])
    frame.index.name = "term"
    return frame


def random_part(model: ModelFrame, modes: tuple[np.ndarray, ...] | list[np.ndarray]) -> np.ndarray:
    """Z b of each row of ``model``: every grouping factor's modes (levels x q, in
    ``model.factors`` order) times its columns."""
    out = np.zeros(len(model.frame))
    for g, b in zip(model.factors, modes, strict=True):
        out += (g.block.z * b[g.block.codes]).sum(axis=1)
    return out


def counterfactual_designs(model: ModelFrame) -> dict[str, tuple[str, np.ndarray, np.ndarray]]:
    """Per average-marginal-effect coefficient of each main-effect term, for :func:`average_effects`:
    a factor level's ``("contrast", design of every row at the level, design at the reference)``,
    a numeric term's ``("slope", the observed design, its derivative in the term)`` - the design
    with the term at 1 minus at 0, exact for the terms linear in it.

    >>> import hlstudy as hl
    >>> from hlstudy.models.frame import model_frame
    >>> designs = counterfactual_designs(model_frame("score ~ case + (1 | rater_key)", hl.load_ratings()))
    >>> list(designs), designs["caseUppercase"][0], designs["caseUppercase"][1][:2].tolist()
    (['caseUppercase'], 'contrast', [[1.0, 1.0], [1.0, 1.0]])
    """
    frame = model.frame
    designs = {}
    fitted = set(zip(model.assign, model.x.columns, strict=True))  # (term, column): names alone may repeat
    for term in (t for t in model.formula.fixed if len(t) == 1):
        name, label = term[0], term_label(term)
        if name in model.levels:
            reference = model.levels[name][0]
            for level in model.levels[name][1:]:
                column = f"{label}{level}"
                if (label, column) in fitted:
                    key = column if column not in designs else f"{column} ({label})"
                    designs[key] = ("contrast", fixed_design(model, frame.assign(**{name: level})),
                                    fixed_design(model, frame.assign(**{name: reference})))
        else:
            designs[label] = ("slope", model.x.to_numpy(dtype=float),
                              fixed_design(model, frame.assign(**{name: 1.0}))
                              - fixed_design(model, frame.assign(**{name: 0.0})))
    return designs
