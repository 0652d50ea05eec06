"""Any linear mixed model in lme4's formula language: :func:`lmer` and its result,
:class:`LinearMixedFit`.

``hl.lmer("Reaction ~ Days + (Days | Subject)", sleepstudy)`` fits what
``lmerTest::lmer(Reaction ~ Days + (Days | Subject), sleepstudy)`` fits, with lme4's numbers:

* the model frame: rows with a missing value in any column the formula uses are dropped and
  counted (R's ``na.omit``); factors in treatment contrasts with R's column names
  (:func:`hlstudy.models.design.model_matrix`); a rank-deficient fixed part loses its
  aliased columns with a note naming them (lme4's ``rank deficient so dropping``);
* random terms in lme4's order (by number of levels, decreasing, when not already so) with
  lme4's theta: each term's lower-triangular relative covariance factor, column by column;
* the profiled REML criterion (or deviance) by penalised least squares
  (:mod:`hlstudy.models.pls`), minimised over theta within lme4's bounds (0 for the
  diagonal), from lme4's start (diagonal 1) by L-BFGS-B then polished by Nelder-Mead;
* lmerTest's Satterthwaite df for REML and ML fits alike: the Hessian of the deviance in
  (theta, sigma) and the Jacobian of Cov(beta), both by numDeriv's Richardson
  extrapolation, the Moore-Penrose inverse of the Hessian (eigenvalues above 1e-8);
* lme4's ``isSingular`` (a theta with lower bound 0 below 1e-4) and its gradient check.

References: Bates, Maechler, Bolker & Walker (2015), J Stat Softw 67(1); Kuznetsova,
Brockhoff & Christensen (2017), J Stat Softw 82(13).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import pandas as pd
from scipy import optimize, special  # t quantiles and tails without importing scipy.stats

from hlstudy.models.anova import AnovaTable, anova
from hlstudy.models.design import INTERCEPT, ModelError, is_factor, model_levels, model_matrix
from hlstudy.models.formula import Formula, RandomTerm, parse_formula
from hlstudy.models.inference import (
    satterthwaite_df,
    varpar_inference,
)
from hlstudy.models.kenward_roger import KenwardRoger, kenward_roger, kr_test
from hlstudy.models.pls import Block, Solution, System, first_block, solve
from hlstudy.provenance import Provenance, provenance_of
from hlstudy.results import Result, json_ready

#: lme4's ``isSingular`` tolerance: a theta with lower bound 0 below it is on the boundary.
SINGULAR_TOL = 1e-4
#: lme4's ``check.conv.grad`` tolerance on the gradient of the criterion at the optimum.
GRADIENT_TOL = 2e-3
#: Random effects outside the largest grouping factor the engine factors densely (k^3 per
#: evaluation): 3,000 take about a second; beyond that a sparse Cholesky is the right tool.
MAX_DENSE_EFFECTS = 3000
#: R's ``qr`` tolerance for a fixed-effect column that adds nothing to the ones before it.
RANK_TOL = 1e-7


@dataclass(frozen=True)
class TermLayout:
    """One lme4 random-effect term as fitted: its label, grouping factor (lme4's unique name
    for VarCorr, e.g. ``Subject.1``), columns, and its slice of theta."""

    term: RandomTerm
    name: str
    columns: tuple[str, ...]
    theta: slice
    levels: int

    @property
    def positions(self) -> list[tuple[int, int]]:
        """(row, column) of each theta entry in the term's factor, column by column (lme4's)."""
        q = len(self.columns)
        return [(i, j) for j in range(q) for i in range(j, q)]


@dataclass(frozen=True)
class GroupFactor:
    """One grouping factor with every random term on it (one :class:`~hlstudy.models.pls.Block`)."""

    name: str
    levels: tuple[str, ...]
    columns: tuple[str, ...]
    terms: tuple[tuple[RandomTerm, int], ...]   # each term on it and where its columns start
    block: Block


@dataclass(frozen=True)
class ModelFrame:
    """What :func:`lmer` fits: the formula, the rows used, y, X, and the random-effect layout."""

    formula: Formula
    frame: pd.DataFrame
    y: np.ndarray
    x: pd.DataFrame
    levels: dict[str, list[str]]
    layout: tuple[TermLayout, ...]
    factors: tuple[GroupFactor, ...]
    n_theta: int
    dropped_rows: int
    aliased: tuple[str, ...]
    assign: tuple[str, ...] = ()   # the term (R's label; "(Intercept)") of each column of x

    @property
    def lower(self) -> np.ndarray:
        """lme4's lower bounds of theta: 0 on each factor's diagonal, -inf elsewhere."""
        out = np.full(self.n_theta, -np.inf)
        for t in self.layout:
            for index, (i, j) in zip(range(t.theta.start, t.theta.stop), t.positions, strict=True):
                if i == j:
                    out[index] = 0.0
        return out


def term_covariance(term: TermLayout, theta: np.ndarray) -> np.ndarray:
    """Lambda Lambda' of one random term at ``theta`` (its columns' covariance, relative to sigma^2
    for a linear model, absolute for a model without a residual scale).

    >>> d = pd.DataFrame({"y": [1.0, 2, 3, 4, 5, 7], "g": list("aabbcc")})
    >>> term_covariance(model_frame("y ~ 1 + (1 | g)", d).layout[0], np.array([0.5])).tolist()
    [[0.25]]
    """
    q = len(term.columns)
    lam = np.zeros((q, q))
    for value, (i, j) in zip(theta[term.theta], term.positions, strict=True):
        lam[i, j] = value
    return lam @ lam.T


def fixed_design(model: ModelFrame, data: pd.DataFrame) -> np.ndarray:
    """The fixed-effect design of new data with the fit's coding, columns as fitted (a missing
    column or an unseen factor level is an error)."""
    fixed_vars = {v for t in model.formula.fixed for v in t}
    missing = [v for v in fixed_vars if v not in data.columns]
    if missing:
        raise ModelError(f"newdata has no column {', '.join(map(repr, missing))} (used by the fixed effects)")
    for name in fixed_vars & set(model.levels):
        unseen = set(data[name].dropna().astype(str)) - set(model.levels[name])
        if unseen:
            raise ModelError(f"newdata's {name!r} has level(s) {sorted(unseen)} the model was not fitted to")
    x = model_matrix(data, model.formula.fixed, model.formula.intercept, model.levels)
    return x.reindex(columns=list(model.x.columns), fill_value=0.0).to_numpy(dtype=float)


def varcorr_frame(layout: tuple[TermLayout, ...], covariance, residual_sd: float | None = None) -> pd.DataFrame:
    """R's ``as.data.frame(VarCorr(m))`` from each term's covariance matrix (``covariance(term)``):
    per term its variances, then its covariances (``sdcor``: SDs and correlations), then the
    residual when there is one.

    >>> d = pd.DataFrame({"y": [1.0, 2, 3, 4, 5, 7], "g": list("aabbcc")})
    >>> varcorr_frame(model_frame("y ~ 1 + (1 | g)", d).layout, lambda t: np.eye(1) * 4.0, 1.0).sdcor.tolist()
    [2.0, 1.0]
    """
    rows = []
    for term in layout:
        cov = covariance(term)
        sd = np.sqrt(np.diag(cov))
        for i, name in enumerate(term.columns):
            rows.append((term.name, name, None, cov[i, i], sd[i]))
        for i in range(len(term.columns)):
            for j in range(i + 1, len(term.columns)):
                corr = cov[i, j] / (sd[i] * sd[j]) if sd[i] > 0 and sd[j] > 0 else np.nan
                rows.append((term.name, term.columns[i], term.columns[j], cov[i, j], corr))
    if residual_sd is not None:
        rows.append(("Residual", None, None, residual_sd**2, residual_sd))
    return pd.DataFrame(rows, columns=["grp", "var1", "var2", "vcov", "sdcor"])


def _group_codes(frame: pd.DataFrame, group: tuple[str, ...]) -> tuple[np.ndarray, tuple[str, ...]]:
    """Each row's level of a grouping factor (an interaction ``a:b`` of several columns), levels
    sorted as R's ``factor`` sorts them (numbers as numbers)."""
    if len(group) == 1:
        codes, uniques = pd.factorize(frame[group[0]], sort=True)
        return codes, tuple(str(u) for u in uniques)
    keys = pd.MultiIndex.from_frame(frame[list(group)].astype(str) if any(
        is_factor(frame[g]) for g in group) else frame[list(group)])
    codes, uniques = pd.factorize(keys, sort=True)
    return codes, tuple(":".join(str(v) for v in u) for u in uniques)


