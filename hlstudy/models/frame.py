"""lme4's model frame (``lFormula`` / ``mkReTrms``): a formula and a data frame in, what a mixed
model fits out - the rows used, the response, the fixed-effects design and the random-effect
layout (:class:`ModelFrame`).

* rows with a missing value in any column the formula uses are dropped and counted (R's
  ``na.omit``); factors in treatment contrasts with R's column names
  (:func:`hlstudy.models.design.model_matrix`); a rank-deficient fixed part loses its aliased
  columns with a note naming them (lme4's ``rank deficient so dropping``);
* random terms in lme4's order (by number of levels, decreasing, when not already so) with
  lme4's theta: each term's lower-triangular relative covariance factor, column by column;
  the terms on one grouping factor form one :class:`~hlstudy.models.blocks.Block`.

Every model fitted by formula (:func:`hlstudy.lmer`, :func:`hlstudy.clmm`, :func:`hlstudy.ordbeta`)
starts here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from hlstudy.display import agree, counted
from hlstudy.models.blocks import Block
from hlstudy.models.design import (
    INTERCEPT,
    ModelError,
    column_count,
    contrast_kind,
    is_factor,
    model_levels,
    model_matrix,
    quote_name,
)
from hlstudy.models.formula import Formula, RandomTerm, parse_formula, term_label
from hlstudy.models.limits import check
from hlstudy.models.transforms import Transform, is_call, learn, with_calls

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
    """One grouping factor with every random term on it (one :class:`~hlstudy.models.blocks.Block`)."""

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
    kept: tuple[int, ...] = ()     # the position of each column of x in the full design (before aliasing)
    contrasts: dict[str, tuple[str, int]] = field(default_factory=dict)   # each factor's coding
    bases: dict[str, list[str]] = field(default_factory=dict)      # poly(x, k): its columns' suffixes
    transforms: dict[str, Transform] = field(default_factory=dict)  # each formula call, with its fitted state
    offset: np.ndarray | None = None   # the offset() terms' sum per row (None: no offset)

    def coding(self) -> dict:
        """The keyword arguments :func:`~hlstudy.models.design.model_matrix` codes this model's terms with."""
        return {"contrasts": self.contrasts, "bases": self.bases}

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
    underlying = {u for v in fixed_vars for u in (model.transforms[v].variables if v in model.transforms else (v,))}
    missing = sorted(v for v in underlying if v not in data.columns)
    if missing:
        raise ModelError(f"newdata has no column {', '.join(map(repr, missing))} (used by the fixed effects)")
    data = with_calls(data, {v: t for v, t in model.transforms.items() if v in fixed_vars})
    for name in fixed_vars & set(model.levels):
        unseen = set(data[name].dropna().astype(str)) - set(model.levels[name])
        if unseen:
            raise ModelError(f"newdata's {name!r} has {agree(len(unseen), 'level')} {sorted(unseen)} the model "
                             f"was not fitted to")
    x = model_matrix(data, model.formula.fixed, model.formula.intercept, model.levels,
                     **model.coding()).to_numpy(dtype=float)
    return x[:, list(model.kept)]  # by position: two columns may share a name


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
    whole = np.zeros((x.shape[1], x.shape[0]))   # the basis as rows, filled in place
    for j in range(x.shape[1]):
        col = x[:, j]
        norm = np.linalg.norm(col)
        if norm == 0:
            continue
        basis = whole[:len(kept)]
        resid = col - (basis @ col) @ basis
        resid = resid - (basis @ resid) @ basis   # a second pass keeps it orthogonal
        if np.linalg.norm(resid) > RANK_TOL * norm:
            whole[len(kept)] = resid / np.linalg.norm(resid)
            kept.append(j)
    return kept


def _row_numbers(data: pd.DataFrame, labels: pd.Index, shown: int = 5) -> list[int]:
    """The 1-based positions of rows (by their labels) in the data as given, the first ``shown``.

    >>> _row_numbers(pd.DataFrame({"y": [1, 2, 3]}, index=[10, 20, 30]), pd.Index([20, 30]))
    [2, 3]
    """
    return [int(k) + 1 for k in data.index.get_indexer(labels[:shown])]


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


