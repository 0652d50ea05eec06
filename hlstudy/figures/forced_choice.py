"""The figure of a forced-choice cohort (:func:`hlstudy.analyse_forced_choice`): per character, the
share of its robot drawing's and its human demonstrations' answers that said "human", with Wilson
95 % intervals, in the registry's order and at the chance line; beside it each rater's sensitivity
d' against their criterion.  A figure of SIMULATED answers is stamped so.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from hlstudy.characters import CHAR_IDS, get_character
from hlstudy.figures.style import GREY, TEXT_WIDTH_IN, PaperFigure, mark_simulated, paper_style

#: Robot drawings vermillion, human demonstrations blue (Okabe-Ito, as the case colours).
SOURCE_COLOURS = {"robot": "#D55E00", "human": "#0072B2"}
SOURCE_LABELS = {"human": "human demonstrations", "robot": "robot drawing (GMM+GMR)"}


def forced_choice_figure(result, *, simulated: bool | None = None) -> Figure:
    """Shares judged human per character and source (with Wilson 95 % intervals), and d' against the
    criterion per rater, for a :class:`~hlstudy.analyses.forced_choice.ForcedChoiceResult`.

    Examples
    --------
    >>> import numpy as np, pandas as pd, hlstudy as hl
    >>> rng = np.random.default_rng(1)
    >>> rows = [(f"r{r}", f"{s}-{c}", c, s, int(rng.random() < 0.6)) for r in range(12)
    ...         for c in ("A_Uppercase", "B_Lowercase") for s in ("human", "robot")]
    >>> d = pd.DataFrame(rows, columns=["rater", "stimulus", "char_id", "source", "answer"])
    >>> fig = forced_choice_figure(hl.analyse_forced_choice(d))
    >>> [ax.get_ylabel() for ax in fig.axes]
    ['judged human (share of answers)', 'criterion c (< 0: towards "human")']
    """
    shares, raters = result.shares, result.raters
    simulated = result.simulated if simulated is None else bool(simulated)
    order = [c for c in CHAR_IDS if c in set(shares["char_id"])]
    position = {c: i for i, c in enumerate(order)}
    with paper_style():
        fig = PaperFigure(figsize=(TEXT_WIDTH_IN, 2.6), layout="constrained")
        grid = fig.add_gridspec(1, 4)
        ax = fig.add_subplot(grid[0, :3])
        for k, source in enumerate(("human", "robot")):
            part = shares[shares["source"] == source]
            x = np.array([position[c] for c in part["char_id"]]) + (k - 0.5) * 0.3
            ax.errorbar(x, part["share"], yerr=[part["share"] - part["ci_low"], part["ci_high"] - part["share"]],
                        fmt="o", ms=2.5, color=SOURCE_COLOURS[source], ecolor=SOURCE_COLOURS[source],
                        elinewidth=0.5, capsize=0)
        ax.axhline(0.5, color=GREY, lw=0.6, ls="--", zorder=0.5)
        ax.set_xticks(range(len(order)), [get_character(c).glyph for c in order], fontsize=6)
        ax.set(xlim=(-0.8, len(order) - 0.2), ylim=(0, 1), ylabel="judged human (share of answers)",
               xlabel="character (registry order)")
        ax.legend(handles=[Line2D([], [], marker="o", ls="", color=SOURCE_COLOURS[s], ms=3, label=label)
                           for s, label in SOURCE_LABELS.items()], frameon=False, loc="lower right", fontsize=6)
        ax = fig.add_subplot(grid[0, 3])
        ax.scatter(raters["d_prime"], raters["criterion"], s=6, color=GREY, linewidths=0)
        ax.axvline(0, color=GREY, lw=0.6, ls="--")
        ax.axhline(0, color=GREY, lw=0.6, ls="--")
        ax.set(xlabel="sensitivity d'", ylabel='criterion c (< 0: towards "human")',
               title=f"{len(raters)} raters")
        mark_simulated(fig, simulated)
    return fig