def _independent_columns(x: np.ndarray) -> list[int]:
    """The columns R's pivoted ``qr`` keeps: each whose part orthogonal to the kept ones before
    it is more than :data:`RANK_TOL` of its length."""
    kept: list[int] = []
    basis = np.zeros((x.shape[0], 0))
    for j in range(x.shape[1]):
        col = x[:, j]
        norm = np.linalg.norm(col)
        if norm == 0:
            continue
        resid = col - basis @ (basis.T @ col)
        resid = resid - basis @ (basis.T @ resid)   # a second pass keeps it orthogonal
        if np.linalg.norm(resid) > RANK_TOL * norm:
            kept.append(j)
            basis = np.column_stack([basis, resid / np.linalg.norm(resid)])
    return kept


def _unique_names(names: list[str]) -> list[str]:
    """R's ``make.unique``: ``g, g`` -> ``g, g.1``."""
    seen: dict[str, int] = {}
    out = []
    for name in names:
        if name in seen:
            seen[name] += 1
            out.append(f"{name}.{seen[name]}")
        else:
            seen[name] = 0
            out.append(name)
    return out


def model_frame(formula: str | Formula, data: pd.DataFrame, *, gaussian: bool = True) -> ModelFrame:
    """The rows, response, fixed design and random-effect layout :func:`lmer` fits.

    ``gaussian=False`` (the Laplace-fitted families, :mod:`hlstudy.models.glmm`) leaves the
    response to the family (``y`` is NaN; the response is ``frame[formula.response]``) and
    skips the checks that only a residual variance needs.

    >>> d = pd.DataFrame({"y": [1.0, 2, 3, 4, 5, 7], "x": [0, 1, 2, 0, 1, None], "g": list("aabbcc")})
    >>> mf = model_frame("y ~ x + (1 | g)", d)
    >>> mf.dropped_rows, list(mf.x.columns), mf.layout[0].levels
    (1, ['(Intercept)', 'x'], 3)
    """
    f = formula if isinstance(formula, Formula) else parse_formula(formula)
    if not isinstance(data, pd.DataFrame):
        raise ModelError(f"the data must be a pandas DataFrame, not {type(data).__name__}")
    repeated = sorted({str(c) for c in data.columns[data.columns.duplicated()]})
    if repeated:
        raise ModelError(f"the data have more than one column named {', '.join(map(repr, repeated))}: rename them")
    missing = [v for v in f.variables if v not in data.columns]
    if missing:
        raise ModelError(f"{f.text!r} uses {', '.join(map(repr, missing))}: no such column in the data "
                         f"(columns: {', '.join(map(str, data.columns))})")
    frame = data[list(f.variables)]
    incomplete = frame.isna().any(axis=1).to_numpy()
    frame = frame.loc[~incomplete]
    if frame.empty:
        raise ModelError(f"no row has a value in every column {f.text!r} uses")
    response = frame[f.response]
    if not gaussian:
        y = np.full(len(frame), np.nan)
    elif is_factor(response):
        raise ModelError(f"the response {f.response!r} is not numeric (dtype {response.dtype}); "
                         "a linear mixed model needs numbers")
    if gaussian:
        y = response.to_numpy(dtype=float)
        if not np.isfinite(y).all():
            raise ModelError(f"the response {f.response!r} has infinite values in row(s) "
                             f"{list(frame.index[~np.isfinite(y)][:5])}")
        if np.ptp(y) == 0:
            raise ModelError(f"every value of the response {f.response!r} is {y[0]:g}: there is no variation to model")
    for name in f.variables[1:]:
        values = frame[name]
        if not is_factor(values) and not np.isfinite(values.to_numpy(dtype=float)).all():
            rows = list(frame.index[~np.isfinite(values.to_numpy(dtype=float))][:5])
            raise ModelError(f"the column {name!r} has infinite values in row(s) {rows}: a model needs finite numbers")
    groups = {g for r in f.random for g in r.group}
    used = [v for v in f.variables[1:] if v not in groups or any(v in t for r in f.random for t in r.terms)
            or any(v in t for t in f.fixed)]
    levels = model_levels(frame, used)
    for term in f.fixed:
        for name in term:
            if name in levels and len(levels[name]) < 2:
                raise ModelError(f"the factor {name!r} has one level only ({levels[name][0]!r}) in the rows used: "
                                 "contrasts need at least 2; drop it from the formula")
    # each term's columns coded as part of the whole model, so that each column's term is known
    parts = [model_matrix(frame, (term,), f.intercept, levels, present=f.fixed) for term in f.fixed]
    columns = ([pd.DataFrame({INTERCEPT: np.ones(len(frame))}, index=frame.index)] if f.intercept else []) + parts
    x_full = pd.concat(columns, axis=1) if columns else pd.DataFrame(index=frame.index)
    assign_full = ([INTERCEPT] if f.intercept else []) + [
        ":".join(term) for term, part in zip(f.fixed, parts, strict=True) for _ in part.columns]
    kept = _independent_columns(x_full.to_numpy())
    aliased = tuple(c for j, c in enumerate(x_full.columns) if j not in kept)
    x = x_full.iloc[:, kept]
    n = len(frame)
    if not f.random:
        raise ModelError(f"{f.text!r} has no random-effect term such as (1 | group): fit it with a linear model")
    # each term's grouping factor and columns
    raw = []
    for term in f.random:
        codes, labels = _group_codes(frame, term.group)
        if len(labels) < 2:
            raise ModelError(f"the grouping factor {term.group_name!r} of {term.label} has "
                             f"{len(labels)} level in the rows used: a random effect needs at least 2")
        if len(labels) >= n:
            raise ModelError(f"the grouping factor {term.group_name!r} of {term.label} has {len(labels)} levels for "
                             f"{n} observations: each level needs more than one, or the random effect cannot be "
                             "told from the residual")
        if gaussian and pd.Series(y).groupby(codes).nunique().max() <= 1:
            raise ModelError(f"the response {f.response!r} is constant within every level of {term.group_name!r}: "
                             "nothing is left for the residual variance (lme4 fits it with a residual SD near 0 and "
                             "warnings); model the level means without this grouping, or check the data")
        z = model_matrix(frame, term.terms, term.intercept, levels)
        if gaussian and len(labels) * z.shape[1] >= n:
            raise ModelError(f"{term.label} has {len(labels) * z.shape[1]} random effects for {n} observations: "
                             "the variance parameters and the residual variance cannot be told apart; simplify it")
        raw.append((term, codes, labels, z))
    counts = [len(r[2]) for r in raw]
    order = list(range(len(raw)))
    if any(b > a for a, b in zip(counts, counts[1:], strict=False)):
        order = sorted(order, key=lambda i: counts[i])[::-1]   # lme4's rev(order(nlevels))
    raw = [raw[i] for i in order]
    names = _unique_names([r[0].group_name for r in raw])
    layout, at = [], 0
    for (term, _codes, labels, z), name in zip(raw, names, strict=True):
        q = z.shape[1]
        size = q * (q + 1) // 2
        layout.append(TermLayout(term, name, tuple(z.columns), slice(at, at + size), len(labels)))
        at += size
    factors = []
    for group in dict.fromkeys(r[0].group_name for r in raw):
        members = [(r, t) for r, t in zip(raw, layout, strict=True) if r[0].group_name == group]
        q = sum(r[3].shape[1] for r, _ in members)
        template = np.full((q, q), -1)
        offsets, start = [], 0
        for (term, _codes, _labels, z), t in members:
            for index, (i, j) in zip(range(t.theta.start, t.theta.stop), t.positions, strict=True):
                template[start + i, start + j] = index
            offsets.append((term, start))
            start += z.shape[1]
        codes, labels = members[0][0][1], members[0][0][2]
        z_all = np.column_stack([r[3].to_numpy(dtype=float) for r, _ in members])
        columns = tuple(c for r, _ in members for c in r[3].columns)
        factors.append(GroupFactor(group, labels, columns, tuple(offsets),
                                   Block(codes.astype(np.int64), len(labels), z_all, template)))
    sizes = sorted((g.block.levels * g.block.q for g in factors), reverse=True)
    if sum(sizes[1:]) > MAX_DENSE_EFFECTS:
        raise ModelError(f"{f.text!r} has {sum(sizes[1:]):,} random effects outside its largest grouping factor; "
                         f"hlstudy's engine factors those densely and stops at {MAX_DENSE_EFFECTS:,} (it would take "
                         "minutes per evaluation): lme4's sparse Cholesky is the tool for this design")
    return ModelFrame(f, frame, y, x, levels, tuple(layout), tuple(factors), at, int(incomplete.sum()), aliased,
                      tuple(assign_full[j] for j in kept))


