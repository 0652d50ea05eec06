"""Linear mixed models with two crossed random intercepts on a frame: :func:`linear_mixed_model`
(REML or ML by the package's engine, :mod:`hlstudy.models.crossed`, with lmerTest's
Satterthwaite inference, :mod:`hlstudy.models.inference`) and its result, :class:`MixedModel`.
``hl.mixed_model`` (:func:`hlstudy.models.mixed_model`) calls it for ``family="gaussian"``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from hlstudy.models.crossed import CrossedFit, fit_crossed
from hlstudy.models.design import ModelError, design_matrix
from hlstudy.models.inference import satterthwaite, z_pvalues
from hlstudy.provenance import Provenance, provenance_of
from hlstudy.results import Result, json_ready


def logit_scores(scores: np.ndarray) -> np.ndarray:
    """logit of score/100 after Smithson & Verkuilen's (2006) squeeze (s (n - 1) + 0.5) / n,
    n = number of ratings, so that 0 and 100 stay finite.

    >>> logit_scores(np.array([0.0, 50.0, 100.0])).round(3).tolist()
    [-1.609, 0.0, 1.609]
    """
    n = len(scores)
    p = (np.asarray(scores, float) / 100.0 * (n - 1) + 0.5) / n
    return np.log(p / (1 - p))


@dataclass(frozen=True)
class MixedModel(Result):
    """A linear mixed model with two crossed random intercepts, fitted by
    :func:`mixed_model`.

    Attributes
    ----------
    fixed : DataFrame
        One row per coefficient (R's names: ``(Intercept)``, ``caseUppercase``, ...):
        ``estimate``, ``se``, ``df`` (Satterthwaite), ``t``, ``p``, ``ci_low``, ``ci_high``
        (95 %, t with Satterthwaite df), and ``p_z`` (the normal approximation).
    variances : DataFrame
        ``variance`` and ``sd`` of each grouping factor and of the residual.
    criterion : float
        The REML criterion (ML: the deviance) at the optimum, as lme4's ``REMLcrit``.
    """

    dv: str
    terms: tuple[str, ...]
    groups: tuple[str, ...]
    fit: CrossedFit
    fixed: pd.DataFrame
    provenance: Provenance = Provenance()

    @property
    def variances(self) -> pd.DataFrame:
        """Variance components (rows: the two groups and ``Residual``)."""
        v = self.fit.variances
        names = [*self.fit.factor_names, "residual"]
        values = np.array([v[n] for n in names])
        return pd.DataFrame({"variance": values, "sd": np.sqrt(values)},
                            index=pd.Index([*self.groups, "Residual"], name="group"))

    @property
    def criterion(self) -> float:
        """REML criterion (or ML deviance) at the optimum."""
        return float(self.fit.criterion)

    @property
    def formula(self) -> str:
        """The model in lme4 notation."""
        rhs = " + ".join(self.terms) if self.terms else "1"
        return f"{self.dv} ~ {rhs} + " + " + ".join(f"(1 | {g})" for g in self.groups)

    def to_dict(self) -> dict:
        """The fit as a JSON-ready dict: formula, method, fixed effects (R's term names), variance
        components, criterion, counts, singular, simulated."""
        return json_ready({
            "formula": self.formula, "reml": bool(self.fit.reml),
            "fixed": {str(name): {k: float(v) for k, v in row.items()} for name, row in self.fixed.iterrows()},
            "variances": {str(g): {"variance": float(r["variance"]), "sd": float(r["sd"])}
                          for g, r in self.variances.iterrows()},
            "criterion": self.criterion, "singular": bool(self.fit.singular), "n": int(self.fit.n),
            "groups": {g: int(n) for g, n in zip(self.groups, self.fit.levels, strict=True)},
            "simulated": self.provenance.simulated,
        })

    def summary(self) -> str:
        """The fit as text laid out like lmerTest's ``summary()``."""
        method = "REML" if self.fit.reml else "maximum likelihood"
        lines = [f"Linear mixed model fit by {method}. t-tests use Satterthwaite's method [lmerModLmerTest]",
                 f"Formula: {self.formula}", "",
                 f"{'REML criterion at convergence' if self.fit.reml else 'deviance'}: {self.criterion:.1f}", "",
                 "Random effects:", f" {'Groups':<10} {'Name':<12} {'Variance':>10} {'Std.Dev.':>9}"]
        for group, row in self.variances.iterrows():
            name = "" if group == "Residual" else "(Intercept)"
            lines.append(f" {str(group):<10} {name:<12} {row['variance']:>10.3f} {row['sd']:>9.3f}")
        counts = "; ".join(f"{g}, {n}" for g, n in zip(self.groups, self.fit.levels, strict=True))
        lines.append(f"Number of obs: {self.fit.n}, groups:  {counts}")
        lines += ["", "Fixed effects:",
                  f"{'':<16}{'Estimate':>10} {'Std. Error':>11} {'df':>9} {'t value':>8} {'Pr(>|t|)':>9}"]
        for name, r in self.fixed.iterrows():
            lines.append(f"{str(name):<16}{r['estimate']:>10.4f} {r['se']:>11.4f} {r['df']:>9.3f} {r['t']:>8.3f} "
                         f"{_p_text(r['p']):>9} {_stars(r['p'])}".rstrip())
        lines += ["---", "Signif. codes:  0 '***' 0.001 '**' 0.01 '*' 0.05 '.' 0.1 ' ' 1"]
        if self.fit.singular:
            lines.append("boundary (singular) fit: see help('isSingular')")
        return "\n".join(lines)


def _p_text(p: float) -> str:
    return "< 2e-16" if p < 2e-16 else f"{p:.3g}"


def _stars(p: float) -> str:
    return "***" if p < 0.001 else "**" if p < 0.01 else "*" if p < 0.05 else "." if p < 0.1 else ""


def _fixed_table(fit: CrossedFit) -> pd.DataFrame:
    from scipy import special  # stats.t.ppf's own function, without importing scipy.stats

    table = fit.fixed_frame()
    df, p = satterthwaite(fit)   # lmerTest's, from the REML or the ML deviance
    table["df"] = df
    table["t"] = table["estimate"] / table["se"]
    table["p"] = p
    half = special.stdtrit(df, 0.975) * table["se"]
    table["ci_low"] = table["estimate"] - half
    table["ci_high"] = table["estimate"] + half
    table["p_z"] = z_pvalues(fit)
    table.index.name = "term"
    return table


def group_values(data: pd.DataFrame, group: str) -> pd.Series:
    """A grouping column as text; ``a:b`` is the interaction of two columns (lme4's
    ``(1 | a:b)``), e.g. ``char_id:cohort``: each character within each cohort.

    >>> group_values(pd.DataFrame({"c": ["A", "A"], "k": ["x", "y"]}), "c:k").tolist()
    ['A:x', 'A:y']
    """
    parts = [p.strip() for p in str(group).split(":")]
    values = data[parts[0]].astype(str)
    for part in parts[1:]:
        values = values + ":" + data[part].astype(str)
    return values


def check_model_data(data: pd.DataFrame, dv: str, groups: tuple[str, ...],
                      labels: tuple[str, ...] = ("rater", "character")) -> None:
    """Refuse data no crossed model can be fitted to."""
    for column in (dv, *(part.strip() for g in groups for part in str(g).split(":"))):
        if column not in data.columns:
            raise ModelError(f"no column {column!r} in the data (columns: {list(data.columns)})")
    if data.empty:
        raise ModelError("no ratings to model")
    for column in dict.fromkeys(part.strip() for g in groups for part in str(g).split(":")):
        empty = data[column].isna().to_numpy()
        if empty.any():
            rows = ", ".join(str(r) for r in data.index[empty][:5]) + (", ..." if empty.sum() > 5 else "")
            raise ModelError(f"the grouping column {column!r} is empty in {int(empty.sum())} row(s) ({rows}): "
                             "drop them first, or fit with hl.lmer, which drops incomplete rows and says so")
    scores = pd.to_numeric(data[dv], errors="coerce").to_numpy(dtype=float)
    if not np.isfinite(scores).all():
        raise ModelError(f"some values of {dv!r} are missing or not finite; drop them first")
    if np.ptp(scores) == 0:
        raise ModelError(f"every score is {scores[0]:g}: there is no variation to model")
    for column, what in zip(groups, labels, strict=True):
        levels = group_values(data, column).nunique()
        if levels < 2:
            raise ModelError(f"{levels} {what}: a crossed model needs at least 2 {what}s (column {column!r}) to "
                             "separate their variance from the residual")
    for column, what in zip(groups, labels, strict=True):
        by_group = pd.Series(scores).groupby(group_values(data, column).to_numpy())
        if (by_group.max() == by_group.min()).all():  # one value per group (max - min: cheaper than nunique)
            raise ModelError(f"every {what}'s scores are all the same value (column {column!r}): nothing is left for "
                             "the residual variance; check the data")


def linear_mixed_model(data: pd.DataFrame, *, dv: str = "score", fixed: list[str] | tuple[str, ...] = ("case",),
                       groups: tuple[str, ...] = ("rater", "character"), reml: bool = True,
                       labels: tuple[str, ...] | None = None) -> MixedModel:
    """Fit ``dv ~ fixed + (1 | groups[0]) + (1 | groups[1]) [+ (1 | groups[2]) ...]``,
    crossed random intercepts.

    The package's engine minimises lme4's profiled REML criterion (Bates et al. 2015);
    degrees of freedom and p-values follow lmerTest's Satterthwaite method (Kuznetsova et
    al. 2017).  The equivalent R call is
    ``lmerTest::lmer(score ~ case + (1 | rater) + (1 | character), data, REML = TRUE)``.

    Parameters
    ----------
    data : DataFrame
        One row per observation.
    dv : str
        The response column.
    fixed : list of str
        Fixed-effect terms: columns (numeric as is, others as factors in treatment coding,
        named as R names them) or interactions ``a:b``; an intercept is always included.
    groups : tuple of str
        The crossed grouping columns, the one with most levels first (raters, then
        characters); more may follow, an interaction ``a:b`` as in lme4 (``char_id:cohort``
        for characters within cohorts).
    reml : bool
        REML (default) or maximum likelihood.
    labels : tuple of str, optional
        Names of the variance components in the fit (default: ``groups``).

    Returns
    -------
    MixedModel
        ``.fixed``, ``.variances``, ``.criterion``, ``.summary()``; ``.provenance`` is the
        data's (SIMULATED ratings stay marked).

    Raises
    ------
    ModelError
        No variation, fewer than two levels of a group, a term that does not vary, a
        missing column or covariate value.

    References
    ----------
    Bates, Maechler, Bolker & Walker (2015), J Stat Softw 67(1); Kuznetsova, Brockhoff &
    Christensen (2017), J Stat Softw 82(13).

    Examples
    --------
    >>> import hlstudy as hl
    >>> m = linear_mixed_model(hl.load_ratings(), dv="score", fixed=["case"], groups=("rater", "char_id"))
    >>> m.fixed.loc["caseUppercase", ["estimate", "df"]].round(3).tolist()
    [1.035, 50.0]
    """
    groups = tuple(groups)
    check_model_data(data, dv, groups, labels or groups)
    for term in fixed:
        for part in str(term).split(":"):
            part = part.strip()
            if part in data.columns and data[part].isna().any():
                missing = sorted(group_values(data.loc[data[part].isna()], groups[1]).unique())
                raise ModelError(f"covariate {part!r} is missing for {missing}")
    design = design_matrix(data, list(fixed))
    a = pd.factorize(group_values(data, groups[0]))[0]
    dense = [pd.factorize(group_values(data, g))[0] for g in groups[1:]]
    y = pd.to_numeric(data[dv]).to_numpy(dtype=float)
    fit = fit_crossed(y, design.to_numpy(), a, dense[0] if len(dense) == 1 else dense, list(design.columns),
                      factor_names=labels or groups, reml=reml)
    return MixedModel(dv, tuple(fixed), groups, fit, _fixed_table(fit), provenance_of(data))
