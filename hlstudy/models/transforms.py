"""R's functions inside a model formula: ``factor(x)``, ``C(x, contr.sum)``, ``log(x)``,
``scale(x)``, ``I(x^2)``, ``poly(x, 2)``, ``offset(x)``, ... - each a variable of the model,
named as R deparses it (so ``log(x)``'s coefficient is ``log(x)``, ``poly(x, 2)``'s are
``poly(x, 2)1`` and ``poly(x, 2)2``, ``factor(dose)``'s ``factor(dose)2``).

A call is parsed into a small expression tree (numbers, columns, ``+ - * / ^``, calls) and
evaluated with numpy on the data - never by ``eval``.  What a call learns from the data it
was fitted to (``scale``'s centre and SD, ``poly``'s coefficients, ``factor``'s levels) is kept
in a :class:`Transform`, so new data (``predict``, emmeans' reference grid) is transformed as
the fit's data was (R's "safe prediction", ``makepredictcall``).

======================================  =====================================================
in the formula                          what it is
======================================  =====================================================
``factor(x)``                           ``x`` as a factor (levels sorted, numbers as numbers)
``C(x, contr.sum)``                     ``x`` as a factor with those contrasts (``contr.sum``,
                                        ``contr.treatment``, ``contr.treatment, base = 2``,
                                        ``contr.poly``)
``log(x)``, ``log2``, ``log10``,         the function of a numeric expression
``log1p``, ``exp``, ``sqrt``, ``abs``,
``qlogis``, ``plogis``
``scale(x)``                            ``(x - mean) / sd`` (centre and scale as R's ``scale``)
``I(expr)``                             arithmetic: ``I(x^2)``, ``I(x / 100)``, ``I(a * b)``
``poly(x, k)``, ``poly(x, k, raw = TRUE)``  orthogonal (R's) or raw polynomials of degree ``k``
``offset(x)``                           added to the linear predictor with coefficient 1
======================================  =====================================================
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from scipy import special

from hlstudy.display import agree, counted
from hlstudy.models.design import (
    FORMULA_FUNCTIONS,
    ModelError,
    contrast_kind,
    factor_levels,
    poly_basis,
    poly_predict,
)

#: The functions a formula may call, each with what it makes.
FUNCTIONS = FORMULA_FUNCTIONS
_ELEMENTWISE = {"log": np.log, "log2": np.log2, "log10": np.log10, "log1p": np.log1p, "exp": np.exp,
                "sqrt": np.sqrt, "abs": np.abs, "qlogis": special.logit, "plogis": special.expit}
_DOMAIN = {"log": (0.0, False), "log2": (0.0, False), "log10": (0.0, False), "log1p": (-1.0, False),
           "sqrt": (0.0, True), "qlogis": (0.0, False)}
_CALL_NAME = re.compile(r"(?:" + "|".join(FORMULA_FUNCTIONS) + r")\(.*\)", re.S)
_TOKEN = re.compile(r"\s*(?:(?P<number>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)|(?P<name>[A-Za-z.][A-Za-z0-9._]*)"
                    r"|`(?P<quoted>[^`]+)`|(?P<op>[<>!=]=|[<>]|[-+*/^(),=]))")


# --- the expression tree ----------------------------------------------------------------------
#: ("num", v), ("col", name), ("call", f, ((key, node), ...)), ("op", o, a, b), ("neg", a), ("par", a)
Node = tuple


class _Expression:
    def __init__(self, text: str, where: str) -> None:
        self.text, self.where = text, where
        self.tokens: list[tuple[str, str]] = []
        pos = 0
        while pos < len(text):
            if not text[pos:].strip():
                break
            m = _TOKEN.match(text, pos)
            if m is None:
                raise ModelError(f"{where}: unexpected {text[pos:].lstrip()[0]!r} in {text!r}")
            kind = m.lastgroup
            self.tokens.append(("name" if kind == "quoted" else kind, m.group(kind)))
            pos = m.end()
        self.i = 0

    def peek(self) -> tuple[str, str]:
        return self.tokens[self.i] if self.i < len(self.tokens) else ("end", "")

    def take(self, value: str | None = None) -> tuple[str, str]:
        token = self.peek()
        if value is not None and token[1] != value:
            raise ModelError(f"{self.where}: expected {value!r} in {self.text!r}")
        self.i += 1
        return token

    def parse(self) -> Node:
        node = self.comparison()
        if self.peek()[0] != "end":
            raise ModelError(f"{self.where}: unexpected {self.peek()[1]!r} in {self.text!r}")
        return node

    def comparison(self) -> Node:
        node = self.sum()
        if self.peek()[1] in ("<", ">", "<=", ">=", "==", "!="):
            op = self.take()[1]
            node = ("op", op, node, self.sum())
        return node

    def sum(self) -> Node:
        node = self.product()
        while self.peek()[1] in ("+", "-"):
            op = self.take()[1]
            node = ("op", op, node, self.product())
        return node

    def product(self) -> Node:
        node = self.unary()
        while self.peek()[1] in ("*", "/"):
            op = self.take()[1]
            node = ("op", op, node, self.unary())
        return node

    def unary(self) -> Node:
        if self.peek()[1] == "-":
            self.take()
            return ("neg", self.unary())
        if self.peek()[1] == "+":
            self.take()
            return self.unary()
        return self.power()

    def power(self) -> Node:
        node = self.primary()
        if self.peek()[1] == "^":
            self.take()
            node = ("op", "^", node, self.unary())
        return node

    def primary(self) -> Node:
        kind, value = self.take()
        if kind == "number":
            return ("num", float(value))
        if kind == "name":
            if self.peek()[1] == "(":
                self.take("(")
                args: list[tuple[str | None, Node]] = []
                while self.peek()[1] != ")":
                    key = None
                    if self.peek()[0] == "name" and self.i + 1 < len(self.tokens) and self.tokens[self.i + 1][1] == "=":
                        key = self.take()[1]
                        self.take("=")
                    args.append((key, self.comparison()))
                    if self.peek()[1] == ",":
                        self.take()
                    elif self.peek()[1] != ")":
                        raise ModelError(f"{self.where}: expected ',' or ')' in {self.text!r}")
                self.take(")")
                return ("call", value, tuple(args))
            return ("col", value)
        if value == "(":
            node = self.comparison()
            self.take(")")
            return ("par", node)
        raise ModelError(f"{self.where}: unexpected {value or 'end'!r} in {self.text!r}")


def _number(v: float) -> str:
    return f"{v:.15g}"


def deparse(node: Node) -> str:
    """An expression as R's ``deparse`` writes it (spaces around ``+ - * /`` and ``=``, none around
    ``^``), so a term's name is R's whatever spacing the formula used.

    >>> deparse(parse_call("poly(x,2)")), deparse(parse_call("I( x^2/100 )")), deparse(parse_call("C(g,contr.sum)"))
    ('poly(x, 2)', 'I(x^2/100)', 'C(g, contr.sum)')
    """
    kind = node[0]
    if kind == "num":
        return _number(node[1])
    if kind == "col":
        return node[1] if re.fullmatch(r"[A-Za-z.][A-Za-z0-9._]*", node[1]) else f"`{node[1]}`"
    if kind == "neg":
        return "-" + deparse(node[1])
    if kind == "par":
        return "(" + deparse(node[1]) + ")"
    if kind == "op":
        op = node[1]
        return f"{deparse(node[2])}{op}{deparse(node[3])}" if op == "^" else \
            f"{deparse(node[2])}/{deparse(node[3])}" if op == "/" else f"{deparse(node[2])} {op} {deparse(node[3])}"
    args = ", ".join((f"{k} = " if k else "") + deparse(v) for k, v in node[2])
    return f"{node[1]}({args})"


def parse_call(text: str) -> Node:
    """A formula's call (``log(x + 1)``) as an expression tree; an unknown function is an error
    that lists the ones supported.

    >>> parse_call("log(x + 1)")
    ('call', 'log', ((None, ('op', '+', ('col', 'x'), ('num', 1.0))),))
    """
    node = _Expression(text, f"the formula's {text.strip()!r}").parse()
    if node[0] != "call" or node[1] not in FUNCTIONS:
        name = node[1] if node[0] == "call" else text
        raise ModelError(f"{name}() is not a function hlstudy reads in a formula; supported: "
                         f"{', '.join(f + '()' for f in FUNCTIONS)} (or make a column of the values)")
    return node


def columns_of(node: Node) -> list[str]:
    """The data columns an expression reads, in order.

    >>> columns_of(parse_call("I(a * b + a^2)"))
    ['a', 'b']
    """
    kind = node[0]
    if kind == "col":
        return [node[1]]
    if kind == "call":
        if node[1] == "C":   # C(x, contr.sum, base = 2): only x is data
            return columns_of(node[2][0][1]) if node[2] else []
        return list(dict.fromkeys(c for k, v in node[2] if k is None and v[0] != "num" for c in columns_of(v)
                                  if node[1] != "poly" or v is node[2][0][1]))
    if kind in ("neg", "par"):
        return columns_of(node[1])
    if kind == "op":
        return list(dict.fromkeys(columns_of(node[2]) + columns_of(node[3])))
    return []


def _numeric(data: pd.DataFrame, name: str, where: str) -> np.ndarray:
    if name not in data.columns:
        raise ModelError(f"{where} uses {name!r}: no such column in the data")
    values = data[name]
    if not pd.api.types.is_numeric_dtype(values) or pd.api.types.is_bool_dtype(values):
        raise ModelError(f"{where} needs numbers, but {name!r} is {values.dtype} (a factor): wrap a factor in "
                         f"factor() or C(), not in arithmetic")
    return values.to_numpy(dtype=float)


def _arithmetic(node: Node, data: pd.DataFrame, where: str) -> np.ndarray:
    kind = node[0]
    if kind == "num":
        return np.full(len(data), node[1])
    if kind == "col":
        return _numeric(data, node[1], where)
    if kind == "neg":
        return -_arithmetic(node[1], data, where)
    if kind == "par":
        return _arithmetic(node[1], data, where)
    if kind == "op":
        a, b = _arithmetic(node[2], data, where), _arithmetic(node[3], data, where)
        op = node[1]
        if op in ("<", ">", "<=", ">=", "==", "!="):
            compared = {"<": a < b, ">": a > b, "<=": a <= b, ">=": a >= b, "==": a == b, "!=": a != b}[op]
            return np.where(np.isnan(a) | np.isnan(b), np.nan, compared.astype(float))
        with np.errstate(all="ignore"):
            return {"+": a + b, "-": a - b, "*": a * b, "/": a / b, "^": np.power(a, b)}[op]
    name, args = node[1], node[2]
    if name in _ELEMENTWISE and len(args) == 1:
        x = _arithmetic(args[0][1], data, where)
        bound = _DOMAIN.get(name)
        if bound is not None:
            low, inclusive = bound
            bad = np.flatnonzero(~np.isnan(x) & ((x < low) if inclusive else (x <= low)))
            if name == "qlogis":
                bad = np.flatnonzero(~np.isnan(x) & ((x <= 0) | (x >= 1)))
            if len(bad):
                rows = ", ".join(str(int(r) + 1) for r in bad[:5])
                raise ModelError(f"{where}: {deparse(node)} is not finite for {counted(len(bad), 'value')} "
                                 f"({agree(len(bad), 'row')} {rows}: "
                                 f"{x[bad[0]]:g}); R would give -Inf/NaN and lme4 refuses it")
        with np.errstate(all="ignore"):
            return _ELEMENTWISE[name](x)
    raise ModelError(f"{where}: {deparse(node)} cannot be computed (inside I(), use + - * / ^ and "
                     f"{', '.join(_ELEMENTWISE)})")


@dataclass(frozen=True)
class Transform:
    """One formula call and what it learnt from the fitted data.

    ``name``: R's name (the deparsed call); ``kind``: ``"numeric"``, ``"factor"``, ``"basis"``
    (several columns, ``suffixes``) or ``"offset"``; ``variables``: the data columns it reads
    (emmeans' reference grid varies those); ``levels``/``contrasts`` for a factor; ``state``:
    scale's centre and SD, poly's coefficients.
    """

    name: str
    node: Node = field(repr=False)
    kind: str
    variables: tuple[str, ...]
    levels: tuple[str, ...] = ()
    contrasts: tuple[str, int] | None = None
    suffixes: tuple[str, ...] = ()
    state: dict[str, Any] = field(default_factory=dict, repr=False)

    def columns(self, data: pd.DataFrame) -> dict[str, Any]:
        """The columns this call adds to ``data`` (its name; a basis's ``name + "\\x1f" + suffix``),
        computed with the fitted state.

        >>> t = learn("scale(x)", pd.DataFrame({"x": [1.0, 2, 3]}))
        >>> t.columns(pd.DataFrame({"x": [2.0, 4.0]}))["scale(x)"].tolist()
        [0.0, 2.0]
        """
        where = f"the formula's {self.name}"
        fn, args = self.node[1], self.node[2]
        if self.kind == "factor":
            text = _factor_labels(_factor_values(self.state["inner"], data, where))
            return {self.name: pd.Categorical(text, categories=list(self.levels))}
        if fn == "poly":
            x = _arithmetic(args[0][1], data, where)
            degree = self.state["degree"]
            basis = np.vander(x, degree + 1, increasing=True)[:, 1:] if self.state.get("raw") else \
                poly_predict(x, self.state["coefs"], degree)
            out: dict[str, Any] = {self.name: x}
            out.update({f"{self.name}\x1f{s}": basis[:, k] for k, s in enumerate(self.suffixes)})
            return out
        if fn == "scale":
            x = _arithmetic(args[0][1], data, where)
            return {self.name: (x - self.state["center"]) / self.state["scale"]}
        inner = args[0][1] if fn in ("I", "offset") else self.node
        return {self.name: _arithmetic(inner, data, where)}


def _factor_values(inner: Node, data: pd.DataFrame, where: str) -> pd.Series:
    """What factor() / C() make a factor of: a column as it is, or an expression's values (a
    comparison gives R's logical levels FALSE / TRUE), or an inner factor() call."""
    if inner[0] == "col":
        if inner[1] not in data.columns:
            raise ModelError(f"{where} uses {inner[1]!r}: no such column in the data")
        return data[inner[1]]
    if inner[0] == "call" and inner[1] == "factor":
        return _factor_values(inner[2][0][1], data, where)
    values = _arithmetic(inner, data, where)
    if inner[0] == "op" and inner[1] in ("<", ">", "<=", ">=", "==", "!="):
        return pd.Series(pd.array([None if np.isnan(v) else bool(v) for v in values], dtype="boolean"),
                         index=data.index)
    return pd.Series(values, index=data.index)


def _factor_labels(values: pd.Series) -> np.ndarray:
    if pd.api.types.is_bool_dtype(values):
        return np.where(values.to_numpy(dtype=bool), "TRUE", "FALSE").astype(object)
    if pd.api.types.is_numeric_dtype(values):
        return np.array([None if pd.isna(v) else _number(float(v)) for v in values], dtype=object)
    return values.astype(object).where(values.notna(), None).map(lambda v: v if v is None else str(v)).to_numpy()


def _sorted_levels(values: pd.Series) -> list[str]:
    """factor()'s levels: a Categorical's or text's as :func:`~hlstudy.models.design.factor_levels`
    gives them, booleans as R's FALSE/TRUE, numbers sorted as numbers (``2`` before ``10``)."""
    present = values.dropna()
    if pd.api.types.is_bool_dtype(values):
        return [v for v in ("FALSE", "TRUE") if v in set(_factor_labels(present))]
    if pd.api.types.is_numeric_dtype(values) and not isinstance(values.dtype, pd.CategoricalDtype):
        return [_number(float(v)) for v in np.unique(present.to_numpy(dtype=float))]
    return [str(v) for v in factor_levels(values)]


def learn(text: str, data: pd.DataFrame) -> Transform:
    """Parse a formula call and learn its state from ``data`` (R evaluates a formula's calls on
    the whole data, before rows with missing values are dropped: ``scale``'s mean and SD use
    every non-missing value).

    >>> learn("factor(dose)", pd.DataFrame({"dose": [10, 2, 2]})).levels
    ('2', '10')
    >>> t = learn("poly(x, 2)", pd.DataFrame({"x": [1.0, 2, 3, 4]})); t.name, t.suffixes
    ('poly(x, 2)', ('1', '2'))
    """
    node = parse_call(text)
    name, fn, args = deparse(node), node[1], node[2]
    where = f"the formula's {name}"
    positional = [v for k, v in args if k is None]
    keywords = {k: v for k, v in args if k is not None}
    if not positional:
        raise ModelError(f"{where}: {fn}() needs the variable it transforms")
    variables = tuple(columns_of(node))
    if fn in ("factor", "C"):
        inner = positional[0]
        values = _factor_values(inner, data, where)
        levels = tuple(_sorted_levels(values))
        column = deparse(inner)
        contrasts = None
        if fn == "C":
            if len(positional) < 2:
                raise ModelError(f"{where}: C() needs the contrasts, e.g. C({column}, contr.sum)")
            spec = positional[1]
            if spec[0] == "col":
                contrasts = contrast_kind((spec[1].removeprefix("contr."), int(_constant(keywords.get("base"),
                                                                                         where, 1))))
            elif spec[0] == "call" and spec[1] in ("contr.treatment", "contr.sum", "contr.poly"):
                base = dict(spec[2]).get("base")
                contrasts = contrast_kind((spec[1].removeprefix("contr."), int(_constant(base, where, 1))))
            else:
                raise ModelError(f"{where}: the contrasts are contr.treatment, contr.sum or contr.poly")
        return Transform(name, node, "factor", variables, levels, contrasts, state={"inner": inner})
    if fn == "poly":
        degree = int(_constant(positional[1] if len(positional) > 1 else keywords.get("degree"), where, 1))
        raw = keywords.get("raw")
        raw = raw is not None and raw[0] == "col" and raw[1] in ("TRUE", "T")
        x = _arithmetic(positional[0], data, where)
        finite = x[np.isfinite(x)]
        if len(finite) < len(x):
            raise ModelError(f"{where}: missing values are not allowed in poly() (as in R): drop those rows first")
        state: dict[str, Any] = {"degree": degree, "raw": raw}
        if not raw:
            state["coefs"] = poly_basis(finite, degree)[1]
        return Transform(name, node, "basis", variables, suffixes=tuple(str(k) for k in range(1, degree + 1)),
                         state=state)
    if fn == "scale":
        x = _arithmetic(positional[0], data, where)
        finite = x[~np.isnan(x)]
        sd = float(np.std(finite, ddof=1)) if len(finite) > 1 else 0.0
        if not sd > 0:
            raise ModelError(f"{where}: the values do not vary, so scale() divides by 0")
        return Transform(name, node, "numeric", variables, state={"center": float(finite.mean()), "scale": sd})
    if fn in ("I", "offset") or fn in _ELEMENTWISE:
        if len(positional) != 1 or keywords:
            raise ModelError(f"{where}: {fn}() takes one expression")
        _arithmetic(positional[0] if fn in ("I", "offset") else node, data, where)   # fails early, naming rows
        return Transform(name, node, "offset" if fn == "offset" else "numeric", variables)
    raise ModelError(f"{where}: {fn}() is not supported")  # pragma: no cover - FUNCTIONS lists the cases above


def _constant(node: Node | None, where: str, default: float) -> float:
    if node is None:
        return default
    if node[0] != "num" or node[1] != int(node[1]) or node[1] < 1:
        raise ModelError(f"{where}: expected a whole number, not {deparse(node)}")
    return node[1]


def is_call(name: str) -> bool:
    """Whether a formula variable is a call of a supported function (``log(x)``), not a column.

    >>> is_call("log(x)"), is_call("x"), is_call("a(b)")
    (True, False, False)
    """
    return bool(_CALL_NAME.fullmatch(name))


def with_calls(data: pd.DataFrame, transforms: dict[str, Transform]) -> pd.DataFrame:
    """``data`` with each call's columns added (the data as given is not changed)."""
    if not transforms:
        return data
    added: dict[str, Any] = {}
    for t in transforms.values():
        added.update(t.columns(data))
    return data.assign(**added)
