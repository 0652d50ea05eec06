"""Models for a bounded slider: the ordered beta mixed model on a frame, its average
marginal effects in points, and the three models of the ratings side by side.

:func:`ordered_beta_model` (``hl.mixed_model(..., family="ordbeta")``) fits
:mod:`hlstudy.models.ordbeta` to a score column with known bounds (0-100 by default) and
reports each term's average marginal effect (AME) on the score scale: the mean over the
ratings of the expected-score difference (a factor level against the reference) or of the
expected score's derivative (a numeric term), conditional on the fitted rater and character
effects, as ``marginaleffects::avg_comparisons`` / ``avg_slopes`` compute it for glmmTMB,
with a delta-method 95 % interval over (beta, cutpoints).

:func:`compare_models` puts the Gaussian model, the logit model after Smithson &
Verkuilen's squeeze and the ordered beta model on the same terms, in points;
:func:`implied_scores` draws the score distribution each fitted model implies (for the
``model_fit_distribution`` figure).  Everything here computes on frames; nothing is written.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import special

from hlstudy.models.design import ModelError, design_matrix, factor_levels
from hlstudy.models.glmm import average_effects
from hlstudy.models.lmm import MixedModel, check_model_data, group_values
from hlstudy.models.ordbeta import OrderedBetaFit, expected_value, fit_ordered_beta, simulate_ordered_beta
from hlstudy.provenance import Provenance, provenance_of
from hlstudy.results import Result
from hlstudy.scale import SCORE_BOUNDS

#: Seed of the draws behind the implied-distribution figure.
IMPLIED_SEED = 20261215


@dataclass(frozen=True)
class OrderedBetaModel(Result):
    """An ordered beta model with two crossed random intercepts (see :mod:`hlstudy.models.ordbeta`).

    Attributes
    ----------
    fixed : DataFrame
        Per coefficient (R's names) on the logit scale: ``estimate``, ``se``, ``z``, ``p``
        (Wald, as glmmTMB's summary), ``ci_low``, ``ci_high``.
    ame : DataFrame
        Per term's coefficient (no intercept, no interaction): the average marginal effect on
        the score scale (points; per unit of a numeric term) with ``se``, ``ci_low``, ``ci_high``.
    """

    dv: str
    terms: tuple[str, ...]
    groups: tuple[str, str]
    bounds: tuple[float, float]
    fit: OrderedBetaFit
    fixed: pd.DataFrame
    ame: pd.DataFrame
    provenance: Provenance = Provenance()

    @property
    def sd(self) -> dict[str, float]:
        """The random intercepts' SDs (logit scale), by group."""
        return dict(zip(("rater", "character"), self.fit.sd, strict=True))

    @property
    def phi(self) -> float:
        """The beta part's precision."""
        return self.fit.phi

    @property
    def cutpoints(self) -> tuple[float, float]:
        """(k1, k2); -inf / +inf when no score lies at that bound (not identified)."""
        return self.fit.cutpoints

    @property
    def loglik(self) -> float:
        """The Laplace log-likelihood (glmmTMB's ``logLik``)."""
        return self.fit.loglik

    @property
    def n_at_bounds(self) -> tuple[int, int]:
        """How many scores lie exactly at the lower and at the upper bound."""
        return self.fit.n_at_0, self.fit.n_at_1

    @property
    def formula(self) -> str:
        rhs = " + ".join(self.terms) if self.terms else "1"
        return f"{self.dv} ~ {rhs} + (1 | {self.groups[0]}) + (1 | {self.groups[1]}), family = ordbeta"

    def notes(self) -> list[str]:
        """What the reader must know about this fit (cutpoints left out, singular fit)."""
        out = []
        lo, hi = self.bounds
        if not self.fit.has_k1:
            out.append(f"no score at {lo:g}: the lower cutpoint is not identified and is left out (P = 0)")
        if not self.fit.has_k2:
            out.append(f"no score at {hi:g}: the upper cutpoint is not identified and is left out (P = 0)")
        if self.fit.singular:
            out.append("a random-intercept SD is at zero (singular fit); its row of the covariance is omitted")
        if not self.fit.converged:
            out.append("the optimiser did not report convergence; check the fit")
        return out

    def to_dict(self) -> dict:
        """The fit as plain numbers (the ``hlstudy model --family ordbeta --json`` document)."""
        def finite(v: float) -> float | None:
            return float(v) if np.isfinite(v) else None

        return {
            "family": "ordbeta", "formula": self.formula,
            "fixed": {t: {"estimate": float(r.estimate), "se": float(r.se), "p": float(r.p)}
                      for t, r in self.fixed.iterrows()},
            "sd": {k: float(v) for k, v in self.sd.items()}, "phi": float(self.phi),
            "cutpoints": [finite(k) for k in self.cutpoints], "loglik": float(self.loglik),
            "n": int(self.fit.n), "n_at_0": int(self.fit.n_at_0), "n_at_100": int(self.fit.n_at_1),
            "ame": {t: {"estimate": float(r.estimate), "ci_low": float(r.ci_low), "ci_high": float(r.ci_high)}
                    for t, r in self.ame.iterrows()},
            "notes": self.notes(), "simulated": self.provenance.simulated,
        }

    def summary(self) -> str:
        """The fit as text laid out like glmmTMB's ``summary()``, with the AMEs in points."""
        k1, k2 = self.cutpoints
        lines = [" Family: ordbeta  ( logit )", f"Formula: {self.formula}", "",
                 f" logLik {self.loglik:.1f}", "", "Random effects:",
                 f" {'Groups':<10} {'Name':<12} {'Std.Dev.':>9}"]
        lines += [f" {g:<10} {'(Intercept)':<12} {sd:>9.4f}" for g, sd in zip(self.groups, self.fit.sd, strict=True)]
        lines += [f"Number of obs: {self.fit.n}, groups:  {self.groups[0]}, {self.fit.levels[0]}; "
                  f"{self.groups[1]}, {self.fit.levels[1]}", "",
                  f"Dispersion parameter for ordbeta family (): {self.phi:.3g}", "",
                  f"Cutpoints: {k1:.4f}, {k2:.4f}  (scores at the bounds: {self.fit.n_at_0} at the lower, "
                  f"{self.fit.n_at_1} at the upper)", "", "Conditional model:",
                  f"{'':<16}{'Estimate':>10} {'Std. Error':>11} {'z value':>8} {'Pr(>|z|)':>9}"]
        for name, r in self.fixed.iterrows():
            lines.append(f"{str(name):<16}{r.estimate:>10.4f} {r.se:>11.4f} {r.z:>8.2f} {r.p:>9.3g}")
        lines += ["", "Average marginal effects on the score scale (points, 95 % CI):"]
        for name, r in self.ame.iterrows():
            lines.append(f"{str(name):<16}{r.estimate:>10.3f}  [{r.ci_low:.3f}, {r.ci_high:.3f}]")
        lines += [f"Note: {n}" for n in self.notes()]
        return "\n".join(lines)


def _prepare(data: pd.DataFrame, dv: str, fixed: list[str], groups: tuple[str, str],
             bounds: tuple[float, float]) -> tuple[pd.DataFrame, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    lo, hi = (float(v) for v in bounds)
    if not hi > lo:
        raise ModelError(f"bounds {bounds}: the upper bound must exceed the lower")
    scores = pd.to_numeric(data[dv], errors="coerce").to_numpy(dtype=float)
    outside = np.flatnonzero((scores < lo) | (scores > hi))
    if len(outside):
        i = int(outside[0])
        raise ModelError(f"{len(outside)} value(s) of {dv!r} lie outside the bounds {lo:g}-{hi:g} (first: row {i + 1}, "
                         f"{scores[i]:g}); the ordered beta model needs every score within them")
    design = design_matrix(data, list(fixed))
    a = pd.factorize(data[groups[0]].astype(str))[0]
    b = pd.factorize(data[groups[1]].astype(str))[0]
    return design, (scores - lo) / (hi - lo), design.to_numpy(), a, b


def factor_levels_of(data: pd.DataFrame, terms: list[str] | tuple[str, ...]) -> dict[str, list]:
    """The levels of every factor among the terms' columns (to code counterfactual data)."""
    out = {}
    for term in terms:
        for part in (p.strip() for p in str(term).split(":")):
            values = data[part]
            if not (pd.api.types.is_numeric_dtype(values) and not pd.api.types.is_bool_dtype(values)):
                out[part] = factor_levels(values)
    return out


def counterfactual_designs(data: pd.DataFrame, terms: list[str], columns: list[str]
                            ) -> dict[str, tuple[np.ndarray, np.ndarray, float]]:
    """Per AME coefficient: the design of every row at the contrast's two values, and the
    divisor (1 for a factor level against the reference, 2h for a numeric term's slope)."""
    levels = factor_levels_of(data, terms)
    out = {}

    def coded(frame: pd.DataFrame) -> np.ndarray:
        return design_matrix(frame, terms, levels=levels).reindex(columns=columns, fill_value=0.0).to_numpy()

    for term in (t for t in terms if ":" not in str(t)):
        if term in levels:
            for level in levels[term][1:]:
                out[f"{term}{level}"] = (coded(data.assign(**{term: [level] * len(data)})),
                                         coded(data.assign(**{term: [levels[term][0]] * len(data)})), 1.0)
        else:
            x = data[term].to_numpy(dtype=float)
            h = 1e-4 * (float(np.std(x)) or 1.0)
            out[term] = (coded(data.assign(**{term: x + h})), coded(data.assign(**{term: x - h})), 2 * h)
    return out


def _ordbeta_expected(fit: OrderedBetaFit, offset: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray,
                                                                                       Callable]:
    """(params, their covariance, expected score in points) over beta and the cutpoints."""
    p = len(fit.names)
    index = np.r_[np.arange(p), np.arange(p + 3, len(fit.theta))]

    def expected(values: np.ndarray, design: np.ndarray) -> np.ndarray:
        rest = list(values[p:])
        k1 = rest.pop(0) if fit.has_k1 else -np.inf
        k2 = rest.pop(0) if fit.has_k2 else np.inf
        return width * expected_value(design @ values[:p] + offset, k1, k2)

    return fit.theta[index], fit.cov[np.ix_(index, index)], expected


def ordered_beta_model(data: pd.DataFrame, *, dv: str = "score", fixed: list[str] | tuple[str, ...] = ("case",),
                       groups: tuple[str, str] = ("rater", "character"),
                       bounds: tuple[float, float] = SCORE_BOUNDS) -> OrderedBetaModel:
    """Fit ``dv ~ fixed + (1 | groups[0]) + (1 | groups[1])`` as an ordered beta model.

    The equivalent R call is ``glmmTMB(score / 100 ~ case + (1 | rater) + (1 | character),
    family = ordbeta)``; ``hl.mixed_model(..., family="ordbeta")`` calls this function.

    Parameters
    ----------
    data : DataFrame
        One row per rating.
    dv : str
        The score column, within ``bounds`` (the slider's ends, where ratings pile up).
    fixed : list of str
        Fixed-effect terms, coded as :func:`hlstudy.models.design.design_matrix` codes them.
    groups : (str, str)
        The crossed grouping columns (raters first: the factor with more levels is eliminated).
    bounds : (float, float)
        The scale's ends (default 0-100).

    Returns
    -------
    OrderedBetaModel
        ``.fixed`` (logit scale), ``.ame`` (points), ``.sd``, ``.phi``, ``.cutpoints``,
        ``.loglik``, ``.summary()``, ``.to_dict()``.

    Examples
    --------
    >>> import hlstudy as hl
    >>> m = hl.mixed_model(hl.load_ratings(), dv="score", fixed=["case"], groups=("rater", "char_id"),
    ...                    family="ordbeta")
    >>> m.n_at_bounds, m.cutpoints
    ((0, 0), (-inf, inf))
    >>> round(float(m.ame.loc["caseUppercase", "estimate"]), 2)
    0.95
    """
    groups = tuple(groups)
    check_model_data(data, dv, groups)
    design, y, x, a, b = _prepare(data, dv, list(fixed), groups, bounds)
    fit = fit_ordered_beta(y, x, a, b, list(design.columns))
    se = np.sqrt(np.diag(fit.cov))[:len(fit.names)]
    z = fit.beta / se
    table = pd.DataFrame({"estimate": fit.beta, "se": se, "z": z, "p": 2 * special.ndtr(-np.abs(z)),
                          "ci_low": fit.beta - 1.959964 * se, "ci_high": fit.beta + 1.959964 * se},
                         index=pd.Index(list(fit.names), name="term"))
    offset = fit.modes[0][a] + fit.modes[1][b]
    designs = counterfactual_designs(data, list(fixed), list(design.columns))
    ame = average_effects(designs, *_ordbeta_expected(fit, offset, bounds[1] - bounds[0]))
    return OrderedBetaModel(dv, tuple(fixed), groups, (float(bounds[0]), float(bounds[1])), fit, table, ame,
                            provenance_of(data))


def random_offset(model: MixedModel, data: pd.DataFrame) -> np.ndarray:
    """Each row's sum of its groups' fitted random effects (conditional modes)."""
    offset = np.zeros(len(data))
    for group, effects in zip(model.groups, model.fit.random_effects, strict=True):
        offset += effects[pd.factorize(group_values(data, group))[0]]
    return offset


def _logit_expected(logit: MixedModel, offset: np.ndarray, n: int, width: float) -> Callable:
    def expected(values: np.ndarray, design: np.ndarray) -> np.ndarray:
        p = special.expit(design @ values + offset)
        return width * (p * n - 0.5) / (n - 1)  # the squeeze undone

    return expected


def compare_models(data: pd.DataFrame, gaussian: MixedModel, logit: MixedModel | None, ordbeta: OrderedBetaModel
                   ) -> pd.DataFrame:
    """The three models' conclusions on the same terms, in points: the Gaussian model's
    coefficients; the logit model's and the ordered beta model's average marginal effects
    (the logit model back-transformed at the fitted rater and character effects).

    Returns one row per (model, term): ``estimate``, ``ci_low``, ``ci_high`` (95 %), ``p``
    (Satterthwaite t for the linear models, Wald z for the ordered beta model), and the
    model's log-likelihood (the linear models' ML value is not comparable with a model that
    has point masses, so only the ordered beta model's is given).

    >>> import hlstudy as hl
    >>> from hlstudy.analyses.rating_model import fit_rating_model
    >>> r = hl.load_ratings()
    >>> res = fit_rating_model(r)
    >>> ob = hl.mixed_model(r, dv="score", fixed=["case"], groups=("rater_key", "char_id"), family="ordbeta")
    >>> compare_models(r, res.model, res.logit_model, ob)[["model", "term"]].values.tolist()
    [['Gaussian', 'caseUppercase'], ['logit squeeze', 'caseUppercase'], ['ordered beta', 'caseUppercase']]
    """
    width = ordbeta.bounds[1] - ordbeta.bounds[0]
    terms = list(ordbeta.ame.index)
    rows = []
    for term in terms:
        if term in gaussian.fixed.index:
            r = gaussian.fixed.loc[term]
            rows.append({"model": "Gaussian", "term": term, "estimate": r.estimate, "ci_low": r.ci_low,
                         "ci_high": r.ci_high, "p": r.p})
    if logit is not None:
        offset = random_offset(logit, data)
        design = design_matrix(data, list(logit.terms))
        designs = counterfactual_designs(data, list(logit.terms), list(design.columns))
        effects = average_effects(designs, logit.fit.beta, logit.fit.cov_beta,
                                  _logit_expected(logit, offset, len(data), width))
        for term in terms:
            if term in effects.index:
                r = effects.loc[term]
                rows.append({"model": "logit squeeze", "term": term, "estimate": r.estimate, "ci_low": r.ci_low,
                             "ci_high": r.ci_high, "p": logit.fixed.loc[term, "p"]})
    for term in terms:
        r = ordbeta.ame.loc[term]
        rows.append({"model": "ordered beta", "term": term, "estimate": r.estimate, "ci_low": r.ci_low,
                     "ci_high": r.ci_high, "p": ordbeta.fixed.loc[term, "p"]})
    return pd.DataFrame(rows)


def implied_scores(data: pd.DataFrame, gaussian: MixedModel, logit: MixedModel | None, ordbeta: OrderedBetaModel,
                   *, draws: int = 20, seed: int = IMPLIED_SEED) -> pd.DataFrame:
    """Scores each fitted model implies for the same ratings (``draws`` replicates, at the
    fitted rater and character effects) beside the observed ones: columns ``model``,
    ``score``.  The Gaussian model's draws may leave the scale; the logit model's never
    reach its ends; the ordered beta model's pile at them as the data may.

    >>> import hlstudy as hl
    >>> from hlstudy.analyses.rating_model import fit_rating_model
    >>> r = hl.load_ratings()
    >>> res = fit_rating_model(r)
    >>> ob = hl.mixed_model(r, dv="score", fixed=["case"], groups=("rater_key", "char_id"), family="ordbeta")
    >>> implied_scores(r, res.model, res.logit_model, ob, draws=2).groupby("model", sort=False).size().to_dict()
    {'observed': 1092, 'Gaussian': 2184, 'logit squeeze': 2184, 'ordered beta': 2184}
    """
    rng = np.random.default_rng(seed)
    lo, hi = ordbeta.bounds
    n = len(data)
    parts = [pd.DataFrame({"model": "observed", "score": pd.to_numeric(data[ordbeta.dv]).to_numpy(dtype=float)})]

    def linear_predictor(model: MixedModel) -> np.ndarray:
        return design_matrix(data, list(model.terms)).to_numpy() @ model.fit.beta + random_offset(model, data)

    mean = linear_predictor(gaussian)
    parts.append(pd.DataFrame({"model": "Gaussian", "score": np.concatenate(
        [mean + rng.normal(0.0, gaussian.fit.sigma, n) for _ in range(draws)])}))
    if logit is not None:
        eta = linear_predictor(logit)
        squeezed = [special.expit(eta + rng.normal(0.0, logit.fit.sigma, n)) for _ in range(draws)]
        parts.append(pd.DataFrame({"model": "logit squeeze", "score": lo + (hi - lo) * np.concatenate(
            [(p * n - 0.5) / (n - 1) for p in squeezed])}))
    fit = ordbeta.fit
    a = pd.factorize(data[ordbeta.groups[0]].astype(str))[0]
    b = pd.factorize(data[ordbeta.groups[1]].astype(str))[0]
    eta = design_matrix(data, list(ordbeta.terms)).to_numpy() @ fit.beta + fit.modes[0][a] + fit.modes[1][b]
    k1, k2 = fit.cutpoints
    parts.append(pd.DataFrame({"model": "ordered beta", "score": lo + (hi - lo) * np.concatenate(
        [simulate_ordered_beta(eta, k1, k2, fit.phi, rng) for _ in range(draws)])}))
    return pd.concat(parts, ignore_index=True)
