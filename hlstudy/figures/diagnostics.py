"""Diagnostics of a linear mixed model fit (what performance's ``check_model`` and lattice's
``dotplot(ranef(m, condVar = TRUE))`` show): residuals against fitted values, a normal Q-Q
plot of the residuals and of each random effect's conditional modes, and a caterpillar plot
of every grouping factor's modes with their 95 % intervals (1.96 conditional SDs).

A generalised linear mixed model (:func:`hlstudy.glmer`) has no residuals on its response's
scale: it gets DHARMa's plots of simulated quantile residuals instead
(:mod:`hlstudy.models.inference.quantile_residuals`): their uniform Q-Q plot with the KS test,
the residuals against the rank of the prediction with their quartile curves, and the dispersion
test, then a normal Q-Q plot of each random effect's modes.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from scipy import stats

from hlstudy.figures.style import GREY, TEXT_WIDTH_IN, PaperFigure, mark_simulated, paper_style
from hlstudy.models.design import ModelError

BLUE = "#0072B2"
#: A caterpillar plot shows at most this many levels (the largest factor's extremes and middle).
MAX_LEVELS = 60


def _qq(ax, values: np.ndarray, title: str) -> None:
    values = np.sort(np.asarray(values, dtype=float))
    theoretical = stats.norm.ppf((np.arange(1, len(values) + 1) - 0.5) / len(values))
    ax.scatter(theoretical, values, s=6, color=BLUE, linewidths=0)
    slope, intercept = np.std(values, ddof=1) if len(values) > 1 else 1.0, float(np.mean(values))
    line = np.array([theoretical.min(), theoretical.max()])
    ax.plot(line, intercept + slope * line, color=GREY, lw=0.8)
    ax.set(title=title, xlabel="normal quantile", ylabel="sample quantile")


def diagnostics_figure(fit, *, simulated: bool | None = None) -> Figure:
    """Residuals vs fitted, Q-Q plots of the residuals and of each random effect, and a caterpillar
    plot per grouping factor, for a :class:`hlstudy.models.lmer.LinearMixedFit`.

    Examples
    --------
    >>> import pandas as pd, hlstudy as hl
    >>> d = pd.read_csv("tests/R/lme4_data/sleepstudy.csv")
    >>> fig = diagnostics_figure(hl.lmer("Reaction ~ Days + (Days | Subject)", d))
    >>> [ax.get_title() for ax in fig.axes][:3]
    ['Residuals vs fitted', 'Normal Q-Q: residuals', 'Normal Q-Q: Subject (Intercept)']
    """
    from hlstudy.models.glmer import GeneralizedLinearMixedFit

    if isinstance(fit, GeneralizedLinearMixedFit):
        return _simulated_residuals_figure(fit, fit.provenance.simulated if simulated is None else bool(simulated))
    if not hasattr(fit, "residuals"):
        raise ModelError(f"diagnostics_figure draws a linear mixed model's residuals; a {type(fit).__name__} has no "
                         "residuals on the response's scale: check its random effects with fit.ranef and its fit "
                         "with hl.compare against a simpler model")
    simulated = fit.provenance.simulated if simulated is None else bool(simulated)
    ranef = fit.ranef
    effects = list(ranef.groupby(["grpvar", "term"], sort=False).groups)
    factors = list(dict.fromkeys(ranef["grpvar"]))
    panels = 2 + len(effects) + len(factors)
    columns = min(3, panels)
    rows = int(np.ceil(panels / columns))
    with paper_style():
        fig = PaperFigure(figsize=(TEXT_WIDTH_IN, 2.1 * rows), layout="constrained")
        axes = fig.subplots(rows, columns, squeeze=False).ravel()
        ax = axes[0]
        ax.scatter(fit.fitted, fit.residuals, s=4, color=BLUE, alpha=0.5, linewidths=0)
        ax.axhline(0, color=GREY, lw=0.8)
        ax.set(title="Residuals vs fitted", xlabel="fitted value", ylabel="residual")
        _qq(axes[1], fit.residuals, "Normal Q-Q: residuals")
        for ax, (group, term) in zip(axes[2:], effects, strict=False):
            _qq(ax, ranef.loc[(ranef["grpvar"] == group) & (ranef["term"] == term), "condval"],
                f"Normal Q-Q: {group} {term}")
        for ax, group in zip(axes[2 + len(effects):], factors, strict=False):
            part = ranef[(ranef["grpvar"] == group) & (ranef["term"] == ranef.loc[ranef["grpvar"] == group,
                                                                                   "term"].iloc[0])]
            part = part.sort_values("condval")
            if len(part) > MAX_LEVELS:   # the extremes and the middle, said in the title
                keep = np.unique(np.r_[0:20, len(part) // 2 - 10:len(part) // 2 + 10, len(part) - 20:len(part)])
                part = part.iloc[keep]
            y = np.arange(len(part))
            ax.errorbar(part["condval"], y, xerr=1.96 * part["condsd"], fmt="o", ms=2, color=BLUE, ecolor=GREY,
                        elinewidth=0.6)
            ax.axvline(0, color=GREY, lw=0.8)
            shown = "" if len(part) == fit.ngroups.get(group, len(part)) else f" ({len(part)} of {fit.ngroups[group]})"
            term = part["term"].iloc[0]
            what = "intercept" if term == "(Intercept)" else f"{term} slope"
            # the levels at both ends named (the ones a reader looks for); the rest by their place
            named = sorted({0, 1, len(part) - 2, len(part) - 1} & set(range(len(part))))
            ax.set(title=f"{group}: conditional modes{shown}", xlabel=f"random {what} (mode, 95% interval)",
                   ylabel="level, sorted by mode")
            ax.set_yticks(y[named], [str(part["grp"].iloc[i]) for i in named], fontsize=6)
        for ax in axes[panels:]:
            ax.set_visible(False)
        mark_simulated(fig, simulated)
    return fig


def _simulated_residuals_figure(fit, simulated: bool) -> Figure:
    from hlstudy.models.inference.quantile_residuals import simulated_residuals

    result = simulated_residuals(fit)
    ranef = fit.ranef
    effects = list(ranef.groupby(["grpvar", "term"], sort=False).groups)
    panels = 3 + len(effects)
    columns = min(3, panels)
    rows = int(np.ceil(panels / columns))
    with paper_style():
        fig = PaperFigure(figsize=(TEXT_WIDTH_IN, 2.1 * rows), layout="constrained")
        axes = fig.subplots(rows, columns, squeeze=False).ravel()
        r = np.sort(result.residuals)
        expected = (np.arange(1, len(r) + 1) - 0.5) / len(r)
        ax = axes[0]
        ax.scatter(expected, r, s=5, color=BLUE, linewidths=0)
        ax.plot([0, 1], [0, 1], color=GREY, lw=0.8)
        ax.set(title=f"Q-Q: simulated residuals (KS p = {result.ks_p:.3g})", xlabel="expected (uniform)",
               ylabel="observed residual", xlim=(0, 1), ylim=(0, 1))
        ax = axes[1]
        rank = stats.rankdata(result.predicted) / len(result.predicted)
        ax.scatter(rank, result.residuals, s=4, color=BLUE, alpha=0.4, linewidths=0)
        order = np.argsort(rank)
        bins = np.array_split(order, min(10, max(1, len(order) // 20)))
        centres = [float(np.mean(rank[b])) for b in bins]
        for q in (0.25, 0.5, 0.75):
            ax.axhline(q, color=GREY, lw=0.6, ls=":")
            ax.plot(centres, [float(np.quantile(result.residuals[b], q)) for b in bins], color="#D55E00", lw=0.9)
        ax.set(title="Residuals vs predicted", xlabel="prediction (rank, population level)",
               ylabel="simulated residual", xlim=(0, 1), ylim=(0, 1))
        ax = axes[2]
        ax.hist(result.simulated_dispersion, bins=30, color=GREY, alpha=0.6)
        ax.axvline(1.0, color=GREY, lw=0.8, ls=":")
        ax.axvline(result.dispersion, color="#D55E00", lw=1.2)
        ax.set(title=f"Dispersion {result.dispersion:.3f} (p = {result.dispersion_p:.3g})",
               xlabel="SD of y - prediction, over simulated", ylabel="simulations")
        low = min(result.simulated_dispersion.min(), result.dispersion)
        high = max(result.simulated_dispersion.max(), result.dispersion)
        ax.set_xlim(low - 0.05 * (high - low), high + 0.05 * (high - low))
        for ax, (group, term) in zip(axes[3:], effects, strict=False):
            _qq(ax, ranef.loc[(ranef["grpvar"] == group) & (ranef["term"] == term), "condval"],
                f"Normal Q-Q: {group} {term}")
        for ax in axes[panels:]:
            ax.set_visible(False)
        mark_simulated(fig, simulated)
    return fig
