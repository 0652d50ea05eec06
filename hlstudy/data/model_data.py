"""Any table a user wants to model (``hlstudy model --formula ... --data FILE``): a CSV or TSV
read as R's ``read.csv`` reads it, with its mistakes caught instead of passed on.

* UTF-8 (or UTF-16/32 with a BOM), at most 256 MB; the delimiter (``,``, ``;``, tab) found
  from the header;
* empty cells and ``NA`` are missing values (the model drops such rows and says so);
* a column of numbers with a few cells that are not numbers (``12,5``, ``n/a``, ``7 pts``) is
  an error naming the row and the column - pandas would quietly make it text, and a model
  would then treat the covariate as a factor with one level per value;
* a header with an empty or repeated column name is an error.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.cohorts.formats.text import ReadLimits, read_text_detected, sniff_delimiter
from hlstudy.errors import InputFileError

#: Cells read as missing, as R's ``read.csv`` reads them (with the empty cell).
MISSING = ("", "NA")
#: A column is numbers when at least this share of its filled cells are (the rest: errors).
NUMERIC_SHARE = 0.9


def read_model_data(path: str | Path, limits: ReadLimits | None = None) -> pd.DataFrame:
    """A delimited text file as a frame: numeric columns as floats, the others as text.
    A file that is not UTF-8 is read as Windows-1252 and ``frame.attrs["notes"]`` says so
    (where its first other byte is).

    >>> import tempfile
    >>> p = Path(tempfile.mkdtemp()) / "d.csv"
    >>> _ = p.write_text("y;g;x\\n1.5;a;2\\nNA;b;\\n")
    >>> read_model_data(p).to_dict("list")
    {'y': [1.5, nan], 'g': ['a', 'b'], 'x': [2.0, nan]}
    """
    path = Path(path)
    limits = limits or ReadLimits()
    if not path.exists():
        raise InputFileError(path, "no such file")
    text, _, note = read_text_detected(path, limits)
    if not text.strip():
        raise InputFileError(path, "the file is empty")
    header = text.split("\n", 1)[0]
    delimiter = sniff_delimiter(header)
    limits.check_columns(path, header.count(delimiter) + 1)
    try:
        frame = pd.read_csv(io.StringIO(text), sep=delimiter, dtype=str, keep_default_na=False,
                            skipinitialspace=True)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, ValueError) as exc:
        raise InputFileError(path, f"cannot read it as a table: {exc}") from None
    names = [str(c) for c in frame.columns]
    for i, name in enumerate(names):
        if not name.strip() or name.startswith("Unnamed: "):
            raise InputFileError(path, f"column {i + 1} of the header has no name")
        base = name.rsplit(".", 1)[0]
        if name != base and base in names and name.rsplit(".", 1)[1].isdigit():
            raise InputFileError(path, f"the column name {base!r} appears twice in the header")
    if frame.empty:
        raise InputFileError(path, "the table has a header but no rows")
    out = {}
    for name in frame.columns:
        cells = frame[name].str.strip()
        filled = ~cells.isin(MISSING)
        numbers = pd.to_numeric(cells.where(filled), errors="coerce")
        bad = filled & numbers.isna()
        if filled.any() and not bad.any():
            out[name] = numbers.to_numpy(dtype=float)
        elif filled.any() and (~bad[filled]).mean() >= NUMERIC_SHARE:
            row = int(np.flatnonzero(bad.to_numpy())[0]) + 1
            raise InputFileError(path, f"not a number: {cells.iloc[row - 1]!r} (the column's other cells are "
                                       "numbers; write NA or leave it empty for a missing value)",
                                 row=row, column=name)
        else:
            out[name] = cells.where(filled, None).to_numpy(dtype=object)
    frame = pd.DataFrame(out)
    frame.attrs["notes"] = [f"{note}: read as Windows-1252"] if note else []
    return frame
