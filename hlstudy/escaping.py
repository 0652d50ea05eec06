"""Escaping by output format: whatever a rater typed or a lab passed on the command line is
shown as text in every file hlstudy writes, never run or reinterpreted.

* Markdown: ``<``, ``>``, ``&`` as entities (a renderer that passes HTML through shows them as
  text) and, in table cells, ``|`` as ``\\|``;
* LaTeX: every special character (``\\ { } $ & # ^ _ ~ %``);
* CSV for spreadsheets: a text cell that starts with ``= + - @``, a tab or a carriage return
  gets a leading ``'`` (OWASP's advice against formula injection); reading a canonical file
  back takes it off again (:func:`from_spreadsheet`), so ids survive the round trip;
* HTML attributes and text: :func:`html.escape` with quotes.
"""

from __future__ import annotations

import html
import re

import pandas as pd

_LATEX = {"\\": r"\textbackslash{}", "{": r"\{", "}": r"\}", "$": r"\$", "&": r"\&", "#": r"\#",
          "^": r"\textasciicircum{}", "_": r"\_", "~": r"\textasciitilde{}", "%": r"\%"}
_LATEX_PATTERN = re.compile("|".join(re.escape(c) for c in _LATEX))
FORMULA_START = ("=", "+", "-", "@", "\t", "\r")
_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")


_ENTITY_LIKE = re.compile(r"&(?=#?[A-Za-z0-9]+;)")


def markdown_text(text: object) -> str:
    """Text for a Markdown paragraph: ``<`` and ``>`` as entities (no HTML reaches a renderer), and
    ``&`` only where it would start an entity (``&lt;`` typed by a rater stays text); a plain
    ``&`` stays readable in the Markdown itself ("Nakagawa & Schielzeth").

    >>> markdown_text("<img src=x onerror=alert(1)> & co &lt;b&gt;")
    '&lt;img src=x onerror=alert(1)&gt; & co &amp;lt;b&amp;gt;'
    """
    return _ENTITY_LIKE.sub("&amp;", str(text)).replace("<", "&lt;").replace(">", "&gt;")


def markdown_cell(value: object) -> str:
    """A Markdown table cell: :func:`markdown_text`, ``|`` escaped, one line.

    >>> markdown_cell("a|b\\n<c>")
    'a\\\\|b &lt;c&gt;'
    """
    return markdown_text(value).replace("|", "\\|").replace("\r", " ").replace("\n", " ")


def latex_text(text: object) -> str:
    """Text for LaTeX with every special character escaped.

    >>> print(latex_text("50% of {a_b} ~ x^2 & #1 $ \\\\"))
    50\\% of \\{a\\_b\\} \\textasciitilde{} x\\textasciicircum{}2 \\& \\#1 \\$ \\textbackslash{}
    """
    return _LATEX_PATTERN.sub(lambda m: _LATEX[m.group()], str(text))


def html_text(text: object) -> str:
    """Text (or an attribute value) for HTML, quotes included.

    >>> html_text('x" autofocus onfocus="alert(1)')
    'x&quot; autofocus onfocus=&quot;alert(1)'
    """
    return html.escape(str(text), quote=True)


def spreadsheet_cell(value: object) -> object:
    """A CSV cell a spreadsheet will not run: text starting like a formula gets a ``'``
    (numbers, including negative ones, stay as they are).

    >>> [spreadsheet_cell(v) for v in ("=HYPERLINK(1)", "@SUM(A1)", "-3.5", "-x", "-", "R01", 2.5)]
    ["'=HYPERLINK(1)", "'@SUM(A1)", '-3.5', "'-x", '-', 'R01', 2.5]
    """
    if (isinstance(value, str) and value.startswith(FORMULA_START) and not _NUMBER.match(value.strip())
            and (len(value) > 1 or value in ("\t", "\r"))):  # a lone "-" (a unit, "none") is no formula
        return "'" + value
    return value


def _safe_column(values: pd.Series) -> pd.Series:
    """:func:`spreadsheet_cell` of every cell, each distinct text once (ids repeat on every row)."""
    if values.isna().any():  # a missing cell is no dictionary key: cell by cell
        return values.map(spreadsheet_cell)
    return values.map({v: spreadsheet_cell(v) for v in pd.unique(values)})


def to_spreadsheet(frame: pd.DataFrame) -> pd.DataFrame:
    """``frame`` with every text cell (and column name) made safe by :func:`spreadsheet_cell`
    (the same object when nothing needs it).

    >>> to_spreadsheet(pd.DataFrame({"rater": ["=1+1", "R2"]}))["rater"].tolist()
    ["'=1+1", 'R2']
    """
    columns = [c for c in frame.columns if frame[c].dtype == object or isinstance(frame[c].dtype, pd.StringDtype)]
    safe = {c: _safe_column(frame[c]) for c in columns}
    changed = {c: values for c, values in safe.items() if not values.equals(frame[c])}
    names = [spreadsheet_cell(c) if isinstance(c, str) else c for c in frame.columns]
    if not changed and names == list(frame.columns):
        return frame
    out = frame.copy()
    for column, values in changed.items():
        out[column] = values
    out.columns = names
    return out


def from_spreadsheet(values: pd.Series) -> pd.Series:
    """Text cells written by :func:`spreadsheet_cell`, read back as they were.

    >>> from_spreadsheet(pd.Series(["'=1+1", "'x", "R2"])).tolist()
    ['=1+1', "'x", 'R2']
    """
    try:
        if "'" not in "".join(values.to_numpy(dtype=object)):  # the common case: nothing was marked
            return values
    except TypeError:  # a cell that is not text: the checks below say what it is
        pass
    marked = values.str.startswith("'") & values.str[1:2].isin(list(FORMULA_START))
    return values.where(~marked, values.str[1:])
