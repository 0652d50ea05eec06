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


def is_factor(values: pd.Series) -> bool:
    """Whether a column enters a model as a factor (text, boolean, categorical) rather than as
    numbers.

    >>> is_factor(pd.Series(["a", "b"])), is_factor(pd.Series([1.5, 2.0])), is_factor(pd.Series([True]))
    (True, False, True)
    """
    return not _is_numeric(values)


def _factor_text(values: pd.Series) -> np.ndarray:
    if pd.api.types.is_bool_dtype(values):
        return np.where(values.to_numpy(dtype=bool), "TRUE", "FALSE")   # R's logical levels
    return values.astype(str).to_numpy()


def model_levels(frame: pd.DataFrame, variables: list[str] | tuple[str, ...]) -> dict[str, list[str]]:
    """Each factor column's levels (:func:`factor_levels`; booleans as R's ``FALSE``, ``TRUE``).

    >>> model_levels(pd.DataFrame({"case": ["upper", "lower"], "x": [1.0, 2.0]}), ["case", "x"])
    {'case': ['lower', 'upper']}
    """
    out = {}
    for name in variables:
        values = frame[name]
        if is_factor(values):
            if pd.api.types.is_bool_dtype(values):
                out[name] = [v for v in ("FALSE", "TRUE") if v in set(_factor_text(values))]
            else:
                out[name] = [str(v) for v in factor_levels(values)]
    return out


def model_matrix(frame: pd.DataFrame, terms: tuple[tuple[str, ...], ...], intercept: bool,
                 levels: dict[str, list[str]], present: tuple[tuple[str, ...], ...] | None = None) -> pd.DataFrame:
    """R's ``model.matrix`` for ``terms`` (each a tuple of column names; R's order).

    A numeric column enters as it is; a factor (``levels[name]``) in treatment contrasts when
    the term without it is in the model (the intercept being the empty term), else as one
    indicator per level - R's rule, so ``~ 0 + case`` gives ``caselower``, ``caseupper`` and
    ``~ case`` gives ``(Intercept)``, ``caseupper``.  In an interaction the first variable's
    columns vary fastest (``ax:bu``, ``ay:bu``, ``ax:bv``, ...), as in R.  ``present``: code
    ``terms`` as part of a model with these terms (only their columns are returned, no intercept).

    >>> df = pd.DataFrame({"case": ["upper", "lower", "upper"], "x": [0.5, -1.0, 2.0]})
    >>> lv = model_levels(df, ["case"])
    >>> model_matrix(df, (("case",), ("x",), ("case", "x")), True, lv).columns.tolist()
    ['(Intercept)', 'caseupper', 'x', 'caseupper:x']
    >>> model_matrix(df, (("case",), ("case", "x")), True, lv).columns.tolist()  # a slope per level
    ['(Intercept)', 'caseupper', 'caselower:x', 'caseupper:x']
    >>> model_matrix(df, (("case",),), False, lv).columns.tolist()
    ['caselower', 'caseupper']
    """
    in_model = {frozenset(t) for t in (terms if present is None else present)}
    if intercept:
        in_model.add(frozenset())
    columns: dict[str, np.ndarray] = {INTERCEPT: np.ones(len(frame))} if intercept and present is None else {}
    for term in terms:
        coded: dict[str, np.ndarray] = {"": np.ones(len(frame))}
        for name in term:
            values = frame[name]
            if name in levels:
                text = _factor_text(values)
                contrasts = frozenset(term) - {name} in in_model
                used = levels[name][1:] if contrasts else levels[name]
                parts = {f"{name}{level}": (text == level).astype(float) for level in used}
            else:
                parts = {name: values.to_numpy(dtype=float)}
            # the earlier variables vary fastest: loop over the new variable's columns outside
            coded = {(f"{left}:{sub}" if left else sub): left_values * right
                     for sub, right in parts.items() for left, left_values in coded.items()}
        columns.update(coded)
    return pd.DataFrame(columns, index=frame.index)
