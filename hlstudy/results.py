"""The one interface every model and analysis result shares.

Like statsmodels' results classes and MixedModels.jl's ``StatsModel`` interface: whatever
fitted or computed it, a result offers

* ``to_dict()``: a JSON-ready dict (numbers, text, lists, dicts; no numpy types, no frames),
  which ``hlstudy ... --json`` prints and the report writes;
* ``summary()``: a plain-text account for a terminal or a notebook;
* its frames as attributes (``.fixed``, ``.table``, ...), documented by each class.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pandas as pd


class Result:
    """Base class of every result (subclasses implement :meth:`to_dict`; :meth:`summary`
    defaults to the dict laid out as indented JSON).

    >>> class Mean(Result):
    ...     def to_dict(self): return {"mean": np.float64(1.5)}
    >>> print(Mean().summary())
    {
      "mean": 1.5
    }
    """

    def to_dict(self) -> dict:
        """The result as a JSON-ready dict."""
        raise NotImplementedError

    def summary(self) -> str:
        """The result as text."""
        return json.dumps(json_ready(self.to_dict()), indent=2, allow_nan=True)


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
