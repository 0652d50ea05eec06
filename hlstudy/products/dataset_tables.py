"""Tables I and II as the paper lays them out, and beside the paper's printed values (the
``hlstudy tables`` command and the report's ``tables`` step)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from hlstudy.analyses.dataset_summary import LABELS, STATS
from hlstudy.paper import PAPER_TABLE_1, PAPER_TABLE_1_TEXT, PAPER_TABLE_2, PRINTED_DECIMALS
from hlstudy.products.paper import comparison_frame
from hlstudy.tables import Table


def _fmt(value: float | None, decimals: int | None) -> str:
    if decimals is None or value is None:
        return "--"
    return f"{value:.{decimals}f}"


def summary_table(summary: dict, name: str, caption: str) -> Table:
    """The paper-layout table (Metric x Mean, Std, Min, Max) of a Table I/II summary."""
    metrics = [m for m in LABELS if m in summary]
    values = pd.DataFrame(
        [[summary[m].get(s, np.nan) for s in STATS] for m in metrics],
        index=pd.Index([LABELS[m] for m in metrics], name="Metric"),
        columns=["Mean", "Std", "Min", "Max"],
    )
    display = pd.DataFrame(
        [[_fmt(summary[m].get(s), d) for s, d in zip(STATS, PRINTED_DECIMALS[m], strict=True)] for m in metrics],
        index=values.index, columns=values.columns,
    )
    return Table(name=name, caption=caption, values=values, display=display)


def comparison_table(summary: dict, paper: dict, name: str, caption: str, extra_paper: dict | None = None) -> Table:
    """:func:`hlstudy.products.paper.comparison_frame` as a writable :class:`~hlstudy.tables.Table`."""
    values = comparison_frame(summary, paper, extra_paper)
    display = pd.DataFrame({
        "Metric": [LABELS.get(m, m) for m in values["metric"]],
        "Statistic": values["statistic"],
        "These files": [f"{v:.{d + 1}f}" for v, d in zip(values["value"], values["decimals"], strict=True)],
        "Paper": [f"{p:.{d}f}" for p, d in zip(values["paper"], values["decimals"], strict=True)],
        "Difference": [f"{x:+.{d + 1}f}" for x, d in zip(values["difference"], values["decimals"], strict=True)],
        "Match": ["yes" if m else "NO" for m in values["match"]],
    })
    n_match = int(values["match"].sum())
    note = f"{n_match} of {len(values)} printed values reproduced at printed precision."
    return Table(name=name, caption=caption, values=values.drop(columns="decimals"), display=display, notes=(note,))


def dataset_tables(summaries: dict) -> list[Table]:
    """Tables I and II in the paper's layout plus their paper-vs-files comparisons.

    >>> import hlstudy as hl
    >>> tables = dataset_tables(hl.dataset_summaries(hl.load_demonstrations(), hl.load_generated()))
    >>> [t.name for t in tables]
    ['table_1_demonstrations', 'table_2_generated', 'table_1_vs_paper', 'table_2_vs_paper']
    """
    s1, s2 = summaries["table1"], summaries["table2"]
    return [
        summary_table(s1, "table_1_demonstrations",
                      "Statistical summary of the collected human demonstration dataset "
                      f"({s1['n_trajectories']} trajectories, {s1['n_participants']} participants)."),
        summary_table(s2, "table_2_generated",
                      "Statistical summary of the robot learning generated trajectory dataset "
                      f"({s2['n_trajectories']} trajectories)."),
        comparison_table(s1, PAPER_TABLE_1, "table_1_vs_paper", "Table I: paper vs. these files.", PAPER_TABLE_1_TEXT),
        comparison_table(s2, PAPER_TABLE_2, "table_2_vs_paper", "Table II: paper vs. these files."),
    ]
