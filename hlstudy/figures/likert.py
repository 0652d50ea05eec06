"""Likert items as diverging stacked bars centred on the neutral answer (Tables III and IV).

Each row is one item; the segments are the shares of raters giving each answer, with the
neutral answer split evenly across zero, so agreement extends to the right and
disagreement to the left.  The item mean +- SD is printed at the right end of each bar.
Under each observed bar a thin bar draws the shares the table's cumulative link mixed model
(``answer ~ item + (1 | rater)``, :func:`hlstudy.likert_model`) predicts for a new rater, so
the fit can be judged by eye.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from hlstudy.analyses.likert import likert_model, predicted_shares
from hlstudy.cohorts.questionnaires import LIKERT_TABLES, TABLE_TITLES, Item
from hlstudy.figures.style import SINGLE_COLUMN_IN, PaperFigure, mark_simulated, paper_style
from hlstudy.models.design import ModelError
from hlstudy.provenance import provenance_of

# ColorBrewer RdBu (5 classes), colour-blind safe; the neutral answer is light grey.
ANSWER_COLOURS = ("#CA0020", "#F4A582", "#D9D9D9", "#92C5DE", "#0571B0")
ANSWER_LABELS = ("Strongly disagree", "Disagree", "Neutral", "Agree", "Strongly agree")


def answer_shares(likert: pd.DataFrame, items: list[str], scale: tuple[int, int] = (1, 5)) -> pd.DataFrame:
    """Share (0-1) of raters giving each answer, one row per item, columns = answers.

    >>> answer_shares(pd.DataFrame({"item": ["q"] * 4, "score": [1, 2, 2, 5]}), ["q"]).loc["q"].tolist()
    [0.25, 0.5, 0.0, 0.0, 0.25]
    """
    answers = list(range(scale[0], scale[1] + 1))
    rows = {}
    for item in items:
        scores = likert.loc[likert["item"] == item, "score"].dropna().round().astype(int)
        counts = scores.value_counts().reindex(answers, fill_value=0)
        rows[item] = counts / max(int(counts.sum()), 1)
    return pd.DataFrame.from_dict(rows, orient="index", columns=answers).astype(float)


def predicted_answer_shares(likert: pd.DataFrame, items: list[str]) -> pd.DataFrame | None:
    """The shares (0-1) of each answer the model ``answer ~ item + (1 | rater)`` predicts for a
    new rater, one row per item (None where the model cannot be fitted: one rater, one answer).

    >>> import hlstudy as hl
    >>> q = hl.load_questionnaires()
    >>> shares = predicted_answer_shares(q, ["q_prefer_humanlike", "q_trust"])
    >>> shares.index.tolist(), bool(np.allclose(shares.sum(axis=1), 1))
    (['q_prefer_humanlike', 'q_trust'], True)
    """
    rows = likert[likert["item"].isin(items)]
    raters = (rows["cohort"].astype(str) + "/" + rows["rater"].astype(str)) if "cohort" in rows else rows["rater"]
    try:
        model = likert_model(rows.assign(rater_key=raters), answer="score", item="item", rater="rater_key",
                             items=[i for i in items if i in set(rows["item"])])
    except ModelError:
        return None
    shares = predicted_shares(model)
    shares.columns = [int(float(c)) for c in shares.columns]
    return shares.reindex(index=items, columns=range(1, 6), fill_value=0.0)


def likert_figure(likert: pd.DataFrame, codebook: dict[str, Item], *, simulated: bool | None = None,
                  predicted: bool = True) -> Figure:
    """One panel per Likert table (factors, collaboration) of diverging stacked bars; with
    ``predicted``, a thin bar under each of the model's predicted shares.

    ``simulated`` stamps SIMULATED DATA (default: the answers' provenance).

    >>> import hlstudy as hl
    >>> from hlstudy.cohorts.questionnaires import read_codebook
    >>> from hlstudy.paths import ProjectPaths
    >>> fig = likert_figure(hl.load_questionnaires(), read_codebook(ProjectPaths.discover().codebook))
    >>> [ax.get_title(loc="left") for ax in fig.axes], fig.get_suptitle()
    (['Factors influencing human-likeness', 'Collaboration-related statements'], 'SIMULATED DATA')
    """
    tables = [t for t in LIKERT_TABLES if any(i.table == t and i.kind == "likert" for i in codebook.values())]
    n_items = [sum(1 for i in codebook.values() if i.table == t and i.kind == "likert") for t in tables]
    with paper_style():
        fig = PaperFigure(figsize=(SINGLE_COLUMN_IN, 0.9 + 0.3 * sum(n_items) + 0.35 * len(tables)),
                     layout="constrained")
        axes = fig.subplots(len(tables), 1, sharex=True, squeeze=False,
                            gridspec_kw={"height_ratios": n_items})[:, 0]
        for ax, table in zip(axes, tables, strict=True):
            items = [c for c, i in codebook.items() if i.table == table and i.kind == "likert"]
            scale = codebook[items[0]].scale
            if scale != (1, 5):
                raise ValueError(f"the diverging bars need 1-5 items; {items[0]} has scale {scale}")
            shares = answer_shares(likert, items, scale) * 100
            model_shares = predicted_answer_shares(likert, items) if predicted else None
            rows = np.arange(len(items))[::-1]
            bars = [(shares, rows + (0.12 if model_shares is not None else 0.0),
                     0.5 if model_shares is not None else 0.7, "answer", 1.0)]
            if model_shares is not None:
                bars.append((model_shares * 100, rows - 0.3, 0.2, "predicted", 0.75))
            for values, at, height, kind, alpha in bars:
                left = -(values[1] + values[2]).to_numpy() - values[3].to_numpy() / 2
                for answer, colour in zip(values.columns, ANSWER_COLOURS, strict=True):
                    width = values[answer].to_numpy()
                    ax.barh(at, width, left=left, height=height, color=colour, edgecolor="white", linewidth=0.4,
                            alpha=alpha, gid=f"{kind}:{answer}")
                    left = left + width
            for row, item in zip(rows, items, strict=True):
                scores = likert.loc[likert["item"] == item, "score"].dropna()
                # 4 points right of the axes, so that a bar reaching 100 % never touches its label
                ax.annotate(f"{scores.mean():.2f} ± {scores.std(ddof=1):.2f}", xy=(1, row),
                            xycoords=("axes fraction", "data"), xytext=(4, 0), textcoords="offset points",
                            va="center", ha="left", fontsize=6.5, gid=f"mean:{item}")
            ax.set_yticks(rows, [codebook[i].label for i in items])
            ax.axvline(0, color="0.2", linewidth=0.6)
            ax.set_xlim(-100, 100)
            ax.set_title(TABLE_TITLES[table].replace("Mean Likert ratings (1-5) for ", "").capitalize(),
                         loc="left", fontsize=8)
            ax.tick_params(axis="y", length=0)
            ax.spines["left"].set_visible(False)
        ticks = np.arange(-100, 101, 50)
        axes[-1].set_xticks(ticks, [f"{abs(t)}" for t in ticks])
        axes[-1].set_xlabel("Share of raters (%)   disagree | agree")
        handles = [Patch(color=c, label=f"{k} {lab}") for k, (c, lab)
                   in enumerate(zip(ANSWER_COLOURS, ANSWER_LABELS, strict=True), start=1)]
        if predicted:
            handles.append(Patch(facecolor="0.55", alpha=0.75, label="thin bar: model (new rater)"))
        fig.legend(handles=handles, loc="outside lower center", ncols=3, frameon=False, fontsize=6.5)
        mark_simulated(fig, provenance_of(likert).simulated if simulated is None else simulated)
    return fig