def _criterion(s: Solution, n: int, p: int, reml: bool) -> float:
    if reml:
        dof = n - p
        return s.logdet_random + s.logdet_fixed + dof * (1 + np.log(2 * np.pi * s.pwrss / dof))
    return s.logdet_random + n * (1 + np.log(2 * np.pi * s.pwrss / n))


class _Evaluator:
    """The criterion and the (theta, sigma) deviance of one system, each theta solved once."""

    def __init__(self, system: System, reml: bool) -> None:
        self.system, self.reml = system, reml
        self.cache: dict[bytes, Solution] = {}

    def solution(self, theta: np.ndarray) -> Solution:
        key = np.asarray(theta, dtype=float).tobytes()
        if key not in self.cache:
            if len(self.cache) > 4096:
                self.cache.clear()
            self.cache[key] = solve(self.system, np.asarray(theta, dtype=float))
        return self.cache[key]

    def criterion(self, theta: np.ndarray) -> float:
        try:
            return _criterion(self.solution(theta), self.system.n, self.system.p, self.reml)
        except np.linalg.LinAlgError:
            return np.inf   # far out in theta the system loses precision; never the optimum

    def deviance(self, varpar: np.ndarray) -> float:
        """lmerTest's ``devfun_vp``: the deviance at (theta, sigma), not profiled."""
        s = self.solution(varpar[:-1])
        sigma2 = float(varpar[-1]) ** 2
        n, p = self.system.n, self.system.p
        dev = s.logdet_random + s.pwrss / sigma2 + n * np.log(2 * np.pi * sigma2)
        if self.reml:
            dev += s.logdet_fixed - p * np.log(2 * np.pi * sigma2)
        return float(dev)

    def cov_beta(self, varpar: np.ndarray) -> np.ndarray:
        return float(varpar[-1]) ** 2 * self.solution(varpar[:-1]).rx_inv


