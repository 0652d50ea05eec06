"""Fixed-effects design matrices coded and named as R codes them (R's ``model.matrix``).

A term is a column of the data or an interaction ``a:b`` of columns.  A numeric column
enters as it is; any other column (text, boolean, categorical) is a factor in treatment
coding: its first level is the reference and every other level gets an indicator named
``<column><level>``, as ``lm`` / ``lmer`` name them (``case`` with levels ``Lowercase``,
``Uppercase`` gives ``caseUppercase``).  Levels are sorted, unless the column is an
ordered ``pandas.Categorical``, whose order is kept.  An interaction multiplies the
columns of its parts (``caseUppercase:cohortlab-b``).  The intercept is ``(Intercept)``.
One coder, :func:`model_matrix`, serves every model and every counterfactual design.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from hlstudy.errors import HlstudyError

INTERCEPT = "(Intercept)"


class ModelError(HlstudyError, ValueError):
    """Data, a formula or options a model cannot be fitted with (the message says why)."""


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
