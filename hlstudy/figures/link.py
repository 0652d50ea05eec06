"""Figures of the feature-rating link: a forest plot of standardised effects and scatter
plots of per-character mean score against the top features, with glyphs as markers."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from hlstudy.characters import get_character
from hlstudy.display import counted
from hlstudy.figures.style import (
    CASE_COLOURS,
    SINGLE_COLUMN_IN,
    TEXT_WIDTH_IN,
    PaperFigure,
    mark_simulated,
    paper_style,
)
from hlstudy.kinematics.features import feature_label

SIGNIFICANT_FDR = 0.05


def forest_plot(table: pd.DataFrame, *, ax: Axes | None = None, simulated: bool = False) -> Axes:
    """Effect of one SD of each feature on the score (points) with its 95 % CI, sorted.

    Parameters
    ----------
    table : DataFrame
        :attr:`hlstudy.analyses.link.LinkResult.table` (index the feature; ``estimate``,
        ``ci95_low``, ``ci95_high``, ``p_fdr``, ``n_characters``).
    ax : matplotlib Axes, optional
        Where to draw (default: a new single-column figure sized to the features).
    simulated : bool
        Stamp SIMULATED DATA on the figure.

    Returns
    -------
    Axes
        Filled markers: Benjamini-Hochberg adjusted p < 0.05; open markers otherwise.

    Examples
    --------
    >>> t = pd.DataFrame({"estimate": [1.0, -2.0], "ci95_low": [0.0, -3.0], "ci95_high": [2.0, -1.0],
    ...                   "p_fdr": [0.2, 0.01], "n_characters": [52, 44]}, index=["a", "b"])
    >>> [x.get_text() for x in forest_plot(t).get_yticklabels()]
    ['b (n = 44)', 'a']
    >>> t.index = ["ldlj", "force_var_n2"]; [x.get_text() for x in forest_plot(t).get_yticklabels()]
    ['Force variance (n = 44)', 'Smoothness (LDLJ)']
    """
    t = table.dropna(subset=["estimate"]).sort_values("estimate")
    with paper_style():
        if ax is None:
            ax = PaperFigure(figsize=(SINGLE_COLUMN_IN, 0.9 + 0.2 * len(t)), layout="constrained").add_subplot()
        rows = np.arange(len(t))
        ax.hlines(rows, t["ci95_low"], t["ci95_high"], color="0.25", linewidth=0.8, gid="ci")
        significant = (t["p_fdr"] < SIGNIFICANT_FDR).to_numpy()
        ax.scatter(t["estimate"][significant], rows[significant], s=16, color="black", zorder=3, gid="significant",
                   label=f"p (BH) < {SIGNIFICANT_FDR:g}")
        ax.scatter(t["estimate"][~significant], rows[~significant], s=16, facecolors="white", edgecolors="black",
                   linewidths=0.8, zorder=3, gid="not-significant", label=f"p (BH) ≥ {SIGNIFICANT_FDR:g}")
        ax.axvline(0, color="0.5", linewidth=0.6, linestyle="--")
        labels = [feature_label(name, unit=False) if int(n) == int(t["n_characters"].max())
                  else f"{feature_label(name, unit=False)} (n = {int(n)})"
                  for name, n in zip(t.index, t["n_characters"], strict=True)]
        ax.set_yticks(rows, labels)
        ax.set_ylim(-0.7, len(t) - 0.3)
        ax.set_xlabel("Score change per SD of the feature (points, 95% CI)")
        ax.tick_params(axis="y", length=0)
        ax.spines["left"].set_visible(False)
        ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncols=2,
                  frameon=False, fontsize=6.5, handletextpad=0.3, borderaxespad=0.2)
        mark_simulated(ax.figure, simulated)
    return ax


def forest_figure(table: pd.DataFrame, simulated: bool = False) -> Figure:
    """:func:`forest_plot` on a figure of its own (the report's ``link_forest``)."""
    return forest_plot(table, simulated=simulated).figure


def swarm_positions(x: np.ndarray, y: np.ndarray, glyph_x: float, glyph_y: float,
                    bounds: tuple[float, float] | None = None) -> np.ndarray:
    """x positions at which glyphs of size ``glyph_x`` by ``glyph_y`` (data units) do not
    touch: each point, in order of y, keeps its x unless a glyph already placed there is
    closer than ``glyph_y`` in y and ``glyph_x`` in x; then it moves to the nearest free
    offset (+1, -1, +2, ... glyph widths) that stays within ``bounds`` (a share of 1 is never
    drawn past 1).  Points whose glyphs do not touch stay put.

    >>> swarm_positions(np.array([1.0, 1.0, 1.0, 0.0]), np.array([50.0, 50.5, 51.0, 50.0]), 0.1, 1.0).round(2)
    array([1. , 1.1, 1. , 0. ])
    >>> swarm_positions(np.array([1.0, 1.0]), np.array([50.0, 50.5]), 0.1, 1.0, bounds=(0.0, 1.0)).round(2)
    array([1. , 0.9])
    """
    lo, hi = bounds if bounds is not None else (-np.inf, np.inf)
    placed_x: list[float] = []
    placed_y: list[float] = []
    out = x.astype(float).copy()
    for i in np.argsort(y, kind="stable"):
        candidate = x[i]
        for k in (0, 1, -1, 2, -2, 3, -3, 4, -4, 5, -5, 6, -6, 7, -7, 8, -8):
            candidate = x[i] + k * glyph_x
            if not lo - 1e-12 <= candidate <= hi + 1e-12:
                continue
            if all(abs(candidate - px) >= glyph_x * 0.999 or abs(y[i] - py) >= glyph_y
                   for px, py in zip(placed_x, placed_y, strict=True)):
                break
        out[i] = candidate
        placed_x.append(candidate)
        placed_y.append(float(y[i]))
    return out


def scatter_figure(per_character: pd.DataFrame, features: list[str], table: pd.DataFrame,
                   simulated: bool = False) -> Figure:
    """Per-character mean score against each feature; each character drawn as its glyph in its
    case's colour (a legend says which); glyphs that would overlap move sideways within the feature's range.

    ``per_character``: index char_id, a ``mean_score`` column and the feature columns.
    """
    with paper_style():
        width = SINGLE_COLUMN_IN if len(features) == 1 else TEXT_WIDTH_IN
        fig = PaperFigure(figsize=(width, 2.4), layout="constrained")
        axes = fig.subplots(1, len(features), sharey=True, squeeze=False)[0]
        low, high = per_character["mean_score"].min(), per_character["mean_score"].max()
        y_range = (high - low) + 4
        for ax, name in zip(axes, features, strict=True):
            data = per_character[[name, "mean_score"]].dropna()
            span = float(data[name].max() - data[name].min()) or 1.0
            # Characters with equal or close values (a contact share of exactly 1) would stack into one unreadable
            # column: glyphs that would touch move sideways, as in a beeswarm, but never past the feature's range
            # (a share stays within 0-1); the panel says how many moved.
            panel_in = (width - 0.5) / len(features)
            x_values, y_values = data[name].to_numpy(float), data["mean_score"].to_numpy(float)
            x_shown = swarm_positions(x_values, y_values, glyph_x=span * 1.12 * 0.085 / panel_in,
                                      glyph_y=y_range * 0.095 / 1.7, bounds=(x_values.min(), x_values.max()))
            for char_id, shown, y in zip(data.index, x_shown, y_values, strict=True):
                c = get_character(str(char_id))
                ax.text(shown, y, c.glyph, ha="center", va="center", fontsize=7, color=CASE_COLOURS[c.case],
                        gid=f"glyph:{char_id}")
            moved = int(np.sum(x_shown != x_values))
            pad_x = 0.06 * span
            ax.set_xlim(data[name].min() - pad_x, data[name].max() + pad_x)
            if moved:
                ax.text(0.02, 0.02, f"{counted(moved, 'glyph')} moved sideways so that none overlap",
                        transform=ax.transAxes, fontsize=5.5, color="0.4", gid="swarm-note")
            ax.set_xlabel(feature_label(name))
            row = table.loc[name]
            ax.set_title(f"Spearman ρ = {row['spearman_rho']:.2f} [{row['spearman_ci95_low']:.2f}, "
                         f"{row['spearman_ci95_high']:.2f}]", fontsize=7)
        axes[0].set_ylim(low - 2, high + 2)
        axes[0].set_ylabel("Mean score of the character")
        axes[0].legend(handles=[Line2D([], [], linestyle="", marker="s", markersize=4, color=CASE_COLOURS[case],
                                       label=case) for case in ("Uppercase", "Lowercase")],
                       loc="lower right", frameon=False, fontsize=6, handletextpad=0.2, borderaxespad=0.2)
        mark_simulated(fig, simulated)
    return fig