def _central_gradient(f, x: np.ndarray) -> np.ndarray:
    h = 1e-6 * np.maximum(np.abs(x), 1e-2)
    g = np.empty(len(x))
    for i in range(len(x)):
        e = np.zeros(len(x))
        e[i] = h[i]
        g[i] = (f(x + e) - f(x - e)) / (2 * h[i])
    return g


def _optimise(ev: _Evaluator, lower: np.ndarray, start: np.ndarray) -> tuple[np.ndarray, float, int]:
    """The theta minimising the criterion: L-BFGS-B from ``start``, then bounded Nelder-Mead
    from its optimum (the better of the two); also the number of criterion evaluations."""
    bounds = [(None if not np.isfinite(lo) else lo, None) for lo in lower]
    before = len(ev.cache)
    first = optimize.minimize(ev.criterion, start, method="L-BFGS-B", bounds=bounds,
                              jac=lambda t: _central_gradient(ev.criterion, t),
                              options={"ftol": 1e-15, "gtol": 1e-9, "maxiter": 2000})
    x1 = np.maximum(first.x, lower)
    polish = optimize.minimize(ev.criterion, x1, method="Nelder-Mead", bounds=bounds,
                               options={"xatol": 1e-9, "fatol": 1e-11, "maxiter": 400 * len(start),
                                        "initial_simplex": _simplex(x1)})
    best = min([(ev.criterion(x1), x1), (float(polish.fun), np.maximum(polish.x, lower))], key=lambda r: r[0])
    return best[1], best[0], len(ev.cache) - before


def _simplex(x: np.ndarray) -> np.ndarray:
    """A small simplex about ``x``, each vertex a step up one coordinate (inside the bounds)."""
    step = 1e-3 * np.maximum(np.abs(x), 1e-2)
    out = [x]
    for i in range(len(x)):
        v = x.copy()
        v[i] = x[i] + step[i]
        out.append(v)
    return np.array(out)