def model_frame(formula: str | Formula, data: pd.DataFrame, *, gaussian: bool = True,
                contrasts: dict[str, object] | None = None) -> ModelFrame:
    """The rows, response, fixed design and random-effect layout :func:`lmer` fits.

    ``gaussian=False`` (the Laplace-fitted families, :mod:`hlstudy.models.glmm`) leaves the
    response to the family (``y`` is NaN; the response is ``frame[formula.response]``) and
    skips the checks that only a residual variance needs.  ``contrasts``: a factor's coding by
    its name (R's ``contrasts = list(cond = "contr.sum")``; default: treatment, an ordered
    Categorical's ``contr.poly``).

    >>> d = pd.DataFrame({"y": [1.0, 2, 3, 4, 5, 7], "x": [0, 1, 2, 0, 1, None], "g": list("aabbcc")})
    >>> mf = model_frame("y ~ x + (1 | g)", d)
    >>> mf.dropped_rows, list(mf.x.columns), mf.layout[0].levels
    (1, ['(Intercept)', 'x'], 3)
    """
    f = formula if isinstance(formula, Formula) else parse_formula(formula)
    if not isinstance(data, pd.DataFrame):
        raise ModelError(f"the data of {f.text!r} must be a pandas DataFrame (one row per observation), not a "
                         f"{type(data).__name__}" + ("; read a file first: pd.read_csv(path)"
                                                     if isinstance(data, str) else ""))
    repeated = sorted({str(c) for c in data.columns[data.columns.duplicated()]})
    if repeated:
        raise ModelError(f"the data have more than one column named {', '.join(map(repr, repeated))}: rename them")
    transforms = {v: learn(v, data) for v in f.variables if is_call(v) and v not in data.columns}
    data = with_calls(data, transforms)
    missing = [v for v in f.variables if v not in data.columns]
    if missing:
        raise ModelError(f"{f.text!r} uses {', '.join(map(repr, missing))}: no such column in the data "
                         f"(columns: {', '.join(map(str, data.columns))})")
    bases = {t.name: list(t.suffixes) for t in transforms.values() if t.kind == "basis"}
    originals = [u for t in transforms.values() for u in t.variables if u not in f.variables]
    frame = data[list(dict.fromkeys([*f.variables, *originals]))
                 + [f"{name}\x1f{s}" for name, suffixes in bases.items() for s in suffixes]]
    incomplete = frame.isna().any(axis=1).to_numpy()
    frame = frame.loc[~incomplete]
    if frame.empty:
        raise ModelError(f"no row has a value in every column {f.text!r} uses")
    response = frame[f.response]
    offset = np.sum([frame[o].to_numpy(dtype=float) for o in f.offsets], axis=0) if f.offsets else None
    if not gaussian:
        y = np.full(len(frame), np.nan)
    elif is_factor(response):
        raise ModelError(f"the response {f.response!r} is not numeric (dtype {response.dtype}); "
                         "a linear mixed model needs numbers")
    if gaussian:
        y = response.to_numpy(dtype=float) - (0.0 if offset is None else offset)
        if not np.isfinite(y).all():
            infinite = frame.index[~np.isfinite(y)]
            raise ModelError(f"the response {f.response!r} has infinite values in {agree(len(infinite), 'row')} "
                             f"{_row_numbers(data, infinite)}")
        if np.ptp(y) == 0:
            raise ModelError(f"every value of the response {f.response!r} is {y[0]:g}: there is no variation to model")
    for name in f.variables[1:]:
        values = frame[name]
        if not is_factor(values) and not np.isfinite(values.to_numpy(dtype=float)).all():
            infinite = frame.index[~np.isfinite(values.to_numpy(dtype=float))]
            raise ModelError(f"the column {name!r} has infinite values in {agree(len(infinite), 'row')} "
                             f"{_row_numbers(data, infinite)}: a model needs finite numbers")
    groups = {g for r in f.random for g in r.group}
    used = [v for v in f.variables[1:] if v not in groups or any(v in t for r in f.random for t in r.terms)
            or any(v in t for t in f.fixed)]
    levels = model_levels(frame, [v for v in used if v not in bases and v not in f.offsets])
    coding = {"contrasts": _contrasts(frame, levels, transforms, contrasts or {}, f), "bases": bases}
    for term in f.fixed:
        for name in term:
            if name in levels and len(levels[name]) < 2:
                raise ModelError(f"the factor {name!r} has one level only ({levels[name][0]!r}) in the rows used: "
                                 "contrasts need at least 2; drop it from the formula")
    for name in dict.fromkeys(v for t in f.fixed for v in t if v in levels):
        check("factor_levels", len(levels[name]), f"the fixed-effect factor {name!r}",
              f"a grouping of that size is a random effect: (1 | {quote_name(name)})")
    check("fixed_columns", column_count(f.fixed, f.intercept, levels), f"the fixed part of {f.text!r}")
    check("random_parameters", sum(q * (q + 1) // 2 for q in (column_count(r.terms, r.intercept, levels)
                                                          for r in f.random)), f"the random part of {f.text!r}",
          "use uncorrelated terms (expr || g) or fewer columns per term")
    # each term's columns coded as part of the whole model, so that each column's term is known
    parts = [model_matrix(frame, (term,), f.intercept, levels, present=f.fixed, **coding) for term in f.fixed]
    columns = ([pd.DataFrame({INTERCEPT: np.ones(len(frame))}, index=frame.index)] if f.intercept else []) + parts
    x_full = pd.concat(columns, axis=1) if columns else pd.DataFrame(index=frame.index)
    assign_full = ([INTERCEPT] if f.intercept else []) + [
        term_label(term) for term, part in zip(f.fixed, parts, strict=True) for _ in part.columns]
    kept = _independent_columns(x_full.to_numpy())
    aliased = tuple(c for j, c in enumerate(x_full.columns) if j not in kept)
    x = x_full.iloc[:, kept]
    n = len(frame)
    if len(kept) >= n:
        raise ModelError(f"{f.text!r} has {counted(len(kept), 'estimable fixed effect')} for "
                         f"{counted(n, 'observation')}: a mixed model "
                         "needs more observations than fixed effects (nothing would be left for the variances); "
                         "drop terms or add data")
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
        z = model_matrix(frame, term.terms, term.intercept, levels, **coding)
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
    check("dense_effects", sum(sizes[1:]), repr(f.text), "hlstudy's engine factors those densely (minutes per "
          "evaluation beyond it): lme4's sparse Cholesky is the tool for this design")
    return ModelFrame(f, frame, y, x, levels, tuple(layout), tuple(factors), at, int(incomplete.sum()), aliased,
                      tuple(assign_full[j] for j in kept), tuple(kept), coding["contrasts"], bases, transforms, offset)


