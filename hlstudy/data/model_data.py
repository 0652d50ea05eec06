"""Any table a user wants to model (``hlstudy model --formula ... --data FILE``), read as
``cohort add`` reads a file (:func:`hlstudy.cohorts.formats.text.read_grid`), with its mistakes
caught instead of passed on.

* CSV / TSV / TXT or ``.xlsx`` (``sheet``), at most 256 MB; UTF-8 (or UTF-16/32 with a BOM; a file
  in another encoding is read as Windows-1252 with a note naming where); the delimiter (``,``,
  ``;``, tab) found from the header, and with ``;`` or tab a decimal comma (``44,5``) read as a number;
* ``attrs["read_as"]`` says how the file was read, in one line the command prints;
* empty cells and ``NA`` (also ``n/a``, ``null``, ``none``, ``nan``: what ``cohort add`` reads as
  missing) are missing values (the model drops such rows and says so);
* a column of numbers with a few cells that are not numbers (``12,5`` in a comma-separated file,
  ``?``, ``7 pts``) is an error naming the row and the column - pandas would quietly make it
  text, and a model would then treat the covariate as a factor with one level per value;
* a header with an empty or repeated column name is an error.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.cohorts.formats.text import MISSING_WORDS, ReadLimits, parse_numbers, read_grid, reading_as
from hlstudy.display import agree
from hlstudy.errors import InputFileError

#: A column is numbers when at least this share of its filled cells are (the rest: errors).
NUMERIC_SHARE = 0.9


def read_model_data(path: str | Path, limits: ReadLimits | None = None, sheet: str | None = None) -> pd.DataFrame:
    """A delimited text file or an ``.xlsx`` sheet as a frame: numeric columns as floats, the
    others as text; ``attrs["read_as"]`` says how it was read, ``attrs["notes"]`` what a reader
    must know (an encoding that is not UTF-8).

    >>> import tempfile
    >>> p = Path(tempfile.mkdtemp()) / "d.csv"
    >>> _ = p.write_text("y;g;x\\n1,5;a;2\\nNA;b;\\n")
    >>> frame = read_model_data(p)
    >>> frame.to_dict("list"), frame.attrs["read_as"]
    ({'y': [1.5, nan], 'g': ['a', 'b'], 'x': [2.0, nan]}, 'read as UTF-8, semicolon-separated (sniffed from the \
header line), decimal comma or point')
    """
    path = Path(path)
    limits = limits or ReadLimits()
    if not path.exists():
        raise InputFileError(path, "no such file")
    grid = read_grid(path, sheet, limits)
    cells = grid.cells
    if cells.empty:
        raise InputFileError(path, "the file is empty")
    names = [str(c).strip() for c in cells.iloc[0]]
    seen: set[str] = set()
    for i, name in enumerate(names):
        if not name:
            raise InputFileError(path, f"column {i + 1} of the header has no name")
        if name in seen:
            raise InputFileError(path, f"the column name {name!r} appears twice in the header")
        seen.add(name)
    data = cells.iloc[1:].reset_index(drop=True)
    lines = grid.lines[1:]
    if data.empty:
        raise InputFileError(path, "the table has a header but no rows")
    out = {}
    for position, name in enumerate(names):
        text = data[position].astype(str).str.strip()
        filled = ~text.str.lower().isin(MISSING_WORDS)
        numbers, _ = parse_numbers(text.where(filled, ""), grid.decimal_comma)
        bad = filled.to_numpy() & np.isnan(numbers)
        if filled.any() and not bad.any():
            out[name] = numbers
        elif filled.any() and (~bad[filled.to_numpy()]).mean() >= NUMERIC_SHARE:
            row = int(np.flatnonzero(bad)[0])
            raise InputFileError(path, f"not a number: {text.iloc[row]!r} (the column's other cells are numbers; "
                                       f"write NA or leave it empty for a missing value; {_how(grid)})",
                                 row=row + 1, column=name, line=int(lines[row]))
        else:
            out[name] = text.where(filled, None).to_numpy(dtype=object)
    frame = pd.DataFrame(out)
    frame.attrs["read_as"] = _how(grid)
    frame.attrs["notes"] = [f"{grid.encoding_note}: read as Windows-1252"] if grid.encoding_note else []
    return frame


def _how(grid) -> str:
    if grid.kind == "xlsx":
        return "read as an .xlsx sheet"
    return reading_as(grid.encoding, grid.delimiter)


def set_factors(frame: pd.DataFrame, factors: list[str] | tuple[str, ...] = (),
                levels: dict[str, list[str]] | None = None, source: str = "the data") -> pd.DataFrame:
    """``frame`` with the ``factors`` columns made factors (a number-coded group, R's ``factor(x)``:
    levels sorted as numbers) and each ``levels`` column's levels in the order given (R's
    ``factor(x, levels = c(...))``: the first is the reference); the frame given is not changed.
    A level named that is not in the column, or a value of the column not named, is an error.

    >>> d = pd.DataFrame({"dose": [10.0, 2.0, 2.0], "g": ["b", "a", "c"]})
    >>> out = set_factors(d, ["dose"], {"g": ["c", "a", "b"]})
    >>> list(out["dose"].cat.categories), list(out["g"].cat.categories)
    (['2', '10'], ['c', 'a', 'b'])
    """
    levels = dict(levels or {})
    unknown = [c for c in [*factors, *levels] if c not in frame.columns]
    if unknown:
        raise InputFileError(Path(source), f"--factor / --levels name {unknown}: no such column (columns: "
                                           f"{', '.join(map(str, frame.columns[:30]))})")
    out = frame.copy()
    for column in dict.fromkeys([*factors, *levels]):
        values = out[column]
        if pd.api.types.is_numeric_dtype(values):
            text = values.map(lambda v: None if pd.isna(v) else f"{float(v):.15g}")
            order = [f"{v:.15g}" for v in np.unique(values.dropna().to_numpy(dtype=float))]
        else:
            text = values.map(lambda v: None if pd.isna(v) else str(v))
            order = sorted(text.dropna().unique())
        if column in levels:
            given = [str(v) for v in levels[column]]
            absent = [v for v in given if v not in set(text.dropna())]
            unnamed = sorted(set(text.dropna()) - set(given))
            if absent or unnamed or len(set(given)) < len(given):
                problem = (f"{agree(len(absent), 'level')} {absent} {agree(len(absent), 'does', 'do')} not "
                           f"occur in it" if absent else
                           f"its {agree(len(unnamed), 'value')} {unnamed[:10]} "
                           f"{agree(len(unnamed), 'is', 'are')} not among the levels given" if unnamed else
                           "a level is given twice")
                raise InputFileError(Path(source), f"--levels {column}={','.join(given)}: {problem}", column=column)
            order = given
        out[column] = pd.Categorical(text, categories=order)
    return out