def lmer(formula: str, data: pd.DataFrame, *, reml: bool = True, inference: bool = True) -> LinearMixedFit:
    """Fit a linear mixed model written in lme4's formula language (R: ``lmerTest::lmer``).

    Parameters
    ----------
    formula : str
        ``response ~ fixed terms + (expr | group) + ...``: fixed terms with ``+ * : / ^``,
        ``0 +`` / ``- 1`` for no intercept; random terms ``(1 | g)``, ``(x | g)`` and ``(1 + x | g)``
        (correlated), ``(0 + x | g)``, ``(x || g)`` (uncorrelated), ``(1 | a/b)`` (nested),
        ``(1 | a:b)``; one grouping factor or several, crossed or nested
        (:mod:`hlstudy.models.formula`).
    data : DataFrame
        One row per observation; numeric columns enter as numbers, any other as a factor
        (levels sorted, or an ordered Categorical's order).
    reml : bool
        REML (default) or maximum likelihood.
    inference : bool
        False leaves out Satterthwaite's df (NaN; the derivatives of the deviance are most of a
        small fit's time): for the refits of a simulation or a bootstrap.

    Returns
    -------
    LinearMixedFit
        ``.fixed`` (Satterthwaite t tests), ``.varcorr``, ``.ranef``, ``.fitted``, ``.predict``,
        ``.loglik``, ``.aic``, ``.bic``, ``.singular``, ``.summary()``, ``.to_dict()``.

    Raises
    ------
    ModelError
        A formula error (with its position), a missing column, a non-numeric response, a
        grouping factor with one level, more random effects than observations.

    Examples
    --------
    >>> import hlstudy as hl
    >>> m = hl.lmer("score ~ case + (1 | rater_key) + (1 | char_id)", hl.load_ratings())
    >>> m.fixed.loc["caseUppercase", ["estimate", "df"]].round(3).tolist()
    [1.035, 50.0]
    """
    mf = model_frame(formula, data)
    x = mf.x.to_numpy(dtype=float)
    system = System.build(mf.y, x, [g.block for g in mf.factors])
    ev = _Evaluator(system, reml)
    lower = mf.lower
    start = np.where(lower == 0, 1.0, 0.0)
    theta, criterion, evaluations = _optimise(ev, lower, start)
    sol = solve(system, theta, effects=True)
    n, p = system.n, system.p
    sigma = float(np.sqrt(sol.pwrss / (n - p if reml else n)))
    gradient = _central_gradient(ev.criterion, theta)
    varpar = np.append(theta, sigma)
    cov_beta = sigma**2 * sol.rx_inv
    if inference:
        hessian, cov_varpar, flat, jacobian = varpar_inference(ev.deviance, ev.cov_beta, varpar)
        df = satterthwaite_df(np.eye(p), cov_beta, jacobian, cov_varpar)
    else:
        hessian = cov_varpar = jacobian = None
        flat, df = 0, np.full(p, np.nan)
    return LinearMixedFit(
        model=mf, reml=reml, theta=theta, sigma=sigma, beta=sol.beta, cov_beta=cov_beta, df=df,
        criterion=float(criterion), solution=sol, gradient=gradient, hessian=hessian, flat_directions=flat,
        evaluations=evaluations, provenance=provenance_of(data), jacobian=jacobian, cov_varpar=cov_varpar)


