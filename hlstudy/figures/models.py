"""Figures of the rating models: which model the bounded scores support.

:func:`model_fit_figure` draws the observed score distribution - with its piles at the
scale's ends as bars of their own - beside the distribution each fitted model implies
(:func:`hlstudy.analyses.bounded.implied_scores`): the Gaussian model spills past the ends,
the logit model after the squeeze spreads past them without ever landing on them, the
ordered beta model piles at them as the data do.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from hlstudy.figures.style import GREY, TEXT_WIDTH_IN, PaperFigure, mark_simulated, paper_style
from hlstudy.provenance import provenance_of
from hlstudy.scale import SCORE_BOUNDS

MODEL_COLOURS = {"Gaussian": "#0072B2", "logit squeeze": "#E69F00", "ordered beta": "#009E73"}
BIN_WIDTH = 5.0


def score_bins(scores: np.ndarray, bounds: tuple[float, float] = SCORE_BOUNDS,
               width: float = BIN_WIDTH) -> pd.Series:
    """Shares of the scores below the scale, exactly at its lower end, in bins of ``width``
    between, exactly at the upper end, and above it (labels ``< 0``, ``= 0``, ..., ``> 100``).

    >>> score_bins(np.array([-3.0, 0.0, 2.0, 50.0, 100.0]), width=50).to_dict()
    {'< 0': 0.2, '= 0': 0.2, '0-50': 0.2, '50-100': 0.2, '= 100': 0.2, '> 100': 0.0}
    """
    lo, hi = bounds
    scores = np.asarray(scores, dtype=float)
    edges = np.arange(lo, hi + width / 2, width)
    inside = scores[(scores > lo) & (scores < hi)]
    counts = np.histogram(inside, bins=edges)[0]
    labels = [f"{a:g}-{b:g}" for a, b in zip(edges[:-1], edges[1:], strict=True)]
    values = [np.sum(scores < lo), np.sum(scores == lo), *counts, np.sum(scores == hi), np.sum(scores > hi)]
    return pd.Series(np.asarray(values, dtype=float) / len(scores),
                     index=[f"< {lo:g}", f"= {lo:g}", *labels, f"= {hi:g}", f"> {hi:g}"])


def model_fit_figure(implied: pd.DataFrame, *, bounds: tuple[float, float] = SCORE_BOUNDS,
                     simulated: bool | None = None) -> Figure:
    """The observed scores (grey bars) and each model's implied scores (coloured steps), one
    panel per model; the ends of the scale and beyond are bars of their own.

    Parameters
    ----------
    implied : DataFrame
        Columns ``model`` (``observed`` and the models) and ``score``, as
        :func:`hlstudy.analyses.bounded.implied_scores` returns.
    bounds : (float, float)
        The scale's ends.
    simulated : bool, optional
        Stamp SIMULATED DATA (default: the frame's provenance).

    Examples
    --------
    >>> frame = pd.DataFrame({"model": ["observed"] * 3 + ["Gaussian"] * 3, "score": [0, 50, 100, -5, 50, 105]})
    >>> fig = model_fit_figure(frame, simulated=False)
    >>> [ax.get_title() for ax in fig.axes]
    ['Gaussian']
    """
    simulated = provenance_of(implied).simulated if simulated is None else bool(simulated)
    observed = score_bins(implied.loc[implied["model"] == "observed", "score"].to_numpy(), bounds)
    models = [m for m in MODEL_COLOURS if (implied["model"] == m).any()]
    with paper_style():
        fig = PaperFigure(figsize=(TEXT_WIDTH_IN, 2.4), layout="constrained")
        axes = fig.subplots(1, len(models), sharey=True, squeeze=False)[0]
        # the ends and beyond stand apart from the bins between, so the piles read as piles
        inner = len(observed) - 4
        # the bars past the ends sit far enough out that "100" and ">100" keep apart at 7 pt
        x = np.concatenate([[-8.0, -2.0], np.arange(inner) + 0.5, [inner + 1.0, inner + 7.0]])
        ticks = {x[0]: observed.index[0].replace(" ", ""), x[1]: f"{bounds[0]:g}",
                 inner / 2: f"{(bounds[0] + bounds[1]) / 2:g}", x[-2]: f"{bounds[1]:g}",
                 x[-1]: observed.index[-1].replace(" ", "")}
        for ax, model in zip(axes, models, strict=True):
            shares = score_bins(implied.loc[implied["model"] == model, "score"].to_numpy(), bounds)
            colour = MODEL_COLOURS[model]
            ax.bar(x, observed.to_numpy(), width=0.9, color=GREY, label="observed", gid="observed")
            ax.step(x[2:-2], shares.to_numpy()[2:-2], where="mid", color=colour, linewidth=1.2, label=model,
                    gid=f"model:{model}")
            ends = [0, 1, len(x) - 2, len(x) - 1]
            ax.plot(x[ends], shares.to_numpy()[ends], "o", color=colour, markersize=3.5, gid=f"ends:{model}")
            ax.set_title(model)
            ax.set_xticks(list(ticks), list(ticks.values()))

            at_ends = shares.iloc[[1, -2]].sum()
            past = shares.iloc[[0, -1]].sum()
            ax.text(0.03, 0.95, f"at the ends: {at_ends:.0%} (observed {observed.iloc[[1, -2]].sum():.0%})\n"
                                f"past the ends: {past:.0%}", transform=ax.transAxes, va="top", fontsize=6)
        axes[0].set_ylabel("Share of ratings")
        fig.supxlabel(f"Score; the bars at the ends are ratings exactly at a bound ({bounds[0]:g}, {bounds[1]:g}) "
                      f"or past it", fontsize=7)
        mark_simulated(fig, simulated)
    return fig
