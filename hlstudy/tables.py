"""Writing result tables as CSV (unrounded), Markdown and LaTeX (booktabs).

Every table of the package goes through :func:`write_table`, so a table computed from a
simulated cohort carries the SIMULATED mark in all three forms.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from hlstudy.escaping import latex_text, markdown_cell, markdown_text
from hlstudy.provenance import SIMULATED_MARK


@dataclass(frozen=True)
class Table:
    """A result table: ``values`` (numbers, written unrounded to CSV) and ``display``
    (the same cells as printed text, for Markdown and LaTeX)."""

    name: str
    caption: str
    values: pd.DataFrame
    display: pd.DataFrame
    simulated: bool = False
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def full_caption(self) -> str:
        """Caption with the SIMULATED mark in front when the data are simulated."""
        return f"{SIMULATED_MARK} DATA. {self.caption}" if self.simulated else self.caption


def _escape_latex(text: str) -> str:
    # Every special character escaped (a rater's or a lab's text stays text), then the +- of
    # "mean +- SD" as the symbol.
    return latex_text(text).replace("+-", r"$\pm$").replace("±", r"$\pm$")


def render_markdown(table: Table) -> str:
    """The table as GitHub Markdown with its caption (and notes) above and below.

    >>> t = Table("t", "Cap", pd.DataFrame({"a": [1]}), pd.DataFrame({"a": ["1"]}))
    >>> print(render_markdown(t).splitlines()[2])
    | a |
    """
    display = table.display.reset_index() if table.display.index.name else table.display
    header = "| " + " | ".join(markdown_cell(c) for c in display.columns) + " |"
    rule = "|" + "|".join("---" for _ in display.columns) + "|"
    body = ["| " + " | ".join(markdown_cell(v) for v in row) + " |" for row in display.itertuples(index=False)]
    lines = [f"**{markdown_text(table.full_caption)}**", "", header, rule, *body]
    if table.notes:
        lines += ["", *[f"_{markdown_text(note)}_" for note in table.notes]]
    return "\n".join(lines) + "\n"


def render_latex(table: Table) -> str:
    """The table as a LaTeX ``table`` float with booktabs rules.

    >>> t = Table("t", "Cap", pd.DataFrame({"a": [1]}), pd.DataFrame({"a": ["1"]}))
    >>> "\\\\toprule" in render_latex(t)
    True
    """
    display = table.display.reset_index() if table.display.index.name else table.display
    columns = list(display.columns)
    spec = "l" + "c" * (len(columns) - 1)
    head = " & ".join(rf"\textbf{{{_escape_latex(str(c))}}}" for c in columns) + r" \\"
    body = [" & ".join(_escape_latex(str(v)) for v in row) + r" \\"
            for row in display.itertuples(index=False)]
    lines = [
        r"\begin{table}[h]",
        r"\centering",
        rf"\caption{{{_escape_latex(table.full_caption)}}}",
        rf"\label{{tab:{table.name}}}",
        rf"\begin{{tabular}}{{{spec}}}",
        r"\toprule",
        head,
        r"\midrule",
        *body,
        r"\bottomrule",
        r"\end{tabular}",
    ]
    for note in table.notes:
        lines.append(rf"\par\smallskip\footnotesize {_escape_latex(note)}")
    lines.append(r"\end{table}")
    return "\n".join(lines) + "\n"


def write_table(table: Table, folder) -> list[Path]:
    """Write ``<name>.csv`` (unrounded values), ``<name>.md`` and ``<name>.tex`` atomically
    into ``folder`` (a path or an :class:`hlstudy.outputs.OutputFolder`).

    A simulated table's CSV gets a first column ``data`` = ``SIMULATED`` so the mark
    survives any spreadsheet; on a modified dataset every form says MODIFIED DATASET too.
    Returns the paths written.
    """
    from dataclasses import replace

    from hlstudy.outputs import MODIFIED_MARK, OutputFolder

    out = OutputFolder.of(folder)
    values = table.values.reset_index() if table.values.index.name else table.values.copy()
    if table.simulated:
        values.insert(0, "data", SIMULATED_MARK)
    shown = replace(table, caption=f"{MODIFIED_MARK}. {table.caption}") if out.modified_dataset else table
    return [out.write_csv(f"{table.name}.csv", values, index=False, float_format="%.10g"),
            out.write_text(f"{table.name}.md", render_markdown(shown)),
            out.write_text(f"{table.name}.tex", render_latex(shown))]


def write_tables(tables: list[Table], folder) -> list[Path]:
    """:func:`write_table` for each table; all paths written, in order."""
    from hlstudy.outputs import OutputFolder

    out = OutputFolder.of(folder)
    return [path for table in tables for path in write_table(table, out)]


def interval(lo: float, hi: float, digits: int = 2) -> str:
    """A confidence interval as the tables print it.

    >>> interval(-0.5, 2.25)
    '[-0.50, 2.25]'
    """
    return f"[{lo:.{digits}f}, {hi:.{digits}f}]"
