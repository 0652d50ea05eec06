"""The one interface every model and analysis result shares.

Like statsmodels' results classes and MixedModels.jl's ``StatsModel`` interface: whatever
fitted or computed it, a result offers

* ``to_dict()``: a JSON-ready dict (numbers, text, lists, dicts; no numpy types, no frames),
  which ``hlstudy ... --json`` prints and the report writes;
* ``summary()``: a plain-text account for a terminal or a notebook (R's ``summary()``);
* ``display()``: the short account R's ``print()`` gives, which is also its ``repr`` (so a
  notebook cell's last line shows it), with ``_repr_html_`` for Jupyter;
* its frames as attributes (``.fixed``, ``.table``, ...), documented by each class.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd


class Result:
    """Base class of every result: subclasses implement :meth:`to_dict` and, where R has a
    layout for them, :meth:`display` (``print(x)``) and :meth:`summary` (``summary(x)``).

    A result prints as its display (``repr``, ``print``, a notebook cell's last line) and shows
    as HTML in Jupyter (:meth:`_repr_html_`); without a layout of its own it prints its dict
    as indented ``key: value`` lines.

    >>> class Mean(Result):
    ...     def to_dict(self): return {"mean": np.float64(1.5), "n": 3}
    >>> Mean()
    mean: 1.5
    n: 3
    """

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict."""
        raise NotImplementedError

    def display(self) -> str:
        """The short account R's ``print()`` gives (default: :meth:`summary`)."""
        return self.summary()

    def summary(self) -> str:
        """The result as text (default: its dict as indented ``key: value`` lines)."""
        return "\n".join(dict_lines(json_ready(self.to_dict())))

    def html_tables(self) -> list[tuple[str, pd.DataFrame]]:
        """The tables a notebook shows as HTML under the display's heading (default: none, so
        the display is shown as monospaced text)."""
        return []

    def __repr__(self) -> str:
        return self.display()

    def _repr_html_(self) -> str:
        from hlstudy.display import html_block

        lines = self.display().splitlines()
        tables = self.html_tables()
        if not tables:
            return html_block([], pre=lines)
        return html_block(lines[:1], tables, notes=[n for n in lines if n.startswith(("note:", "Note:"))],
                          pre=[line for line in lines[1:] if line.startswith("SIMULATED")])


def dict_lines(value: Any, indent: int = 0) -> list[str]:
    """A JSON-ready value as indented ``key: value`` lines (lists of plain values on one line).

    >>> dict_lines({"a": 1, "b": {"c": [1, 2]}, "d": [{"e": None}]})
    ['a: 1', 'b:', '  c: [1, 2]', 'd:', '  -', '    e: None']
    """
    pad = " " * indent
    lines: list[str] = []
    if isinstance(value, dict):
        for k, v in value.items():
            if isinstance(v, dict | list) and any(isinstance(x, dict | list) for x in
                                                  (v.values() if isinstance(v, dict) else v)) or \
                    isinstance(v, dict) and v:
                lines.append(f"{pad}{k}:")
                lines += dict_lines(v, indent + 2)
            else:
                lines.append(f"{pad}{k}: {v}")
    elif isinstance(value, list):
        for v in value:
            lines.append(f"{pad}-")
            lines += dict_lines(v, indent + 2)
    else:
        lines.append(f"{pad}{value}")
    return lines


def json_ready(value: Any) -> Any:
    """``value`` with numpy scalars and arrays, frames and tuples turned into JSON types.

    >>> json_ready({"a": np.int64(3), "b": (np.float64(0.5), None), "c": np.array([1, 2])})
    {'a': 3, 'b': [0.5, None], 'c': [1, 2]}
    """
    if isinstance(value, Result):
        return json_ready(value.to_dict())
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_ready(v) for v in value]
    if isinstance(value, np.ndarray):
        return [json_ready(v) for v in value.tolist()]
    if isinstance(value, pd.DataFrame):
        return json_ready(value.to_dict(orient="index"))
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, float) and math.isnan(value):
        return value
    return value


def strict_json(value: Any) -> Any:
    """:func:`json_ready`'s value with NaN and infinities as ``null``: JSON as RFC 8259 defines
    it, which every reader parses (``NaN`` is Python's extension; ``jq`` and browsers refuse it).

    >>> strict_json({"se": float("nan"), "df": [float("inf"), 2.0]})
    {'se': None, 'df': [None, 2.0]}
    """
    value = json_ready(value)
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, list):
        return [strict_json(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
