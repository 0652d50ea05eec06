"""Errors that point at the offending place in an input file."""

from __future__ import annotations

from pathlib import Path


class HlstudyError(Exception):
    """Base class of the package's own errors (the CLI prints these without a traceback).

    >>> import hlstudy as hl
    >>> try:
    ...     hl.lmer("score ~ case", hl.load_ratings())
    ... except hl.HlstudyError as error:
    ...     print(error)
    'score ~ case' has no random-effect term such as (1 | group): fit it with a linear model
    """


class InputFileError(HlstudyError, ValueError):
    """Bad input: names the file and, where known, the 1-based data row and the column.

    ``row`` counts data rows: the first row after the header is row 1.  Where the data do
    not start on line 2 of the file (several header rows, a spreadsheet, JSON), ``line``
    gives the file line (or sheet row) as well.

    >>> str(InputFileError("x.csv", "not a number: 'abc'", row=3, column="force_N"))
    "x.csv, row 3, column 'force_N': not a number: 'abc'"
    >>> str(InputFileError("q.csv", "bad", row=1, column="Q1", line=4))
    "q.csv, row 1 (line 4), column 'Q1': bad"
    """

    def __init__(
        self, path: str | Path, message: str, row: int | None = None, column: str | None = None,
        line: int | None = None,
    ) -> None:
        self.path = str(path)
        self.row = row
        self.column = column
        self.line = line
        self.message = message
        where = [self.path]
        if row is not None:
            where.append(f"row {row}" + (f" (line {line})" if line is not None and line != row + 1 else ""))
        if column is not None:
            where.append(f"column {column!r}")
        super().__init__(f"{', '.join(where)}: {message}")


def plain(value: object) -> str:
    """A value as a message shows it: numbers plainly (``728``, ``0.5``), text quoted.

    >>> import numpy as np
    >>> plain(np.float64(728.0)), plain(np.int64(3)), plain("abc"), plain(0.1 + 0.2)
    ('728', '3', "'abc'", '0.3')
    """
    import numbers

    if isinstance(value, bool):
        return str(value)
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return f"{float(value):.6g}"
    return repr(str(value))


class DatasetError(HlstudyError):
    """The demonstration dataset is missing, incomplete or does not match its manifest."""


def os_error_text(exc: OSError) -> str:
    """An operating-system error as one line that names the file (disk full, permission, a
    folder in the way) and says what happened.

    >>> os_error_text(OSError(28, "No space left on device", "figures/report.md"))
    'figures/report.md: No space left on device (the disk is full: free some space and run again)'
    """
    import errno

    where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
    text = exc.strerror or " ".join(str(exc).split())
    hints = {errno.ENOSPC: "the disk is full: free some space and run again",
             errno.EDQUOT: "the disk quota is used up: free some space and run again",
             errno.EACCES: "hlstudy may not write there: choose another --out",
             errno.EROFS: "the file system is read-only: choose another --out"}
    hint = hints.get(exc.errno or -1)
    return f"{where}{text}" + (f" ({hint})" if hint else "")


def debugging() -> bool:
    """True when the user asked for tracebacks (``--debug`` sets ``HLSTUDY_DEBUG=1``)."""
    import os

    return os.environ.get("HLSTUDY_DEBUG", "") not in ("", "0")
