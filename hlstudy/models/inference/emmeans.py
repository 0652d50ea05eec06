"""Estimated marginal means and their contrasts for a linear mixed model (emmeans' ``emmeans()``
and ``pairs()``; Searle, Speed & Milliken 1980, "Population marginal means in the linear model",
Am Stat 34(4); Lenth 2016, J Stat Softw 69(1)).

The reference grid crosses every factor of the fixed part at each of its levels with every
numeric covariate at its mean over the rows fitted (or at the values ``at`` gives).  The
marginal mean of a level of ``specs`` averages the grid's predictions over the other factors
with equal weights (emmeans' default); each mean and each contrast is a linear function
l'beta with SE sqrt(l'Cl) and Satterthwaite's (or Kenward-Roger's) df for that function.
Pairwise contrasts (``level_i - level_j``, i before j) are adjusted within each ``by`` group:
Tukey (the studentized range with as many means as the group has), Holm, Bonferroni or none.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import special  # t quantiles and tails without importing scipy.stats

from hlstudy.display import agree, r_format
from hlstudy.models.design import INTERCEPT, ModelError
from hlstudy.models.frame import fixed_design
from hlstudy.models.inference.ddf import ddf_method
from hlstudy.models.limits import check
from hlstudy.models.lmer import LinearMixedFit
from hlstudy.results import Result, json_ready

ADJUSTMENTS = ("tukey", "holm", "bonferroni", "none")


@dataclass(frozen=True, repr=False)
class MarginalMeans(Result):
    """:func:`emmeans`'s result: ``means`` (the spec's columns, emmean, se, df, ci_low, ci_high)
    and ``contrasts`` (contrast, the ``by`` columns, estimate, se, df, t, p; empty unless asked)."""

    means: pd.DataFrame
    contrasts: pd.DataFrame
    adjust: str
    ddf: str
    simulated: bool = False
    level: float = 0.95
    family: int = 0    # means compared in each family of pairwise contrasts
    scale: str = "emmean"   # emmeans' name of the estimate: emmean, prob, mean.class, response, rate
    ratio: str = ""   # the contrasts' name when they are ratios (odds.ratio, ratio)
    notes: tuple[str, str] = ("", "")   # what the display says under the means and under the contrasts

    def display(self) -> str:
        """The means (and contrasts) as emmeans prints them: 3 significant digits, p to 4 decimals.

        >>> import pandas as pd, hlstudy as hl
        >>> d = pd.read_csv("tests/R/data_slopes.csv")
        >>> print(emmeans(hl.lmer("score ~ case * feat + (1 | rater) + (1 | character)", d), "case", pairwise=True))
        $emmeans
         case      emmean   SE   df lower.CL upper.CL
         Lowercase   70.7 2.05 48.7     66.6     74.8
         Uppercase   72.2 2.05 48.5     68.1     76.3
        <BLANKLINE>
        Degrees-of-freedom method: satterthwaite
        Confidence level used: 0.95
        <BLANKLINE>
        $contrasts
         contrast              estimate   SE   df t.ratio p.value
         Lowercase - Uppercase     -1.5 1.59 47.8  -0.939  0.3525
        <BLANKLINE>
        Degrees-of-freedom method: satterthwaite
        P value adjustment: tukey method for comparing a family of 2 estimates
        """
        lines = ["SIMULATED DATA"] if self.simulated else []
        asymptotic = self.ddf == "asymptotic"
        bounds = ("asymp.LCL", "asymp.UCL") if asymptotic else ("lower.CL", "upper.CL")
        means = self.means.rename(columns={"emmean": self.scale, "se": "SE", "ci_low": bounds[0],
                                           "ci_high": bounds[1]})
        method = {"asymptotic": "asymptotic (z tests, df = Inf)",
                  "residual": "the residual df (as emmeans for glmmTMB)"}.get(self.ddf, self.ddf)
        lines += ["$emmeans", *emmeans_table(means), "", f"Degrees-of-freedom method: {method}",
                  f"Confidence level used: {self.level:g}"]
        if self.notes[0]:
            lines.append(self.notes[0])
        if len(self.contrasts):
            contrasts = self.contrasts.rename(columns={"se": "SE", "t": "z.ratio" if asymptotic else "t.ratio",
                                                       "p": "p.value", **({"estimate": self.ratio} if self.ratio
                                                                          else {})})
            lines += ["", "$contrasts", *emmeans_table(contrasts), "", f"Degrees-of-freedom method: {method}"]
            if self.notes[1]:
                lines.append(self.notes[1])
            if self.adjust != "none":
                lines.append(f"P value adjustment: {self.adjust} method for comparing a family of {self.family} "
                             "estimates")
        return "\n".join(lines)

    def summary(self) -> str:
        """Means and contrasts as text (:meth:`display`)."""
        return self.display()

    def html_tables(self) -> list[tuple[str, pd.DataFrame]]:
        return [("Estimated marginal means", self.means)] + ([("Contrasts", self.contrasts)]
                                                             if len(self.contrasts) else [])

    def to_dict(self) -> dict:
        """Means and contrasts as a JSON-ready dict."""
        return json_ready({"means": self.means.to_dict(orient="records"),
                           "contrasts": self.contrasts.to_dict(orient="records"), "adjust": self.adjust,
                           "ddf": self.ddf, "simulated": self.simulated})


def emmeans_table(frame: pd.DataFrame) -> list[str]:
    """A table as emmeans prints it: labels left-aligned, numbers to 3 significant digits (each
    column as one vector), p-values to 4 decimals (``<.0001`` below)."""
    columns = []
    for name in frame.columns:
        values = frame[name]
        if name == "p.value":
            cells, left = ["<.0001" if p < 1e-4 else f"{p:.4f}" for p in values], False
        elif pd.api.types.is_numeric_dtype(values):
            cells, left = [c.strip() for c in r_format(values.to_numpy(dtype=float), 3)], False
        else:
            cells, left = [str(v) for v in values], True
        width = max([len(str(name))] + [len(c) for c in cells])
        columns.append([str(name).ljust(width) if left else str(name).rjust(width)]
                       + [c.ljust(width) if left else c.rjust(width) for c in cells])
    return [(" " + " ".join(col[i] for col in columns)).rstrip() for i in range(len(frame) + 1)]


def grid_variables(fit: LinearMixedFit) -> tuple[dict[str, list], list[str]]:
    """The reference grid's variables: the original columns of the fixed part (for ``factor(x)``,
    ``log(x)`` or ``poly(x, 2)``: ``x``, as emmeans has it), the factors with their levels (as
    the column's values) and the numeric ones.

    >>> import pandas as pd, hlstudy as hl
    >>> d = pd.read_csv("tests/R/lme4_data/sleepstudy.csv")
    >>> grid_variables(hl.lmer("Reaction ~ factor(Days > 4) + log(Days + 1) + (1 | Subject)", d))
    ({}, ['Days'])
    """
    model = fit.model
    factors: dict[str, list] = {}
    numeric: list[str] = []
    for v in dict.fromkeys(v for term in model.formula.fixed for v in term):
        t = model.transforms.get(v)
        if t is None:
            (factors.__setitem__(v, list(model.levels[v])) if v in model.levels else numeric.append(v))
        elif t.kind == "factor" and t.state["inner"][0] == "col":
            column = model.frame[t.variables[0]]
            if pd.api.types.is_bool_dtype(column):
                values = [level == "TRUE" for level in t.levels]
            elif pd.api.types.is_numeric_dtype(column):
                values = [float(level) for level in t.levels]
            else:
                values = list(t.levels)
            factors[t.variables[0]] = values
        else:
            numeric += [u for u in t.variables if u not in numeric]
    return factors, [v for v in dict.fromkeys(numeric) if v not in factors]


def reference_grid(fit: LinearMixedFit, at: dict | None = None) -> pd.DataFrame:
    """Every combination of the fixed part's factor levels, covariates at their means (or ``at``),
    on the original variables (:func:`grid_variables`).

    >>> import pandas as pd, hlstudy as hl
    >>> d = pd.read_csv("tests/R/data_slopes.csv")
    >>> reference_grid(hl.lmer("score ~ case + feat + (1 | rater)", d)).round(4).to_dict("list")
    {'case': ['Lowercase', 'Uppercase'], 'feat': [0.1214, 0.1214]}
    """
    at = dict(at or {})
    factors, numeric = grid_variables(fit)
    unknown = [v for v in at if v not in factors and v not in numeric]
    if unknown:
        raise ModelError(f"at= names {unknown}, not variables of the fixed part ({[*factors, *numeric]})")
    values = {}
    for v in [*factors, *numeric]:
        if v in factors:
            chosen = at.get(v, factors[v])
            chosen = [chosen] if isinstance(chosen, str) or np.ndim(chosen) == 0 else list(chosen)
            shown = [str(c) for c in factors[v]]
            bad = [c for c in chosen if str(c) not in shown and c not in factors[v]]
            if bad:
                raise ModelError(f"at= gives {v!r} the {agree(len(bad), 'level')} {bad}, not among {shown}")
            values[v] = [factors[v][shown.index(str(c))] if str(c) in shown else c for c in chosen]
        else:
            given = at.get(v, float(fit.model.frame[v].astype(float).mean()))
            values[v] = [float(x) for x in np.atleast_1d(given)]
    check("grid_rows", int(np.prod([len(v) for v in values.values()], dtype=float)),
          f"the reference grid of {fit.formula!r} (every combination of {', '.join(values)})",
          "give fewer levels with at=, or fewer factors in the fixed part")
    rows = list(itertools.product(*values.values())) if values else [()]
    return pd.DataFrame(rows, columns=list(values))


def _adjusted(p_raw: np.ndarray, t: np.ndarray, df: np.ndarray, n_means: int, adjust: str) -> np.ndarray:
    if adjust == "none" or len(p_raw) <= 1 and adjust != "tukey":
        return p_raw
    if adjust == "tukey":
        if n_means <= 2:   # two means: the studentized range is |t| sqrt(2), its tail the t test's (exact)
            return p_raw
        from scipy import stats  # the studentized range is only there (importing scipy.stats costs 1-2 s)

        return np.array([stats.studentized_range.sf(np.sqrt(2) * abs(ti), n_means, d) for ti, d in zip(t, df,
                                                                                                      strict=True)])
    m = len(p_raw)
    if adjust == "bonferroni":
        return np.minimum(1.0, p_raw * m)
    order = np.argsort(p_raw)   # Holm: step-down, made monotone
    stepped = np.maximum.accumulate((m - np.arange(m)) * p_raw[order])
    out = np.empty(m)
    out[order] = np.minimum(1.0, stepped)
    return out


def _parse_specs(specs: str | list[str], by: str | list[str] | None, pairwise: bool
                 ) -> tuple[list[str], list[str], bool, bool]:
    """``specs`` as emmeans reads them: names, or a formula ``[pairwise|revpairwise] ~ a * b | g``."""
    by = [] if by is None else ([by] if isinstance(by, str) else list(by))
    reverse = False
    if isinstance(specs, str) and ("~" in specs or "|" in specs):
        left, _, right = specs.rpartition("~")
        left = left.strip()
        if left in ("pairwise", "revpairwise"):
            pairwise, reverse = True, left == "revpairwise"
        elif left:
            raise ModelError(f"emmeans spec {specs!r}: the left of '~' may be 'pairwise' or 'revpairwise'")
        main, _, group = right.partition("|")
        names = [v.strip() for v in main.replace("*", "+").replace(":", "+").split("+") if v.strip()]
        by += [v.strip() for v in group.replace("*", "+").replace(":", "+").split("+") if v.strip()]
        return names, by, pairwise, reverse
    return ([specs] if isinstance(specs, str) else list(specs)), by, pairwise, reverse


@dataclass(frozen=True)
class MeansScale:
    """How a fit's marginal means are computed on one scale: the parameters, their covariance,
    each cell's estimate and gradient (from the grid's design rows of the cell), the df of a
    linear function of the parameters, and the scale's name in emmeans' display."""

    name: str
    params: np.ndarray
    cov: np.ndarray
    cell: object          # (rows of the cell's grid design) -> (estimates, gradients): one per output row
    df: object            # (gradients) -> df per row
    outputs: tuple[str, ...] = ("",)   # the output rows per cell (prob: one per response category)
    #: type="response": eta -> (the mean on the response scale, its derivative in eta), emmeans' regrid
    back: object = None
    #: the contrasts' back-transformation: "odds.ratio" (logit), "ratio" (log), "" (they stay on the link)
    ratio: str = ""
    #: the lines the display adds under the means and under the contrasts
    notes: tuple[str, str] = ("", "")


def _numeric_gradient(function, params: np.ndarray) -> np.ndarray:
    """d function / d params by central differences (error ~1e-10 relative at these steps)."""
    steps = 1e-5 * np.maximum(1.0, np.abs(params))
    columns = []
    for i, h in enumerate(steps):
        up, down = params.copy(), params.copy()
        up[i] += h
        down[i] -= h
        columns.append((function(up) - function(down)) / (2 * h))
    return np.column_stack(columns) if columns else np.zeros((len(function(params)), 0))


def _number_like(labels: pd.Series) -> bool:
    """Whether every label reads as a number (emmeans then names a contrast's levels with their
    factor's name: "period1 / period2").

    >>> _number_like(pd.Series(["1", "2"])), _number_like(pd.Series(["a", "2"]))
    (True, False)
    """
    return bool(pd.to_numeric(labels, errors="coerce").notna().all())


def means_scale(fit: object, mode: str | None, type: str | None, ddf: str) -> MeansScale:  # noqa: A002 - emmeans' name
    """The scale ``mode`` (clmm) or ``type`` (ordbeta) asks for, on ``fit``'s parameters."""
    from hlstudy.models.clmm import CumulativeLinkMixedFit, category_probabilities
    from hlstudy.models.glmer import GeneralizedLinearMixedFit, inverse_link, inverse_link_derivative
    from hlstudy.models.ordbeta import OrderedBetaMixedFit

    if isinstance(fit, LinearMixedFit):
        if mode not in (None, "linear.predictor") or type not in (None, "link", "response"):
            raise ModelError("a linear mixed model's marginal means are on the response's own scale: leave out "
                             "mode= and type=")
        linear = fit.covariance(ddf)
        return MeansScale("emmean", fit.beta, linear, lambda rows: (rows.mean(axis=0, keepdims=True) @ fit.beta,
                                                                rows.mean(axis=0, keepdims=True)),
                      lambda g: fit.contrast_df(g, ddf))
    infinite = lambda g: np.full(len(g), np.inf)  # noqa: E731 - asymptotic (z) tests, as emmeans for clmm
    if isinstance(fit, CumulativeLinkMixedFit):
        mode = mode or "latent"
        if type is not None:
            raise ModelError("an ordinal fit's scale is chosen with mode= ('latent', 'prob', 'mean.class'), "
                             "as emmeans' mode for clmm")
        p, nt = len(fit.beta), len(fit.fit.theta)
        index = np.r_[np.arange(p), np.arange(p + nt, p + nt + len(fit.fit.psi))]
        params = np.concatenate([fit.beta, fit.fit.psi])
        cov = fit.fit.cov[np.ix_(index, index)]
        keep = np.array([c != INTERCEPT for c in fit.model.x.columns])

        def probabilities(theta: np.ndarray, rows: np.ndarray) -> np.ndarray:
            return category_probabilities(fit.jac @ theta[p:], rows[:, keep] @ theta[:p], fit.link)

        if mode == "latent":    # emmeans: X beta less the thresholds' mean
            def latent(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                g = np.concatenate([rows[:, keep].mean(axis=0), -fit.jac.mean(axis=0)])[None, :]
                return g @ params, g
            return MeansScale("emmean", params, cov, latent, infinite)
        if mode == "mean.class":
            classes = np.arange(1, len(fit.levels) + 1)

            def mean_class(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                def value(theta: np.ndarray) -> np.ndarray:
                    return np.array([(probabilities(theta, rows) @ classes).mean()])
                return value(params), _numeric_gradient(value, params)
            return MeansScale("mean.class", params, cov, mean_class, infinite)
        if mode == "prob":
            def prob(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                def value(theta: np.ndarray) -> np.ndarray:
                    return probabilities(theta, rows).mean(axis=0)
                return value(params), _numeric_gradient(value, params)
            return MeansScale("prob", params, cov, prob, infinite, tuple(fit.levels))
        raise ModelError(f"mode {mode!r}: choose 'latent' (default), 'prob' or 'mean.class' (emmeans' modes for clmm)")
    if isinstance(fit, OrderedBetaMixedFit):
        if mode is not None:
            raise ModelError("an ordered beta fit's scale is chosen with type= ('link' or 'response'), as emmeans' "
                             "type for glmmTMB")
        p = len(fit.fit.beta)
        cov = fit.fit.cov[:p, :p]
        residual = float(fit.nobs - fit.n_parameters)   # emmeans' df for glmmTMB: the residual df
        lo, hi = fit.bounds

        def link(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            g = rows.mean(axis=0, keepdims=True)
            return g @ fit.fit.beta, g
        if type in (None, "link"):
            return MeansScale("emmean", fit.fit.beta, cov, link, lambda g: np.full(len(g), residual))
        if type == "response":
            def points(eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                mu = special.expit(eta)
                return lo + (hi - lo) * mu, (hi - lo) * mu * (1 - mu)
            return MeansScale("response", fit.fit.beta, cov, link, lambda g: np.full(len(g), residual),
                              back=points, notes=("Intervals are back-transformed from the logit scale (points on the "
                                                  "scale)", "Contrasts are on the logit scale (log odds ratios), as "
                                                  "emmeans' pairs()"))
        raise ModelError(f"type {type!r}: choose 'link' (default) or 'response' (points on the scale)")
    if isinstance(fit, GeneralizedLinearMixedFit):
        if mode is not None:
            raise ModelError("a glmer fit's scale is chosen with type= ('link' or 'response'), as emmeans' type")
        p = len(fit.fit.beta)
        cov = fit.fit.cov[:p, :p]

        def linear(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            g = rows.mean(axis=0, keepdims=True)
            return g @ fit.fit.beta, g
        if type in (None, "link"):
            return MeansScale("emmean", fit.fit.beta, cov, linear, infinite)
        if type == "response":
            def mean(eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                return inverse_link(fit.link, eta), inverse_link_derivative(fit.link, eta)
            ratio = {"logit": "odds.ratio", "log": "ratio"}.get(fit.link, "")
            contrast_note = (f"Tests are performed on the {'log odds ratio' if fit.link == 'logit' else 'log'} scale"
                             if ratio else f"Contrasts are on the {fit.link} scale, as emmeans' pairs()")
            return MeansScale("prob" if fit.family_name == "binomial" else "rate", fit.fit.beta, cov, linear,
                              infinite, back=mean, ratio=ratio,
                              notes=(f"Intervals are back-transformed from the {fit.link} scale", contrast_note))
        raise ModelError(f"type {type!r}: choose 'link' (default) or 'response' (probabilities or rates)")
    raise ModelError(f"emmeans takes a fit of hl.lmer, hl.glmer, hl.clmm or hl.ordbeta, not a "
                     f"{fit.__class__.__name__}")


def emmeans(fit: LinearMixedFit, specs: str | list[str], *, by: str | list[str] | None = None,
            at: dict | None = None, pairwise: bool = False, adjust: str = "tukey",
            ddf: str = "satterthwaite", level: float = 0.95, mode: str | None = None,
            type: str | None = None) -> MarginalMeans:  # noqa: A002 - emmeans' name
    """Marginal means of ``specs`` (a factor or several), within ``by``, with pairwise contrasts.

    ``specs`` is a name, a list of names, or emmeans' formula: ``"~ cond"``, ``"~ cond | group"``
    (``by`` groups), ``"pairwise ~ cond"`` (with the contrasts), ``"revpairwise ~ cond"`` (each
    contrast the other way round).  A numeric variable's means are taken at the values ``at=``
    gives (``at={"Days": [0, 5]}``); ``ddf`` in any case R spells it.

    Any fit: ``hl.lmer`` (t tests, Satterthwaite or Kenward-Roger df); ``hl.clmm`` with emmeans'
    ``mode``: ``"latent"`` (default: X beta less the thresholds' mean), ``"mean.class"`` (the
    expected answer, 1..J) or ``"prob"`` (each answer's probability, one row per category), at
    random effects 0, z tests; ``hl.ordbeta`` with ``type="link"`` (default, logit) or
    ``"response"`` (the mean in points, back-transformed with its interval; the contrasts stay on
    the link scale, log odds ratios, as emmeans' ``pairs``), t tests with the residual df, as
    emmeans for glmmTMB.

    >>> import pandas as pd, hlstudy as hl
    >>> d = pd.read_csv("tests/R/data_slopes.csv")
    >>> e = emmeans(hl.lmer("score ~ case + (1 + case | rater) + (1 | character)", d), "case", pairwise=True)
    >>> e.means["case"].tolist(), e.contrasts["contrast"].tolist()
    (['Lowercase', 'Uppercase'], ['Lowercase - Uppercase'])
    """
    specs, by, pairwise, reverse = _parse_specs(specs, by, pairwise)
    if adjust not in ADJUSTMENTS:
        raise ModelError(f"unknown adjust {adjust!r}: choose one of {', '.join(ADJUSTMENTS)}")
    ddf = ddf_method(ddf)
    scale = means_scale(fit, mode, type, ddf)
    at = dict(at or {})
    factor_levels, numeric_variables = grid_variables(fit)
    unknown = [v for v in specs + by if v not in factor_levels and v not in numeric_variables]
    if unknown:
        raise ModelError(f"{unknown} are not variables of the fixed part of {fit.formula!r} (factors: "
                         f"{list(factor_levels)}; numeric: {numeric_variables})")
    numeric = [v for v in specs + by if v in numeric_variables]
    without = [v for v in numeric if v not in at]
    if without:
        raise ModelError(f"{without} are numeric: give the values to compare with at= (R's emmeans(m, ~ x, at = "
                         f"list(x = c(0, 5)))), e.g. at={{{without[0]!r}: [0, 5]}}")
    grid = reference_grid(fit, at)
    x = fixed_design(fit.model, grid)
    shown = grid[by + specs].apply(lambda c: c.map(lambda v: f"{v:g}" if isinstance(v, float) else
                                                   ("TRUE" if v else "FALSE") if isinstance(v, bool) else str(v)))
    keys = shown.agg("\x1f".join, axis=1) if by + specs else pd.Series("", index=grid.index)
    cells = list(dict.fromkeys(keys))
    estimates, gradients, labels = [], [], []
    category = len(scale.outputs) > 1   # clmm's mode="prob": one mean per answer category
    response = fit.model.formula.response
    for cell in cells:
        value, gradient = scale.cell(x[(keys == cell).to_numpy()])
        estimates.append(np.atleast_1d(value))
        gradients.append(np.atleast_2d(gradient))
        parts = cell.split("\x1f") if by + specs else []
        labels += [[*parts, level] for level in scale.outputs] if category else [parts]
    estimate, gradient = np.concatenate(estimates), np.vstack(gradients)
    labels = pd.DataFrame(labels, columns=by + specs + ([response] if category else []))
    if category:   # one family of means per answer category
        by = [*by, response]
    se = np.sqrt(np.einsum("ci,ij,cj->c", gradient, scale.cov, gradient))
    df = np.asarray(scale.df(gradient), dtype=float)
    quantile = np.where(np.isinf(df), special.ndtri(0.5 + level / 2), special.stdtrit(np.where(np.isinf(df), 1, df),
                                                                                      0.5 + level / 2))
    low, high = estimate - quantile * se, estimate + quantile * se
    shown_estimate, shown_se = estimate, se
    if scale.back is not None:   # emmeans' regrid: the link scale's mean and interval back-transformed
        shown_estimate, slope = scale.back(estimate)
        shown_se = se * np.abs(slope)
        low, high = scale.back(low)[0], scale.back(high)[0]
    means = labels[specs + by].assign(emmean=shown_estimate, se=shown_se, df=df, ci_low=low, ci_high=high)
    contrasts = pd.DataFrame(columns=["contrast", *by, "estimate", "se", "df", "t", "p"])
    groups = {}
    if pairwise:
        frames = []
        groups = labels.groupby(by, sort=False).indices if by else {(): np.arange(len(labels))}
        for group, index in groups.items():
            pairs = list(itertools.combinations(index, 2))
            if not pairs:
                continue
            if reverse:
                pairs = [(j, i) for i, j in pairs]
            diff = np.array([gradient[i] - gradient[j] for i, j in pairs])
            est = np.array([estimate[i] - estimate[j] for i, j in pairs])
            c_se = np.sqrt(np.einsum("ci,ij,cj->c", diff, scale.cov, diff))
            c_df = np.asarray(scale.df(diff), dtype=float)
            t = est / c_se
            p = _adjusted(2 * special.stdtr(c_df, -np.abs(t)), t, c_df, len(index), adjust)
            # emmeans' "Days5", "period1": a numeric variable's or number-like levels' name in front
            named = labels[specs].apply(lambda c: (c.name + c) if c.name in numeric or _number_like(c) else c)
            between = " / " if scale.ratio else " - "
            name = [" ".join(named.loc[i]) + between + " ".join(named.loc[j]) for i, j in pairs]
            if scale.ratio:   # exp of the log ratio, its SE by the delta method; the test stays on the log scale
                est, c_se = np.exp(est), np.exp(est) * c_se
            frame = pd.DataFrame({"contrast": name, "estimate": est, "se": c_se, "df": c_df, "t": t, "p": p})
            for k, column in enumerate(by):
                frame.insert(1 + k, column, (group if isinstance(group, tuple) else (group,))[k])
            frames.append(frame)
        if frames:
            contrasts = pd.concat(frames, ignore_index=True)
    family = max((len(index) for index in groups.values()), default=0) if pairwise else 0
    method = ddf if isinstance(fit, LinearMixedFit) else "asymptotic" if np.isinf(df).all() else "residual"
    return MarginalMeans(means, contrasts, adjust, method, fit.provenance.simulated, level, family, scale.name,
                         scale.ratio, scale.notes)
