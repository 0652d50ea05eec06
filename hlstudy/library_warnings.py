"""Warnings of the libraries underneath (numpy, scipy, pandas, pingouin, statsmodels) turned
into notes: one line per distinct warning, said where the result is (a report step's notes,
or ``hlstudy: note:`` on stderr), never Python's two-line ``file:line: RuntimeWarning``.

A warning there means a computation met a degenerate case (a variance of zero, a singular
matrix in pingouin's ICC with two raters); the results say what they could not estimate
themselves, and this note keeps the library's own words beside them for whoever checks.
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Iterator
from pathlib import Path


def warning_notes(caught: list[warnings.WarningMessage]) -> list[str]:
    """One note per distinct (library, category, message), with how often it came.

    >>> import warnings
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     for _ in range(3):
    ...         warnings.warn("invalid value encountered in divide", RuntimeWarning)
    >>> warning_notes(caught)  # doctest: +ELLIPSIS
    ['a library warned (RuntimeWarning from ..., 3 times): invalid value encountered in divide']
    """
    counts: dict[tuple[str, str, str], int] = {}
    for item in caught:
        library = _library(item.filename)
        key = (library, item.category.__name__, " ".join(str(item.message).split())[:300])
        counts[key] = counts.get(key, 0) + 1
    notes = []
    for (library, category, message), n in counts.items():
        times = f", {n} times" if n > 1 else ""
        notes.append(f"a library warned ({category} from {library}{times}): {message}")
    return notes


def _library(filename: str) -> str:
    """The package a warning came from (``numpy``, ``pingouin``), from its file's path."""
    parts = Path(filename).parts
    if "site-packages" in parts:
        return parts[parts.index("site-packages") + 1]
    return Path(filename).stem


@contextlib.contextmanager
def collected_warnings() -> Iterator[list[warnings.WarningMessage]]:
    """Record every warning raised inside (none reaches the terminal); the list fills in.

    >>> with collected_warnings() as caught:
    ...     warnings.warn("careful", UserWarning)
    >>> len(caught)
    1
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield caught
