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

import re

import numpy as np
import pandas as pd

from hlstudy.errors import HlstudyError

INTERCEPT = "(Intercept)"

_SYNTACTIC = re.compile(r"[A-Za-z.][A-Za-z0-9._]*")


def quote_name(column: str) -> str:
    """A column's name as a formula (and R's term labels and coefficient names) writes it:
    back-quoted unless it is a plain name.

    >>> quote_name("score"), quote_name("my score"), quote_name("a:b")
    ('score', '`my score`', '`a:b`')
    """
    return column if _SYNTACTIC.fullmatch(column) else f"`{column}`"


class ModelError(HlstudyError, ValueError):
    """Data, a formula or options a model cannot be fitted with (the message says why).

    >>> import hlstudy as hl
    >>> try:
    ...     hl.lmer("score ~ case + (1 | nosuch)", hl.load_ratings())
    ... except hl.ModelError as error:
    ...     print(str(error)[:59])
    'score ~ case + (1 | nosuch)' uses 'nosuch': no such column
    """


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


def column_count(terms: tuple[tuple[str, ...], ...], intercept: bool, levels: dict[str, list[str]],
                 present: tuple[tuple[str, ...], ...] | None = None) -> int:
    """How many columns :func:`model_matrix` gives for these terms, counted without building them.

    >>> column_count((("case",), ("x",), ("case", "x")), True, {"case": ["lower", "upper"]})
    4
    """
    in_model = {frozenset(t) for t in (terms if present is None else present)} | ({frozenset()} if intercept else set())
    count = 1 if intercept and present is None else 0
    for term in terms:
        columns = 1
        for name in term:
            if name in levels:
                columns *= len(levels[name]) - (frozenset(term) - {name} in in_model)
        count += columns
    return count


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
    # a list, not a dict: two terms may name a column alike (factor a, level bc and factor ab,
    # level c both give abc, as in R) and each keeps its own column
    names: list[str] = [INTERCEPT] if intercept and present is None else []
    arrays: list[np.ndarray] = [np.ones(len(frame))] if names else []
    for term in terms:
        coded: list[tuple[str, np.ndarray]] = [("", np.ones(len(frame)))]
        for name in term:
            values = frame[name]
            label = quote_name(name)
            if name in levels:
                text = _factor_text(values)
                contrasts = frozenset(term) - {name} in in_model
                used = levels[name][1:] if contrasts else levels[name]
                parts = [(f"{label}{level}", (text == level).astype(float)) for level in used]
            else:
                parts = [(label, values.to_numpy(dtype=float))]
            # the earlier variables vary fastest: loop over the new variable's columns outside
            coded = [((f"{left}:{sub}" if left else sub), left_values * right)
                     for sub, right in parts for left, left_values in coded]
        names += [name for name, _ in coded]
        arrays += [values for _, values in coded]
    matrix = np.column_stack(arrays) if arrays else np.empty((len(frame), 0))
    return pd.DataFrame(matrix, index=frame.index, columns=names)
