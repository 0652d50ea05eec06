"""Figures of the human-likeness scores: the 52-character boxplot (Fig. 6) and per case.

They take the tidy ratings frame of :func:`hlstudy.load_ratings` (columns ``char_id``,
``case``, ``score`` in 0-100).  :func:`boxplot` draws on an Axes and returns it, as seaborn's
functions do; the ``*_figure`` functions make the report's figures.  A figure of SIMULATED
ratings (their provenance) is stamped so.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from scipy.stats import gaussian_kde

from hlstudy.characters import CHARACTERS
from hlstudy.figures.style import (
    CASE_COLOURS,
    SINGLE_COLUMN_IN,
    TEXT_WIDTH_IN,
    PaperFigure,
    mark_simulated,
    paper_style,
)
from hlstudy.provenance import provenance_of
from hlstudy.scale import NEUTRAL_SCORE

SCORE_LABEL = "Human-likeness score (0-100)"
JITTER_SEED = 0  # jitter is cosmetic, but seeded so a figure's bytes do not change


def _jitter(n: int, width: float, rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(-width, width, size=n)


def _neutral_line(ax) -> None:
    ax.axhline(NEUTRAL_SCORE, color="0.35", linestyle="--", linewidth=0.6, zorder=0.5)


def _is_simulated(simulated: bool | None, *data: object) -> bool:
    return provenance_of(*data).simulated if simulated is None else bool(simulated)


def boxplot(data: pd.DataFrame, *, score: str = "score", character: str = "char_id", ax: Axes | None = None,
            simulated: bool | None = None) -> Axes:
    """The paper's Fig. 6: one box per character in registry order, raw points jittered on top.

    Parameters
    ----------
    data : DataFrame
        One row per rating, scores on 0-100.
    score, character : str
        Its columns (characters as registry ids).
    ax : matplotlib Axes, optional
        Where to draw (default: a new figure, 7.16 x 2.5 in, the paper's text width).
    simulated : bool, optional
        Stamp SIMULATED DATA on the figure (default: the data's provenance).

    Returns
    -------
    Axes
        The axes drawn on (``ax.figure`` is the figure).

    Notes
    -----
    Uppercase boxes are blue and lowercase vermillion (Okabe-Ito); the dashed line marks the
    neutral 50.  A character without ratings keeps its slot, so the x axis always has 52.
    Boxes without fliers: every rating is drawn as a point (jitter seeded, so the image's
    bytes do not change between runs).

    Examples
    --------
    >>> import hlstudy as hl
    >>> ax = hl.boxplot(hl.load_ratings())
    >>> len(ax.get_xticklabels()), ax.get_ylabel(), ax.figure.get_suptitle()
    (52, 'Human-likeness score (0-100)', 'SIMULATED DATA')
    """
    rng = np.random.default_rng(JITTER_SEED)
    by_char = {c: g[score].to_numpy(float) for c, g in data.groupby(data[character].astype(str))}
    with paper_style():
        if ax is None:
            ax = PaperFigure(figsize=(TEXT_WIDTH_IN, 2.5), layout="constrained").add_subplot()
        positions = np.arange(1, len(CHARACTERS) + 1)
        values = [by_char.get(c.char_id, np.array([])) for c in CHARACTERS]
        boxes = ax.boxplot(values, positions=positions, widths=0.62, patch_artist=True, showfliers=False,
                           medianprops={"color": "black", "linewidth": 0.8},
                           whiskerprops={"linewidth": 0.6}, capprops={"linewidth": 0.6},
                           boxprops={"linewidth": 0.6})
        for patch, c in zip(boxes["boxes"], CHARACTERS, strict=True):
            patch.set_facecolor(CASE_COLOURS[c.case])
            patch.set_alpha(0.55)
            patch.set_gid(f"box:{c.char_id}")
        for pos, points, c in zip(positions, values, CHARACTERS, strict=True):
            if len(points):
                ax.scatter(pos + _jitter(len(points), 0.18, rng), points, s=2.5, linewidths=0,
                           color=CASE_COLOURS[c.case], alpha=0.9, zorder=3, gid=f"points:{c.char_id}")
        _neutral_line(ax)
        ax.set_xticks(positions, [c.glyph for c in CHARACTERS])
        ax.tick_params(axis="x", length=0, pad=2)
        ax.set_xlim(0.3, len(CHARACTERS) + 0.7)
        ax.set_ylim(-2, 102)
        ax.set_ylabel(SCORE_LABEL)
        ax.set_xlabel("Character")
        ax.legend(handles=[Patch(facecolor=CASE_COLOURS[k], alpha=0.55, label=k) for k in CASE_COLOURS],
                  loc="lower left", bbox_to_anchor=(0.0, 1.0), ncols=2, frameon=False, borderaxespad=0.2)
        mark_simulated(ax.figure, _is_simulated(simulated, data))
    return ax


def boxplot_figure(ratings: pd.DataFrame, simulated: bool | None = None, title: str | None = None) -> Figure:
    """:func:`boxplot` on a figure of its own (the report's ``fig6_boxplot``).

    >>> import hlstudy as hl
    >>> boxplot_figure(hl.load_ratings()).get_size_inches().tolist()
    [7.16, 2.5]
    """
    ax = boxplot(ratings, simulated=simulated)
    if title:
        with paper_style():
            ax.set_title(title)
    return ax.figure


def cases_figure(ratings: pd.DataFrame, simulated: bool | None = None) -> Figure:
    """Scores per case as a raincloud: half-violin, box with mean, jittered raw points.

    >>> fig = cases_figure(pd.DataFrame({"case": ["Uppercase", "Lowercase"] * 20,
    ...                                  "score": np.linspace(10, 90, 40)}))
    >>> [t.get_text() for t in fig.axes[0].get_xticklabels()]
    ['Uppercase', 'Lowercase']
    """
    rng = np.random.default_rng(JITTER_SEED)
    grid = np.linspace(0, 100, 201)
    with paper_style():
        fig = PaperFigure(figsize=(SINGLE_COLUMN_IN, 2.4), layout="constrained")
        ax = fig.add_subplot()
        for pos, case in enumerate(CASE_COLOURS):
            values = ratings.loc[ratings["case"] == case, "score"].to_numpy(float)
            colour = CASE_COLOURS[case]
            if len(values) > 1 and np.ptp(values) > 0:
                density = gaussian_kde(values)(grid)
                density = 0.38 * density / density.max()
                ax.fill_betweenx(grid, pos - 0.05, pos - 0.05 - density, color=colour, alpha=0.45,
                                 linewidth=0, gid=f"cloud:{case}")
            if len(values):
                ax.boxplot([values], positions=[pos], widths=0.08, showfliers=False, patch_artist=True,
                           boxprops={"facecolor": "white", "linewidth": 0.6},
                           medianprops={"color": "black", "linewidth": 0.8},
                           whiskerprops={"linewidth": 0.6}, capprops={"linewidth": 0})
                ax.scatter(pos + 0.14 + _jitter(len(values), 0.07, rng), values, s=2, linewidths=0,
                           color=colour, alpha=0.6, zorder=3, gid=f"points:{case}")
                mean = float(values.mean())
                ax.plot([pos], [mean], marker="D", markersize=3, color="black", zorder=4)
                ax.annotate(f"M = {mean:.1f}\nn = {len(values)}", (pos + 0.28, mean), fontsize=6.5,
                            va="center", ha="left")
        _neutral_line(ax)
        # the points and the diamond say different things: the legend says which
        ax.legend(handles=[Line2D([], [], marker="o", linestyle="", markersize=2.5, color="0.45", label="a rating"),
                           Line2D([], [], marker="D", linestyle="", markersize=3, color="black", label="mean")],
                  loc="lower left", frameon=False, fontsize=6.5, handletextpad=0.2)
        ax.set_xticks(range(len(CASE_COLOURS)), list(CASE_COLOURS))
        ax.set_xlim(-0.6, len(CASE_COLOURS) - 0.1)
        ax.set_ylim(-2, 102)
        ax.set_ylabel(SCORE_LABEL)
        mark_simulated(fig, _is_simulated(simulated, ratings))
    return fig


def power_figure(tables: dict[str, pd.DataFrame], simulated: bool = False) -> Figure:
    """Power against the number of raters, one line per planned effect, MC 95 % intervals.

    ``tables`` maps a label (e.g. ``"case difference 3 points"``) to a
    :func:`hlstudy.analyses.power.simulate_power` table.

    >>> t = pd.DataFrame({"n_raters": [10, 20], "power": [0.4, 0.8], "ci95_low": [0.3, 0.7], "ci95_high": [0.5, 0.9]})
    >>> power_figure({"effect": t}).axes[0].get_ylabel()
    'Power'
    """
    markers = ("o", "s", "^", "D")
    colours = ("#000000", "#009E73", "#CC79A7", "#E69F00")
    with paper_style():
        fig = PaperFigure(figsize=(SINGLE_COLUMN_IN, 2.3), layout="constrained")
        ax = fig.add_subplot()
        for i, (label, table) in enumerate(tables.items()):
            x, p = table["n_raters"].to_numpy(), table["power"].to_numpy()
            err = np.vstack([p - table["ci95_low"].to_numpy(), table["ci95_high"].to_numpy() - p])
            ax.errorbar(x, p, yerr=err, marker=markers[i % 4], markersize=3.5, capsize=2, linewidth=0.9,
                        color=colours[i % 4], label=label, gid=f"power:{label}")
        ax.axhline(0.8, color="0.5", linewidth=0.6, linestyle="--")
        ax.set_ylim(0, 1.02)
        ax.set_xlabel("Raters in the next cohort")
        ax.set_ylabel("Power")
        ax.legend(frameon=False, loc="lower right")
        mark_simulated(fig, simulated)
    return fig
