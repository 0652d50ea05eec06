"""Reading a CSV file whose columns must be present and numeric, with errors that point."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.display import agree
from hlstudy.errors import InputFileError, plain


def read_numeric_csv(
    path: str | Path,
    numeric: Sequence[str],
    text: Sequence[str] = (),
    nonnegative: Sequence[str] = (),
    integer: Sequence[str] = (),
) -> pd.DataFrame:
    """Read ``path`` and check it: every listed column present, numeric ones finite numbers.

    Errors name the file, the 1-based data row and the column: a missing column (with the
    columns found, to catch a rename), a non-numeric or empty cell, a negative value in a
    ``nonnegative`` column, a fractional value in an ``integer`` column.  Columns not listed
    are kept as read.

    >>> import pathlib, tempfile
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "f.csv"; _ = p.write_text("a,b\\n1,2\\n")
    >>> read_numeric_csv(p, ["a", "b"]).to_dict("records")
    [{'a': 1, 'b': 2}]
    """
    path = Path(path)
    try:
        frame = pd.read_csv(path, skipinitialspace=True)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise InputFileError(path, f"not a readable CSV file: {exc}") from None
    missing = [c for c in (*numeric, *text) if c not in frame.columns]
    if missing:
        raise InputFileError(
            path,
            f"missing {agree(len(missing), 'column')} {missing}; found {list(frame.columns)}",
            column=missing[0],
        )
    for column in numeric:
        values = frame[column]
        if not pd.api.types.is_numeric_dtype(values):
            coerced = pd.to_numeric(values, errors="coerce")
            bad = int(np.flatnonzero(coerced.isna().to_numpy())[0])
            raise InputFileError(
                path, f"not a number: {plain(values.iloc[bad])}", row=bad + 1, column=column
            )
        finite = np.isfinite(values.to_numpy(dtype=float))
        if not finite.all():
            bad = int(np.flatnonzero(~finite)[0])
            raise InputFileError(path, "missing value (empty or NaN)", row=bad + 1, column=column)
        if column in nonnegative and (values < 0).any():
            bad = int(np.flatnonzero((values < 0).to_numpy())[0])
            raise InputFileError(
                path, f"negative value {plain(values.iloc[bad])} (must be >= 0)", row=bad + 1,
                column=column,
            )
        if column in integer and (values != np.round(values)).any():
            bad = int(np.flatnonzero((values != np.round(values)).to_numpy())[0])
            raise InputFileError(
                path, f"not a whole number: {plain(values.iloc[bad])}", row=bad + 1, column=column
            )
    for column in text:
        empty = frame[column].isna().to_numpy()
        if empty.any():
            bad = int(np.flatnonzero(empty)[0])
            raise InputFileError(path, "missing value", row=bad + 1, column=column)
    return frame