@dataclass(frozen=True)
class LinearMixedFit(Result):
    """A linear mixed model fitted by :func:`lmer`.

    Attributes
    ----------
    fixed : DataFrame
        One row per coefficient (R's names): ``estimate``, ``se``, ``df`` (Satterthwaite),
        ``t``, ``p``, ``ci_low``, ``ci_high`` (95 %, t with those df).
    varcorr : DataFrame
        R's ``as.data.frame(VarCorr(m))``: ``grp``, ``var1``, ``var2``, ``vcov``, ``sdcor``.
    ranef : DataFrame
        R's ``as.data.frame(ranef(m, condVar = TRUE))``: ``grpvar``, ``term``, ``grp``,
        ``condval``, ``condsd``.
    criterion : float
        The REML criterion (ML: the deviance) at the optimum.
    """

    model: ModelFrame = field(repr=False)
    reml: bool
    theta: np.ndarray
    sigma: float
    beta: np.ndarray
    cov_beta: np.ndarray
    df: np.ndarray
    criterion: float
    solution: Solution = field(repr=False)
    gradient: np.ndarray = field(repr=False)
    hessian: np.ndarray = field(repr=False)
    flat_directions: int = 0
    evaluations: int = 0
    provenance: Provenance = Provenance()
    jacobian: np.ndarray = field(default=None, repr=False)     # d vec Cov(beta) / d (theta, sigma)
    cov_varpar: np.ndarray = field(default=None, repr=False)   # lmerTest's 2 H^+

    # --- counts and criteria -------------------------------------------------------------
    @property
    def formula(self) -> str:
        """The formula as given."""
        return self.model.formula.text

    @property
    def nobs(self) -> int:
        """Observations used (after dropping incomplete rows)."""
        return int(len(self.model.y))

    @property
    def ngroups(self) -> dict[str, int]:
        """Levels of each grouping factor (lme4's ``ngrps``)."""
        return {g.name: len(g.levels) for g in self.model.factors}

    @property
    def n_parameters(self) -> int:
        """Fixed effects, theta and sigma (the df of ``logLik``)."""
        return int(len(self.beta) + len(self.theta) + 1)

    @property
    def loglik(self) -> float:
        """The log-likelihood (REML fits: the REML log-likelihood, as lme4's ``logLik``)."""
        return -self.criterion / 2

    @property
    def aic(self) -> float:
        """Akaike's criterion, -2 logLik + 2 parameters."""
        return self.criterion + 2 * self.n_parameters

    @property
    def bic(self) -> float:
        """Schwarz's criterion, -2 logLik + log(n) parameters."""
        return self.criterion + np.log(self.nobs) * self.n_parameters

    @property
    def singular(self) -> bool:
        """lme4's ``isSingular``: a theta with lower bound 0 below 1e-4 (a variance at zero or a
        correlation at +-1)."""
        lower = self.model.lower
        return bool(np.any(self.theta[lower == 0] < SINGULAR_TOL))

    @property
    def converged(self) -> bool:
        """The criterion's gradient at the optimum within lme4's tolerance (2e-3), a component at
        its bound excepted where it points outwards."""
        g = self.gradient.copy()
        at_bound = (self.model.lower == 0) & (self.theta <= 0) & (g > 0)
        g[at_bound] = 0.0
        return bool(np.all(np.abs(g) < GRADIENT_TOL))

    # --- tables ----------------------------------------------------------------------------
    @property
    def fixed(self) -> pd.DataFrame:
        """Fixed effects with Satterthwaite t tests (lmerTest's ``summary``) and 95 % CIs."""
        return self.fixed_effects()

    def fixed_effects(self, ddf: str = "satterthwaite") -> pd.DataFrame:
        """Fixed effects with t tests and 95 % CIs: ``ddf="satterthwaite"`` (lmerTest's default) or
        ``"kenward-roger"`` (pbkrtest's adjusted covariance, so the SEs change too, and its df;
        REML fits of at most 5,000 observations, :mod:`hlstudy.models.kenward_roger`)."""
        se = np.sqrt(np.diag(self.covariance(ddf)))
        df = self.df if ddf == "satterthwaite" else self.contrast_df(np.eye(len(self.beta)), ddf)
        t = self.beta / se
        half = special.stdtrit(df, 0.975) * se
        return pd.DataFrame({"estimate": self.beta, "se": se, "df": df, "t": t,
                             "p": 2 * special.stdtr(df, -np.abs(t)),
                             "ci_low": self.beta - half, "ci_high": self.beta + half},
                            index=pd.Index(self.model.x.columns, name="term"))

    def anova(self, type: int = 3, ddf: str = "satterthwaite") -> AnovaTable:  # noqa: A002 - R's name
        """F tests of the fixed terms (lmerTest's ``anova(m, type = 3)``), as :func:`hlstudy.models.anova.anova`."""
        return anova(self, type=type, ddf=ddf)

    def covariance(self, ddf: str = "satterthwaite") -> np.ndarray:
        """Cov(beta): the fit's (``"satterthwaite"``) or pbkrtest's adjusted one (``"kenward-roger"``)."""
        if ddf == "satterthwaite":
            return self.cov_beta
        if ddf == "kenward-roger":
            return self.kenward_roger().phi_a
        raise ModelError(f"unknown ddf {ddf!r}: choose 'satterthwaite' or 'kenward-roger'")

    def contrast_df(self, contrasts: np.ndarray, ddf: str = "satterthwaite") -> np.ndarray:
        """The df of each linear function l'beta (a row of ``contrasts``) by ``ddf``'s method."""
        if ddf == "satterthwaite":
            return satterthwaite_df(contrasts, self.cov_beta, self.jacobian, self.cov_varpar)
        if ddf != "kenward-roger":
            raise ModelError(f"unknown ddf {ddf!r}: choose 'satterthwaite' or 'kenward-roger'")
        kr = self.kenward_roger()
        return np.array([kr_test(kr, row, self.beta)["den_df"] for row in contrasts])

    def kenward_roger(self) -> KenwardRoger:
        """pbkrtest's adjusted covariance of the fixed effects and the parts of its df
        (:mod:`hlstudy.models.kenward_roger`; REML fits of at most 5,000 observations), computed
        once per fit."""
        return self._kenward_roger

    @cached_property
    def _kenward_roger(self) -> KenwardRoger:
        if not self.reml:
            raise ModelError("Kenward-Roger's method is defined for REML fits: fit with reml=True (or use "
                             "Satterthwaite's df, which lmerTest gives for ML fits too)")
        matrices, gamma = [], []
        for term in self.model.layout:
            factor = next(g for g in self.model.factors if g.name == term.term.group_name)
            start = dict((id(t), s) for t, s in factor.terms)[id(term.term)]
            z = factor.block.z[:, start:start + len(term.columns)]
            same = factor.block.codes[:, None] == factor.block.codes[None, :]
            cov = self.term_covariance(term)
            for i, j in term.positions:   # dV / d(covariance i, j) of the term, then the residual's
                outer = np.outer(z[:, i], z[:, j])
                matrices.append(same * (outer if i == j else outer + outer.T))
                gamma.append(cov[i, j])
        matrices.append(np.eye(self.nobs))
        gamma.append(self.sigma**2)
        return kenward_roger(self.model.x.to_numpy(dtype=float), self.cov_beta, matrices, np.array(gamma))

    def term_covariance(self, term: TermLayout) -> np.ndarray:
        """sigma^2 Lambda Lambda' of one random term (its columns' covariance matrix)."""
        return self.sigma**2 * term_covariance(term, self.theta)

    @property
    def varcorr(self) -> pd.DataFrame:
        """R's ``as.data.frame(VarCorr(m))``: per term its variances, then its covariances
        (``sdcor``: SDs and correlations), then the residual."""
        return varcorr_frame(self.model.layout, self.term_covariance, residual_sd=self.sigma)

    def _dense_offsets(self) -> list[int | None]:
        """Where each grouping factor's spherical effects start in ``solution.u_dense`` (None for the
        block the engine eliminated level by level, whose effects are ``solution.u_first``)."""
        first = first_block([g.block for g in self.model.factors])
        out, at = [], 0
        for i, g in enumerate(self.model.factors):
            out.append(None if i == first else at)
            at += 0 if i == first else g.block.levels * g.block.q
        return out

    def _modes(self) -> list[np.ndarray]:
        """Conditional modes b (levels x q) of each grouping factor, in ``model.factors`` order."""
        out = []
        for g, at in zip(self.model.factors, self._dense_offsets(), strict=True):
            n_levels, q = g.block.levels, g.block.q
            u = (self.solution.u_first if at is None
                 else self.solution.u_dense[at:at + n_levels * q].reshape(n_levels, q))
            out.append(u @ g.block.factor(self.theta).T)
        return out

    def _mode_variances(self) -> list[np.ndarray]:
        """Conditional covariances (levels x q x q) of each grouping factor's modes."""
        out = []
        for g, at in zip(self.model.factors, self._dense_offsets(), strict=True):
            n_levels, q = g.block.levels, g.block.q
            if at is None:
                var_u = self.solution.var_first
            else:
                full = self.solution.var_dense
                var_u = np.stack([full[at + level * q:at + (level + 1) * q, at + level * q:at + (level + 1) * q]
                                  for level in range(n_levels)])
            lam = g.block.factor(self.theta)
            out.append(self.sigma**2 * np.einsum("ab,lbc,dc->lad", lam, var_u, lam))
        return out

    @property
    def ranef(self) -> pd.DataFrame:
        """Conditional modes and their conditional SDs (given the fixed effects, as lme4's
        ``condVar``), one row per grouping factor, term column and level."""
        frames = []
        for g, modes, variances in zip(self.model.factors, self._modes(), self._mode_variances(), strict=True):
            for j, column in enumerate(g.columns):
                frames.append(pd.DataFrame({"grpvar": g.name, "term": column, "grp": list(g.levels),
                                            "condval": modes[:, j], "condsd": np.sqrt(variances[:, j, j])}))
        return pd.concat(frames, ignore_index=True)

    @property
    def fitted(self) -> np.ndarray:
        """X beta + Z b for each observation used."""
        out = self.model.x.to_numpy(dtype=float) @ self.beta
        for g, modes in zip(self.model.factors, self._modes(), strict=True):
            out = out + (g.block.z * modes[g.block.codes]).sum(axis=1)
        return out

    @property
    def residuals(self) -> np.ndarray:
        """y minus the fitted values."""
        return self.model.y - self.fitted

    def predict(self, newdata: pd.DataFrame | None = None, re_form: str | None = None) -> np.ndarray:
        """Predictions for ``newdata`` (default: the data fitted).

        ``re_form``: None for every random term (lme4's default), ``"NA"`` or ``"~0"`` for the
        population level, or a formula of some of the model's random terms
        (``"~(1 | rater)"``).  A level not seen in the fit gets no random effect (lme4's
        ``allow.new.levels = TRUE``); a fixed factor's unseen level is an error.
        """
        data = self.model.frame if newdata is None else newdata
        out = fixed_design(self.model, data) @ self.beta
        for g, modes, chosen in zip(self.model.factors, self._modes(), self._terms_in(re_form), strict=True):
            if not chosen:
                continue
            group = next(t for t, _ in g.terms).group
            absent = [c for c in group if c not in data.columns]
            if absent:
                raise ModelError(f"newdata has no column {', '.join(map(repr, absent))} (grouping factor {g.name!r})")
            keys = (data[group[0]].astype(str) if len(group) == 1 else
                    data[list(group)].astype(str).agg(":".join, axis=1))
            index = pd.Index(g.levels).get_indexer(keys.to_numpy())
            for term, start in g.terms:
                if (term.terms, term.intercept) not in chosen:
                    continue
                z = model_matrix(data, term.terms, term.intercept, self.model.levels).to_numpy(dtype=float)
                b = np.where(index[:, None] >= 0, modes[np.maximum(index, 0), start:start + z.shape[1]], 0.0)
                out = out + (z * b).sum(axis=1)
        return out

    def _terms_in(self, re_form: str | None) -> list[set]:
        everything = [{(t.terms, t.intercept) for t, _ in g.terms} for g in self.model.factors]
        if re_form is None:
            return everything
        text = str(re_form).strip()
        if text in ("NA", "~0", "~ 0", "0"):
            return [set() for _ in self.model.factors]
        wanted = parse_formula("response " + (text if text.startswith("~") else "~ " + text)).random
        chosen = [set() for _ in self.model.factors]
        names = [g.name for g in self.model.factors]
        for term in wanted:
            if term.group_name not in names or (term.terms, term.intercept) not in everything[
                    names.index(term.group_name)]:
                raise ModelError(f"re_form's {term.label} is not a random term of {self.formula!r}")
            chosen[names.index(term.group_name)].add((term.terms, term.intercept))
        return chosen

    def simulate(self, rng: np.random.Generator) -> np.ndarray:
        """One response drawn from the fitted model (lme4's ``simulate``): X beta, random effects
        from their fitted covariances, residuals from the fitted sigma, for the rows fitted."""
        y = self.model.x.to_numpy(dtype=float) @ self.beta
        for g in self.model.factors:
            b = self.sigma * rng.standard_normal((g.block.levels, g.block.q)) @ g.block.factor(self.theta).T
            y = y + (g.block.z * b[g.block.codes]).sum(axis=1)
        return y + rng.normal(0.0, self.sigma, len(y))

    # --- reporting -------------------------------------------------------------------------
    def notes(self) -> list[str]:
        """What a reader must know about this fit: dropped rows and columns, a singular fit, a
        doubtful optimum."""
        out = []
        if self.model.dropped_rows:
            out.append(f"{self.model.dropped_rows} observation(s) deleted due to missingness")
        if self.model.aliased:
            out.append(f"fixed-effect model matrix is rank deficient so dropping {len(self.model.aliased)} "
                       f"column(s) / coefficient(s): {', '.join(self.model.aliased)}")
        if self.singular:
            out.append("boundary (singular) fit: a variance is zero or a correlation is +-1 (see lme4's "
                       "?isSingular); simplify the random effects")
        if not self.converged:
            out.append(f"the criterion's gradient at the optimum is {np.max(np.abs(self.gradient)):.2g} "
                       f"(lme4's tolerance {GRADIENT_TOL:g}): the optimum is doubtful")
        if self.flat_directions and not self.singular:
            out.append(f"the deviance's Hessian has {self.flat_directions} eigenvalue(s) close to zero "
                       "(lmerTest: the model may not have converged)")
        return out

    def to_dict(self) -> dict:
        """The fit as a JSON-ready dict."""
        fixed = {str(k): {c: float(v) for c, v in row.items()} for k, row in self.fixed.iterrows()}
        varcorr = [{"grp": r.grp, "var1": r.var1, "var2": r.var2, "vcov": float(r.vcov),
                    "sdcor": None if pd.isna(r.sdcor) else float(r.sdcor)} for r in self.varcorr.itertuples()]
        return json_ready({
            "formula": self.formula, "method": "REML" if self.reml else "ML",
            "inference": "Satterthwaite df (lmerTest)", "fixed": fixed, "varcorr": varcorr,
            "criterion": self.criterion, "loglik": self.loglik, "aic": self.aic, "bic": self.bic,
            "nobs": self.nobs, "ngroups": self.ngroups, "dropped_rows": self.model.dropped_rows,
            "aliased": list(self.model.aliased), "theta": self.theta.tolist(), "sigma": self.sigma,
            "singular": self.singular, "converged": self.converged,
            "max_abs_gradient": float(np.max(np.abs(self.gradient))) if len(self.gradient) else 0.0,
            "notes": self.notes(), "simulated": self.provenance.simulated,
        })

    def summary(self, ddf: str = "satterthwaite") -> str:
        """The fit as text, laid out like lmerTest's ``summary()`` (``ddf``: see :meth:`fixed_effects`)."""
        method = "REML" if self.reml else "maximum likelihood"
        tests = "Satterthwaite's" if ddf == "satterthwaite" else "Kenward-Roger's"
        lines = [f"Linear mixed model fit by {method}. t-tests use {tests} method [lmerModLmerTest]",
                 f"Formula: {self.formula}", ""]
        if self.provenance.simulated:
            lines[1:1] = ["SIMULATED DATA: these ratings come from hlstudy's simulator, not from raters"]
        if self.reml:
            lines.append(f"REML criterion at convergence: {self.criterion:.1f}")
        else:
            lines += [f"{'AIC':>9} {'BIC':>9} {'logLik':>9} {'deviance':>9} {'df.resid':>9}",
                      f"{self.aic:>9.1f} {self.bic:>9.1f} {self.loglik:>9.1f} {self.criterion:>9.1f} "
                      f"{self.nobs - self.n_parameters:>9d}"]
        r = self.residuals / self.sigma
        quantiles = np.quantile(r, [0, 0.25, 0.5, 0.75, 1])
        lines += ["", "Scaled residuals:", "     Min       1Q   Median       3Q      Max",
                  " ".join(f"{v:>8.4f}" for v in quantiles), "", "Random effects:"]
        vc = self.varcorr
        width = max([len("Groups"), *(len(str(g)) for g in vc["grp"])])
        name_width = max([len("Name"), *(len(str(v)) for v in vc["var1"].dropna())])
        lines.append(f" {'Groups':<{width}} {'Name':<{name_width}} {'Variance':>10} {'Std.Dev.':>9}  Corr")
        for term in self.model.layout:
            cov = self.term_covariance(term)
            sd = np.sqrt(np.diag(cov))
            for i, column in enumerate(term.columns):
                corr = " ".join(f"{cov[i, j] / (sd[i] * sd[j]):>5.2f}" if sd[i] > 0 and sd[j] > 0 else "  NaN"
                                for j in range(i))
                lines.append(f" {term.name if i == 0 else '':<{width}} {column:<{name_width}} {cov[i, i]:>10.4g} "
                             f"{sd[i]:>9.4g}  {corr}".rstrip())
        lines.append(f" {'Residual':<{width}} {'':<{name_width}} {self.sigma**2:>10.4g} {self.sigma:>9.4g}")
        groups = ", ".join(f"{g}, {n}" for g, n in self.ngroups.items())
        lines.append(f"Number of obs: {self.nobs}, groups:  {groups}")
        lines += ["", "Fixed effects:"]
        fixed = self.fixed_effects(ddf)
        term_width = max(len(str(t)) for t in fixed.index)
        lines.append(f"{'':<{term_width}} {'Estimate':>10} {'Std. Error':>10} {'df':>9} {'t value':>8} "
                     f"{'Pr(>|t|)':>9}")
        for name, row in fixed.iterrows():
            lines.append(f"{str(name):<{term_width}} {row['estimate']:>10.4g} {row['se']:>10.4g} {row['df']:>9.3f} "
                         f"{row['t']:>8.3f} {_p_text(row['p']):>9} {_stars(row['p'])}".rstrip())
        lines += ["---", "Signif. codes:  0 '***' 0.001 '**' 0.01 '*' 0.05 '.' 0.1 ' ' 1"]
        lines += [f"note: {n}" for n in self.notes()]
        return "\n".join(lines)


def _p_text(p: float) -> str:
    return "< 2e-16" if p < 2e-16 else f"{p:.3g}"


def _stars(p: float) -> str:
    return "***" if p < 0.001 else "**" if p < 0.01 else "*" if p < 0.05 else "." if p < 0.1 else ""
