"""Fixed-effects design matrices coded and named as R codes them (R's ``model.matrix``).

A term is a column of the data or an interaction ``a:b`` of columns.  A numeric column
enters as it is; any other column (text, boolean, categorical) is a factor.  Its levels are
a ``pandas.Categorical``'s category order (so the first category is the reference, as
``relevel``/``factor(levels = )`` set it in R), else sorted as R's ``factor`` sorts them.
A factor is coded by its contrasts (R's ``contrasts``):

* ``"treatment"`` (``contr.treatment``, R's default): the first level (or ``base``) is the
  reference, every other level an indicator named ``<column><level>`` (``caseUppercase``);
* ``"sum"`` (``contr.sum``, for type III tests as afex runs them): columns ``<column>1`` ..
  ``<column>{k-1}``, the last level coded -1;
* ``"poly"`` (``contr.poly``, R's default for an *ordered* factor, so for an ordered
  Categorical): orthogonal polynomials named ``.L``, ``.Q``, ``.C``, ``^4``, ...

A factor whose lower-order term is absent (``~ 0 + case``) gets one indicator per level, as
in R.  An interaction multiplies the columns of its parts (``caseUppercase:cohortlab-b``).
The intercept is ``(Intercept)``.  One coder, :func:`model_matrix`, serves every model and
every counterfactual design.
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd

from hlstudy.errors import HlstudyError

INTERCEPT = "(Intercept)"

_SYNTACTIC = re.compile(r"[A-Za-z.][A-Za-z0-9._]*")
#: The functions a formula may call (:mod:`hlstudy.models.transforms`); a variable named by such a
#: call is written as R deparses it, not back-quoted.
FORMULA_FUNCTIONS = ("factor", "C", "log", "log2", "log10", "log1p", "exp", "sqrt", "abs", "qlogis", "plogis",
                     "scale", "I", "poly", "offset")
_CALL = re.compile(r"(?:" + "|".join(FORMULA_FUNCTIONS) + r")\(.*\)", re.S)


def quote_name(column: str) -> str:
    """A column's name as a formula (and R's term labels and coefficient names) writes it:
    back-quoted unless it is a plain name.

    >>> quote_name("score"), quote_name("my score"), quote_name("a:b"), quote_name("log(x + 1)")
    ('score', '`my score`', '`a:b`', 'log(x + 1)')
    """
    return column if _SYNTACTIC.fullmatch(column) or _CALL.fullmatch(column) else f"`{column}`"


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
    """The levels of a factor column present in it: a Categorical's category order, else sorted
    (numbers as numbers, as R's ``factor`` sorts them).

    >>> factor_levels(pd.Series(["upper", "lower", "upper"]))
    ['lower', 'upper']
    >>> factor_levels(pd.Series(pd.Categorical(["Female", "Male"], categories=["Male", "Female"])))
    ['Male', 'Female']
    """
    if isinstance(values.dtype, pd.CategoricalDtype):
        present = set(values.dropna().unique())
        return [c for c in values.cat.categories if c in present]
    return sorted(pd.unique(values.dropna().astype(str)).tolist())


#: The contrasts :func:`model_matrix` codes (R's ``contr.treatment``, ``contr.sum``, ``contr.poly``).
CONTRASTS = ("treatment", "sum", "poly")


def contrast_kind(spec: object) -> tuple[str, int]:
    """A contrast as R users name it, as ``(kind, base)`` (``base``: treatment's reference level,
    1-based): ``"sum"``, ``"contr.sum"``, ``"contr.treatment"``, ``"contr.treatment(base = 2)"``,
    ``("treatment", 2)``, ``"poly"``.

    >>> contrast_kind("contr.sum"), contrast_kind("treatment"), contrast_kind("contr.treatment(base = 3)")
    (('sum', 1), ('treatment', 1), ('treatment', 3))
    """
    if isinstance(spec, tuple) and len(spec) == 2:
        kind, base = spec
    else:
        text = re.sub(r"\s+", "", str(spec)).lower()
        match = re.fullmatch(r"(?:contr\.)?(treatment|sum|poly|helmert)(?:\((?:base=)?(\d+)?\))?", text)
        if not match:
            raise ModelError(f"unknown contrasts {spec!r}: choose 'treatment' (R's contr.treatment, optionally "
                             "'contr.treatment(base = k)'), 'sum' (contr.sum) or 'poly' (contr.poly)")
        kind, base = match.group(1), int(match.group(2) or 1)
    if kind == "helmert":
        raise ModelError("contr.helmert is not coded by hlstudy: use 'sum' (contr.sum), which gives the same type III "
                         "tests, or 'treatment' / 'poly'")
    if kind not in CONTRASTS or not isinstance(base, int) or base < 1:
        raise ModelError(f"unknown contrasts {spec!r}: choose one of {', '.join(CONTRASTS)}")
    return str(kind), int(base)


def poly_basis(x: np.ndarray, degree: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """R's ``poly(x, degree)``: orthogonal polynomials of ``x`` (columns of unit length,
    orthogonal to the constant and to each other) and the coefficients (``alpha``, ``norm2``)
    that evaluate them at new values (R's ``predict.poly``, so emmeans' grid uses the fit's basis).

    >>> basis, coefs = poly_basis(np.array([1.0, 2, 3, 4]), 2)
    >>> basis.round(4).tolist()[0], bool(np.allclose(basis.T @ basis, np.eye(2)))
    ([-0.6708, 0.5], True)
    """
    x = np.asarray(x, dtype=float)
    if degree < 1 or degree >= len(np.unique(x)):
        raise ModelError(f"poly(x, {degree}): the degree must be at least 1 and less than the number of distinct "
                         f"values ({len(np.unique(x))})")
    centre = x.mean()
    powers = np.vander(x - centre, degree + 1, increasing=True)
    q, r = np.linalg.qr(powers)
    z = q * np.diag(r)
    norm2 = np.concatenate([[1.0], (z**2).sum(axis=0)])
    alpha = ((x[:, None] * z**2).sum(axis=0) / norm2[1:])[:degree]
    coefs = {"alpha": alpha, "norm2": norm2}
    return poly_predict(x, coefs, degree), coefs


def poly_predict(x: np.ndarray, coefs: dict[str, np.ndarray], degree: int) -> np.ndarray:
    """The orthogonal polynomial basis of ``coefs`` (:func:`poly_basis`) at new values ``x``
    (R's three-term recurrence in ``predict.poly``)."""
    x = np.asarray(x, dtype=float)
    alpha, norm2 = coefs["alpha"], coefs["norm2"]
    z = np.ones((len(x), degree + 1))
    z[:, 1] = x - alpha[0]
    for i in range(1, degree):
        z[:, i + 1] = (x - alpha[i]) * z[:, i] - (norm2[i + 1] / norm2[i]) * z[:, i - 1]
    return z[:, 1:] / np.sqrt(norm2[2:])


def poly_names(k: int) -> list[str]:
    """``contr.poly``'s column names: ``.L``, ``.Q``, ``.C``, ``^4``, ...

    >>> poly_names(5)
    ['.L', '.Q', '.C', '^4']
    """
    return [".L", ".Q", ".C", *(f"^{i}" for i in range(4, k))][:k - 1]


def contrast_matrix(levels: list[str], kind: tuple[str, int] = ("treatment", 1)) -> tuple[np.ndarray, list[str]]:
    """R's contrast matrix of a factor (levels x columns) and its columns' name suffixes.

    >>> contrast_matrix(["a", "b", "c"], ("sum", 1))[0].tolist(), contrast_matrix(["a", "b", "c"], ("sum", 1))[1]
    ([[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]], ['1', '2'])
    >>> m, names = contrast_matrix(["lo", "mid", "hi"], ("poly", 1)); m.round(4).tolist(), names
    ([[-0.7071, 0.4082], [0.0, -0.8165], [0.7071, 0.4082]], ['.L', '.Q'])
    """
    k = len(levels)
    name, base = kind
    if name == "treatment":
        if base > k:
            raise ModelError(f"contr.treatment(base = {base}) for a factor of {k} levels: base must be 1..{k}")
        keep = [i for i in range(k) if i != base - 1]
        return np.eye(k)[:, keep], [levels[i] for i in keep]
    if name == "sum":
        return np.vstack([np.eye(k - 1), -np.ones((1, k - 1))]), [str(i) for i in range(1, k)]
    basis, _ = poly_basis(np.arange(1.0, k + 1), k - 1) if k > 1 else (np.zeros((1, 0)), None)
    return basis, poly_names(k)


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
                 levels: dict[str, list[str]], present: tuple[tuple[str, ...], ...] | None = None,
                 contrasts: dict[str, tuple[str, int]] | None = None,
                 bases: dict[str, list[str]] | None = None) -> pd.DataFrame:
    """R's ``model.matrix`` for ``terms`` (each a tuple of column names; R's order).

    A numeric column enters as it is; a factor (``levels[name]``) in treatment contrasts when
    the term without it is in the model (the intercept being the empty term), else as one
    indicator per level - R's rule, so ``~ 0 + case`` gives ``caselower``, ``caseupper`` and
    ``~ case`` gives ``(Intercept)``, ``caseupper``.  In an interaction the first variable's
    columns vary fastest (``ax:bu``, ``ay:bu``, ``ax:bv``, ...), as in R.  ``present``: code
    ``terms`` as part of a model with these terms (only their columns are returned, no intercept).
    ``contrasts``: a factor's coding (:func:`contrast_kind`; default treatment); ``bases``: a
    variable of several columns (``poly(x, 2)``: the frame holds ``name + "\\x1f" + suffix``).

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
            label = quote_name(name)
            if bases and name in bases:
                parts = [(f"{label}{suffix}", frame[f"{name}\x1f{suffix}"].to_numpy(dtype=float))
                         for suffix in bases[name]]
            elif name in levels:
                text = _factor_text(frame[name])
                indicators = np.column_stack([(text == level).astype(float) for level in levels[name]])
                if frozenset(term) - {name} in in_model:
                    matrix, suffixes = contrast_matrix(levels[name], (contrasts or {}).get(name, ("treatment", 1)))
                    coded_values = indicators @ matrix
                    parts = [(f"{label}{suffix}", coded_values[:, k]) for k, suffix in enumerate(suffixes)]
                else:
                    parts = [(f"{label}{level}", indicators[:, k]) for k, level in enumerate(levels[name])]
            else:
                parts = [(label, frame[name].to_numpy(dtype=float))]
            # the earlier variables vary fastest: loop over the new variable's columns outside
            coded = [((f"{left}:{sub}" if left else sub), left_values * right)
                     for sub, right in parts for left, left_values in coded]
        names += [name for name, _ in coded]
        arrays += [values for _, values in coded]
    matrix = np.column_stack(arrays) if arrays else np.empty((len(frame), 0))
    return pd.DataFrame(matrix, index=frame.index, columns=names)
