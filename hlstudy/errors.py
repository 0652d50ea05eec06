"""Errors that point at the offending place in an input file."""

from __future__ import annotations

from pathlib import Path


class HlstudyError(Exception):
    """Base class of the package's own errors (the CLI prints these without a traceback)."""


class InputFileError(HlstudyError, ValueError):
    """Bad input: names the file and, where known, the 1-based data row and the column.

    ``row`` counts data rows as a spreadsheet shows them: the header is line 1, so data row
    ``row`` is line ``row + 1`` of the file.

    >>> str(InputFileError("x.csv", "not a number: 'abc'", row=3, column="force_N"))
    "x.csv, row 3, column 'force_N': not a number: 'abc'"
    """

    def __init__(
        self, path: str | Path, message: str, row: int | None = None, column: str | None = None
    ) -> None:
        self.path = str(path)
        self.row = row
        self.column = column
        self.message = message
        where = [self.path]
        if row is not None:
            where.append(f"row {row}")
        if column is not None:
            where.append(f"column {column!r}")
        super().__init__(f"{', '.join(where)}: {message}")


class DatasetError(HlstudyError):
    """The demonstration dataset is missing, incomplete or does not match its manifest."""