def _contrasts(frame: pd.DataFrame, levels: dict[str, list[str]], transforms: dict[str, Transform],
               given: dict[str, object], f: Formula) -> dict[str, tuple[str, int]]:
    """Each factor's coding: ``given`` (by column or call name), a ``C()`` call's, an ordered
    Categorical's ``contr.poly``, else ``contr.treatment`` - R's rule."""
    unknown = [name for name in given if name not in levels and not any(
        t.variables == (name,) for t in transforms.values() if t.kind == "factor")]
    if unknown:
        raise ModelError(f"contrasts= names {unknown}, not factors of {f.text!r} (factors: {sorted(levels)})")
    out = {}
    for name in levels:
        t = transforms.get(name)
        if name in given:
            out[name] = contrast_kind(given[name])
        elif t is not None and t.variables and t.variables[0] in given and t.contrasts is None:
            out[name] = contrast_kind(given[t.variables[0]])
        elif t is not None and t.contrasts is not None:
            out[name] = t.contrasts
        elif isinstance(frame[name].dtype, pd.CategoricalDtype) and frame[name].cat.ordered:
            out[name] = ("poly", 1)
        else:
            out[name] = ("treatment", 1)
    return out


def linear_predictor(model: ModelFrame, beta: np.ndarray, modes: list[np.ndarray] | tuple[np.ndarray, ...],
                     newdata: pd.DataFrame | None = None, re_form: str | None = None) -> np.ndarray:
    """The linear predictor of ``newdata`` (default: the rows fitted): X beta, the offsets and the
    random effects ``modes`` (levels x q per grouping factor, in ``model.factors`` order) of the
    terms ``re_form`` keeps - None every one (lme4's default), ``"NA"`` or ``"~0"`` none, or a
    formula of some of them (``"~(1 | rater)"``).  A level not seen in the fit gets no random
    effect (lme4's ``allow.new.levels = TRUE``); a fixed factor's unseen level is an error.

    >>> import hlstudy as hl
    >>> m = model_frame("score ~ case + (1 | rater_key)", hl.load_ratings())
    >>> eta = linear_predictor(m, np.array([70.0, 2.0]), [np.zeros((21, 1))], re_form="NA")
    >>> sorted(set(eta.tolist()))   # lowercase characters at the intercept, uppercase 2 above it
    [70.0, 72.0]
    """
    data = model.frame if newdata is None else newdata
    out = fixed_design(model, data) @ beta
    if newdata is not None:   # the fitted frame holds every call's columns already
        response = model.formula.response
        data = with_calls(data, {v: t for v, t in model.transforms.items() if v != response})
    for name in model.formula.offsets:
        out = out + data[name].to_numpy(dtype=float)
    for g, b_modes, chosen in zip(model.factors, modes, random_terms_in(model, re_form), strict=True):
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
            z = model_matrix(data, term.terms, term.intercept, model.levels, **model.coding()).to_numpy(dtype=float)
            b = np.where(index[:, None] >= 0, b_modes[np.maximum(index, 0), start:start + z.shape[1]], 0.0)
            out = out + (z * b).sum(axis=1)
    return out


def random_terms_in(model: ModelFrame, re_form: str | None) -> list[set]:
    """Per grouping factor, the random terms (``(terms, intercept)``) that ``re_form`` keeps."""
    everything = [{(t.terms, t.intercept) for t, _ in g.terms} for g in model.factors]
    if re_form is None:
        return everything
    text = str(re_form).strip()
    if text in ("NA", "~0", "~ 0", "0"):
        return [set() for _ in model.factors]
    wanted = parse_formula("response " + (text if text.startswith("~") else "~ " + text)).random
    chosen: list[set] = [set() for _ in model.factors]
    names = [g.name for g in model.factors]
    for term in wanted:
        if term.group_name not in names or (term.terms, term.intercept) not in everything[names.index(term.group_name)]:
            raise ModelError(f"re_form's {term.label} is not a random term of {model.formula.text!r}")
        chosen[names.index(term.group_name)].add((term.terms, term.intercept))
    return chosen
