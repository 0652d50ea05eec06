"""Numbers, named vectors and tables laid out as R prints them, and the HTML a notebook shows.

R users read results in R's layout; these helpers give it without R:

* :func:`r_format`: R's ``format(x, digits = d)`` of a numeric vector (one common number of
  decimals, the fewest that show every element to ``d`` significant digits);
* :func:`named_vector`: ``print()`` of a named vector (a names line over a values line, one
  common column width, wrapped at 80 characters);
* :func:`table_text`: a table with R's column formatting, ``NA`` printed as R's ``print.anova``
  prints it (blank), p-values as ``printCoefmat`` formats them, and the significance stars;
* :func:`html_block`: a result for Jupyter's ``_repr_html_``: its heading lines and its tables;
* :func:`counted`: "1 file", "12 files" in every message.
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence

import numpy as np
import pandas as pd

#: R's significance codes line, under every coefficient table.
SIGNIF_CODES = "Signif. codes:  0 '***' 0.001 '**' 0.01 '*' 0.05 '.' 0.1 ' ' 1"
#: R's ``.Machine$double.eps``: ``printCoefmat`` prints smaller p-values as ``< 2.2e-16``.
EPS_PVALUE = 2.220446049250313e-16
#: R's ``getOption("width")``.
WIDTH = 80


def _decimals(x: float, digits: int) -> int:
    """Decimals R needs to show ``x`` to ``digits`` significant digits (trailing zeros dropped)."""
    if x == 0 or not math.isfinite(x):
        return 0
    exponent = math.floor(math.log10(abs(x)))
    rounded = float(f"{x:.{digits - 1}e}")   # x to `digits` significant digits
    if rounded != 0 and math.floor(math.log10(abs(rounded))) > exponent:
        exponent += 1                          # 9.9996 rounds up to 10.00
    need = max(0, digits - 1 - exponent)
    while need > 0 and round(rounded, need - 1) == rounded:
        need -= 1
    return need


def _significant(x: float, digits: int) -> int:
    """Significant digits R needs to show ``x`` to ``digits`` of them (trailing zeros dropped)."""
    mantissa = f"{abs(x):.{digits - 1}e}".split("e")[0].replace(".", "").rstrip("0")
    return max(1, len(mantissa))


def r_format(values: Sequence[float] | np.ndarray, digits: int = 7, na: str = "NA") -> list[str]:
    """R's ``format(x, digits = digits)`` of a numeric vector: fixed notation with a common number
    of decimals (the fewest showing every element to ``digits`` significant digits), or scientific
    where that is narrower, as R chooses; right-aligned to one width.

    >>> r_format([251.405105, 10.467286], digits=4)
    ['251.41', ' 10.47']
    >>> r_format([24.7407, 5.9221, 25.5918], digits=4), r_format([1.5, float("nan")])
    (['24.741', ' 5.922', '25.592'], ['1.5', ' NA'])
    >>> r_format([7.0718e-10], digits=4), r_format([0.396836, 0.0014453, 0.466522], digits=4)
    (['7.072e-10'], ['0.396836', '0.001445', '0.466522'])
    """
    numbers = np.asarray(values, dtype=float)
    finite = [float(x) for x in numbers if math.isfinite(x)]
    decimals = max([_decimals(x, digits) for x in finite], default=0)
    fixed = [f"{x:.{decimals}f}" for x in finite]
    mantissa = max([_significant(x, digits) for x in finite if x != 0], default=1) - 1

    def sci(x: float) -> str:
        text = f"{x:.{mantissa}e}"
        head, exponent = text.split("e")
        return f"{head}e{exponent[0]}{exponent[1:].lstrip('0').zfill(2)}"

    scientific = [sci(x) for x in finite]
    use_sci = bool(finite) and max(len(t) for t in fixed) > max(len(t) for t in scientific)
    out = []
    for x in numbers:
        if math.isnan(x):
            out.append(na)
        elif math.isinf(x):
            out.append("Inf" if x > 0 else "-Inf")
        else:
            out.append(sci(x) if use_sci else f"{x:.{decimals}f}")
    width = max([len(s) for s in out], default=0)
    return [s.rjust(width) for s in out]


def stars(p: float) -> str:
    """R's significance stars.

    >>> stars(0.0004), stars(0.03), stars(0.2)
    ('***', '*', '')
    """
    if not math.isfinite(p):
        return ""
    return "***" if p < 0.001 else "**" if p < 0.01 else "*" if p < 0.05 else "." if p < 0.1 else ""


def named_vector(names: Sequence[str], cells: Sequence[str], gap: int = 1, width: int = WIDTH) -> list[str]:
    """``print()`` of a named vector: names over already formatted values, one common column
    width, ``gap`` spaces between cells, wrapped to ``width`` characters (R's trailing spaces left off).

    >>> named_vector(["(Intercept)", "Days"], r_format([251.405, 10.4673], 4), gap=2)
    ['(Intercept)         Days', '     251.41        10.47']
    """
    column = max([len(str(n)) for n in names] + [len(c) for c in cells] + [0])
    per_line = max(1, width // (column + gap))
    lines = []
    for start in range(0, len(cells), per_line):
        chunk = range(start, min(start + per_line, len(cells)))
        lines.append((" " * gap).join(str(names[i]).rjust(column) for i in chunk))
        lines.append((" " * gap).join(cells[i].rjust(column) for i in chunk))
    return lines


def zapsmall(values: np.ndarray, digits: int) -> np.ndarray:
    """R's ``zapsmall(x, digits)``: ``x`` rounded to ``digits - log10(max |x|)`` decimals (R 4.2).

    >>> zapsmall(np.array([1814.850470, 1783.097086]), 5).tolist()
    [1814.85, 1783.1]
    """
    finite = np.abs(values[np.isfinite(values)])
    if not finite.size or finite.max() == 0:
        return values
    return np.round(values, max(0, int(np.floor(digits - np.log10(finite.max()) + 0.5))))


def format_pval(p: Sequence[float] | np.ndarray, digits: int) -> list[str]:
    """R's ``format.pval(p, digits)`` as ``printCoefmat`` calls it: the p-values of exponent -3 or
    more (-4 too, when ``digits`` > 1) formatted together, the smaller ones together, those below
    machine epsilon as ``< 2.2e-16`` (fewer digits beside narrow neighbours, as R shortens it).

    >>> format_pval([1.789e-09, 0.0012118, 0.00054936, 0.000218], 3)
    ['1.79e-09', '0.001212', '0.000549', '0.000218']
    >>> format_pval([1e-20, 0.5], 3), format_pval([1e-20, 0.51234], 4)
    (['<2e-16', '0.5'], ['<2e-16', '0.5123'])
    """
    p = np.asarray(p, dtype=float)
    out = ["NA"] * len(p)
    finite = np.isfinite(p)
    tiny = finite & (p < EPS_PVALUE)
    with np.errstate(divide="ignore", invalid="ignore"):
        exponent = np.floor(np.log10(np.where(p > 0, p, 1e-50)))
    fixed = (exponent >= -3) | ((exponent == -4) & (digits > 1))
    rest = finite & ~tiny
    for group in (rest & fixed, rest & ~fixed):
        if group.any():
            for i, cell in zip(np.flatnonzero(group), r_format(p[group], digits), strict=True):
                out[i] = cell.strip()
    if tiny.any():
        small = max(1, digits - 2)
        sep = " " if small != 1 else ""
        if rest.any():
            width = max(len(out[i]) for i in np.flatnonzero(rest))
            if small > 1 and small + 6 > width:
                small = max(1, width - 7)
            sep = "" if small == 1 and width <= 6 else " "
        text = "<" + sep + r_format([EPS_PVALUE], small)[0].strip()
        for i in np.flatnonzero(tiny):
            out[i] = text
    return out


def table_text(frame: pd.DataFrame, digits: int = 5, *, p_column: str | None = None,
               integers: Sequence[str] = (), tests: Sequence[str] = (), blank_na: bool = True,
               row_names: bool = True, legend: bool = True) -> list[str]:
    """A table as R's ``printCoefmat`` / ``print.anova`` lay it out: each numeric column zapped
    (:func:`zapsmall`) and formatted by :func:`r_format` to ``digits``, a test statistic's column
    (``tests``) rounded to ``digits - 1`` decimals first, whole-number ``integers`` as such,
    the ``p_column`` as one vector to 4 digits with its stars and R's legend, NA blank (R's
    trailing spaces left off).

    >>> t = pd.DataFrame({"Chisq": [np.nan, 42.139], "Df": [np.nan, 2.0], "p": [np.nan, 7.07e-10]},
    ...                  index=["m0", "m1"])
    >>> print("\\n".join(table_text(t, 5, p_column="p", integers=["Df"], legend=False)))
        Chisq Df        p
    m0
    m1 42.139  2 7.07e-10 ***
    """
    columns: list[list[str]] = []
    headers = [str(c) for c in frame.columns]
    for name in frame.columns:
        values = frame[name]
        na = "" if blank_na else "NA"
        if name == p_column:
            cells = [na if c == "NA" else c for c in format_pval(values.to_numpy(dtype=float),
                                                                 max(1, min(5, digits - 1)))]
        elif name in integers:
            cells = [na if pd.isna(v) else str(int(round(float(v)))) for v in values]
        elif pd.api.types.is_numeric_dtype(values) and not pd.api.types.is_bool_dtype(values):
            x = values.to_numpy(dtype=float)
            x = np.round(x, max(1, min(5, digits - 1))) if name in tests else zapsmall(x, digits)
            cells = r_format(x, digits, na="NA")
            if blank_na:
                cells = ["" if c.strip() == "NA" else c for c in cells]
        else:
            cells = ["NA" if pd.isna(v) else str(v) for v in values]
        columns.append(cells)
    index = [str(i) for i in frame.index] if row_names else [""] * len(frame)
    index_width = max([len(i) for i in index] + [0])
    widths = [max([len(h)] + [len(c) for c in cells]) for h, cells in zip(headers, columns, strict=True)]
    text_columns = [not pd.api.types.is_numeric_dtype(frame[c]) for c in frame.columns]

    def cell(text: str, width: int, left: bool) -> str:
        return text.ljust(width) if left else text.rjust(width)

    marks = [stars(float(v)) if p_column is not None and not pd.isna(v) else ""
             for v in (frame[p_column] if p_column is not None else [np.nan] * len(frame))]
    lines = [" ".join([" " * index_width] + [cell(h, w, False) for h, w in zip(headers, widths, strict=True)])]
    for r in range(len(frame)):
        row = [index[r].ljust(index_width)] + [cell(columns[c][r], widths[c], text_columns[c])
                                               for c in range(len(headers))]
        lines.append((" ".join(row) + (f" {marks[r]}" if p_column is not None else "")).rstrip())
    if p_column is not None and legend:
        lines += ["---", SIGNIF_CODES]
    return lines


def counted(n: int, noun: str, plural: str | None = None) -> str:
    """A count with its noun in the right number, thousands separated.

    >>> counted(1, "file"), counted(12, "file"), counted(1500, "rater"), counted(2, "entry", "entries")
    ('1 file', '12 files', '1,500 raters', '2 entries')
    """
    return f"{n:,} {agree(n, noun, plural)}"


def agree(n: int, singular: str, plural: str | None = None) -> str:
    """The word that agrees with a count of ``n`` (a noun, or a verb: "is" / "are").

    >>> agree(1, "column"), agree(3, "column"), agree(1, "is", "are"), agree(2, "has", "have")
    ('column', 'columns', 'is', 'have')
    """
    return singular if n == 1 else plural or singular + "s"


def html_block(heading: Sequence[str], tables: Sequence[tuple[str, pd.DataFrame]] = (), notes: Sequence[str] = (),
               pre: Sequence[str] = ()) -> str:
    """A result as a notebook shows it: ``heading`` lines (the first bold), ``pre`` lines in a
    monospaced block, each ``(caption, frame)`` as an HTML table, the notes in italics; every
    text escaped.

    >>> html_block(["Type III Analysis of Variance Table"], [("", pd.DataFrame({"F": [1.5]}, index=["x"]))])[:60]
    '<div class="hlstudy-result"><p><b>Type III Analysis of Varia'
    """
    parts = ['<div class="hlstudy-result">']
    if heading:
        parts.append("<p><b>" + html.escape(heading[0]) + "</b>"
                     + "".join("<br>" + html.escape(line) for line in heading[1:]) + "</p>")
    if pre:
        parts.append("<pre>" + html.escape("\n".join(pre)) + "</pre>")
    for caption, frame in tables:
        if caption:
            parts.append(f"<p>{html.escape(caption)}</p>")
        parts.append(frame.to_html(float_format=lambda v: f"{v:.4g}", na_rep="", escape=True, border=0))
    if notes:
        parts.append("".join(f"<p><i>{html.escape(n)}</i></p>" for n in notes))
    parts.append("</div>")
    return "".join(parts)
