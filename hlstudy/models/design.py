"""Fixed-effects design matrices coded and named as R codes them.

A term is a column of the data or an interaction ``a:b`` of columns.  A numeric column
enters as it is; any other column (text, boolean, categorical) is a factor in treatment
coding: its first level is the reference and every other level gets an indicator named
``<column><level>``, as ``lm`` / ``lmer`` name them (``case`` with levels ``Lowercase``,
``Uppercase`` gives ``caseUppercase``).  Levels are sorted, unless the column is an
ordered ``pandas.Categorical``, whose order is kept.  An interaction multiplies the
columns of its parts (``caseUppercase:cohortlab-b``).  The intercept is ``(Intercept)``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from hlstudy.errors import HlstudyError

INTERCEPT = "(Intercept)"


class ModelError(HlstudyError, ValueError):
    """Data or terms the crossed model cannot be fitted to (the message says why)."""


def factor_levels(values: pd.Series) -> list:
    """The levels of a factor column: an ordered Categorical's order, else sorted.

    >>> factor_levels(pd.Series(["upper", "lower", "upper"]))
    ['lower', 'upper']
    >>> factor_levels(pd.Series(pd.Categorical(["b", "a"], categories=["b", "a"], ordered=True)))
    ['b', 'a']
    """
    if isinstance(values.dtype, pd.CategoricalDtype) and values.cat.ordered:
        return [c for c in values.cat.categories if (values == c).any()]
    return sorted(pd.unique(values.dropna().astype(str)).tolist())


def _is_numeric(values: pd.Series) -> bool:
    return pd.api.types.is_numeric_dtype(values) and not pd.api.types.is_bool_dtype(values)


def term_columns(frame: pd.DataFrame, column: str, levels: list | None = None) -> dict[str, np.ndarray]:
    """The design columns of one data column (numeric as is, a factor as indicators).

    ``levels`` fixes a factor's levels (R's ``xlev``), e.g. to code a counterfactual copy of
    the data in which every row has the same level."""
    if column not in frame.columns:
        raise ModelError(f"unknown fixed-effect term {column!r}: no such column (columns: {list(frame.columns)})")
    values = frame[column]
    if _is_numeric(values):
        return {column: values.to_numpy(dtype=float)}
    given = levels is not None
    levels = list(levels) if given else factor_levels(values)
    if len(levels) < 2 and not given:
        raise ModelError(f"term {column!r} does not vary in these data (only {levels}); drop it from the model")
    text = values.astype(str).to_numpy()
    return {f"{column}{level}": (text == str(level)).astype(float) for level in levels[1:]}


def design_matrix(frame: pd.DataFrame, terms: list[str] | tuple[str, ...],
                  levels: dict[str, list] | None = None) -> pd.DataFrame:
    """``(Intercept)`` plus the coded columns of every term, one row per observation.

    ``levels`` (column -> levels) codes factors with given levels, as R's ``xlev`` does for
    new data; columns may then be constant (a counterfactual), which is otherwise an error.

    >>> df = pd.DataFrame({"case": ["Uppercase", "Lowercase"], "x": [0.5, -1.0]})
    >>> design_matrix(df, ["case", "x"]).to_dict("list")
    {'(Intercept)': [1.0, 1.0], 'caseUppercase': [1.0, 0.0], 'x': [0.5, -1.0]}
    """
    columns: dict[str, np.ndarray] = {INTERCEPT: np.ones(len(frame))}
    for term in terms:
        parts = [p.strip() for p in str(term).split(":")]
        coded: dict[str, np.ndarray] = {"": np.ones(len(frame))}
        for part in parts:
            given = (levels or {}).get(part)
            coded = {(f"{name}:{sub}" if name else sub): left * right
                     for name, left in coded.items() for sub, right in term_columns(frame, part, given).items()}
        columns.update(coded)
    design = pd.DataFrame(columns, index=frame.index)
    if levels is not None:
        return design
    constant = [c for c in design.columns[1:] if np.ptp(design[c].to_numpy()) == 0]
    if constant:
        raise ModelError(f"term(s) {constant} do not vary in these data; drop them from the model")
    return design
