"""lme4's model formulas, parsed: ``Reaction ~ Days + (Days | Subject)``.

The language is R's (``?formula``) with lme4's random-effect terms (``?lme4::lmer``):

* fixed part: ``+``, ``-``, ``*`` (``a*b`` = ``a + b + a:b``), ``:``, ``/`` (``a/b`` =
  ``a + a:b``), ``^`` on a sum (``(a+b+c)^2``: interactions up to order 2), ``1`` / ``0`` /
  ``-1`` for the intercept, parentheses, and back-quoted names (```my score```);
* random terms, at the top level of the right-hand side: ``(expr | g)`` with correlated
  effects, ``(expr || g)`` with uncorrelated ones (one term per column of ``expr``),
  ``g`` a column, an interaction ``a:b`` or a nesting ``a/b`` (= ``(expr | a) + (expr | b:a)``, lme4's names).

Terms come out as R orders them: by degree (main effects, then two-way interactions, ...),
within a degree in the order they were written, and the variables of an interaction in the
order they first appear in the formula (R's ``terms()``).  A syntax error names the
position: ``formula error at character 14 of 'y ~ x + (1 | )' (just after 'y ~ x + (1 |'):
expected the grouping column's name after '|'``.

R's functions of a column are variables of their own, named as R deparses them:
``factor(x)``, ``C(x, contr.sum)``, ``log(x)``, ``scale(x)``, ``I(x^2)``, ``poly(x, 2)``,
``offset(x)``, ... (:mod:`hlstudy.models.transforms` evaluates them); ``offset()`` terms are
kept apart (:attr:`Formula.offsets`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from hlstudy.models.design import ModelError, quote_name
from hlstudy.models.limits import check
from hlstudy.models.transforms import deparse, parse_call

Term = tuple[str, ...]   # the variables of one term, in formula order; () is the intercept


def term_label(term: Term) -> str:
    """R's label of a term: its variables joined by ``:``, each back-quoted where it must be
    (so a column named ``a:b`` is the term ```a:b``` and never the interaction ``a:b``).

    >>> term_label(("case", "feat")), term_label(("a:b",))
    ('case:feat', '`a:b`')
    """
    return ":".join(quote_name(v) for v in term)


_TOKEN = re.compile(r"\s*(?:(?P<name>[A-Za-z.][A-Za-z0-9._]*)|`(?P<quoted>[^`]+)`|(?P<number>\d+(?:\.\d*)?)"
                    r"|(?P<op>\|\||[~+\-*/:^()|]))")


@dataclass(frozen=True)
class RandomTerm:
    """One random-effect term ``(expr | group)`` after expansion: its model terms, whether it has
    an intercept, and its grouping variables (several: their interaction, ``a:b``)."""

    terms: tuple[Term, ...]
    intercept: bool
    group: tuple[str, ...]

    @property
    def group_name(self) -> str:
        """The grouping factor as lme4 names it (``Subject``, ``batch:cask``)."""
        return ":".join(self.group)

    @property
    def label(self) -> str:
        """The term in lme4's notation, e.g. ``(1 + Days | Subject)``."""
        parts = (["1"] if self.intercept else ["0"]) + [term_label(t) for t in self.terms]
        return f"({' + '.join(parts)} | {self.group_name})"


@dataclass(frozen=True)
class Formula:
    """A parsed lme4 formula: response, fixed terms (R's order), intercept, random terms."""

    text: str
    response: str
    fixed: tuple[Term, ...]
    intercept: bool
    random: tuple[RandomTerm, ...]
    dropped: tuple[str, ...] = ()   # fixed terms that held the response, dropped as R drops them
    offsets: tuple[str, ...] = ()   # offset(...) terms: added to the linear predictor, no coefficient

    @property
    def notes(self) -> list[str]:
        """What the formula's reading changed (R's warning when the response is on the right)."""
        if not self.dropped:
            return []
        return [f"the response {quote_name(self.response)} appeared on the right-hand side and was dropped "
                f"({', '.join(self.dropped)}), as R drops it: a model of a response by itself tests nothing"]

    @property
    def variables(self) -> tuple[str, ...]:
        """Every column the formula uses, response first, each once."""
        seen: dict[str, None] = {self.response: None}
        seen.update(dict.fromkeys(self.offsets))
        for term in self.fixed:
            seen.update(dict.fromkeys(term))
        for r in self.random:
            for term in r.terms:
                seen.update(dict.fromkeys(term))
            seen.update(dict.fromkeys(r.group))
        return tuple(seen)

    @property
    def fixed_labels(self) -> tuple[str, ...]:
        """R's term labels of the fixed part (``case``, ``case:feat``)."""
        return tuple(term_label(t) for t in self.fixed)


@dataclass
class _Value:
    """What an expression denotes: its terms (in order), its intercept (None: not said), and,
    for a parenthesised ``expr | g``, the random terms it makes."""

    terms: list[frozenset[str]]
    intercept: bool | None = None
    random: list[RandomTerm] | None = None
    start: int = 0


class _Parser:
    def __init__(self, text: str) -> None:
        self.text = text
        self.tokens: list[tuple[str, str, int]] = []
        pos = 0
        while pos < len(text):
            if text[pos:].strip() == "":
                break
            m = _TOKEN.match(text, pos)
            if m is None:
                at = pos + len(text[pos:]) - len(text[pos:].lstrip())
                self.fail(at, f"unexpected {text[at]!r}")
            kind = m.lastgroup
            value = m.group(kind)
            start = m.start(kind) - (1 if kind == "quoted" else 0)
            if kind == "quoted":
                kind = "name"
            if kind == "name" and m.group("name") and text[m.end():].lstrip().startswith("("):
                end = self.call_end(text, text.index("(", m.end()), start)
                try:
                    call = deparse(parse_call(text[start:end]))
                except ModelError as error:
                    self.fail(start, str(error))
                self.tokens.append(("name", call, start))
                pos = end
                continue
            self.tokens.append((kind, value, start))
            pos = m.end()
        self.i = 0
        self.order: dict[str, int] = {}

    def call_end(self, text: str, opening: int, start: int) -> int:
        """Where the call whose ``(`` is at ``opening`` ends (just after its ``)``)."""
        depth, quoted = 0, False
        for pos in range(opening, len(text)):
            ch = text[pos]
            if ch == "`":
                quoted = not quoted
            elif not quoted and ch == "(":
                depth += 1
            elif not quoted and ch == ")":
                depth -= 1
                if depth == 0:
                    return pos + 1
        self.fail(start, "the call's '(' is never closed")
        raise AssertionError  # pragma: no cover

    def fail(self, at: int, message: str) -> None:
        where = f"just after {self.text[:at].rstrip()!r}" if self.text[:at].strip() else "at its start"
        raise ModelError(f"formula error at character {at + 1} of {self.text!r} ({where}): {message}")

    def peek(self) -> tuple[str, str, int]:
        return self.tokens[self.i] if self.i < len(self.tokens) else ("end", "", len(self.text.rstrip()))

    def take(self, op: str | None = None) -> tuple[str, str, int]:
        token = self.peek()
        if op is not None and token[1] != op:
            self.fail(token[2], f"expected {op!r}" + (" here" if token[0] != "end" else ", found the end"))
        self.i += 1
        return token

    # grammar, lowest precedence first: bar < sum < product (* /) < interaction (:) < power (^) < atom
    def formula(self) -> Formula:
        kind, name, at = self.peek()
        if kind != "name":
            self.fail(at, "expected the response's column name before '~'")
        self.take()
        self.order.setdefault(name, len(self.order))
        self.take("~")
        value = self.sum(top=True)
        kind, _, at = self.peek()
        if kind != "end":
            self.fail(at, "unexpected text (a '|' belongs inside parentheses: (1 | g))")
        if not value.terms and value.intercept is False and not value.random:
            self.fail(len(self.text) - 1, "the model has no terms")
        for r in value.random or ():
            if name in r.group or any(name in t for t in r.terms):
                self.fail(at, f"the response {name!r} is also in the random-effect term {r.label}: a response "
                              "cannot group or vary itself")
        fixed = self.ordered(value.terms)
        offsets = tuple(t[0] for t in fixed if len(t) == 1 and t[0].startswith("offset("))
        if any(v.startswith("offset(") for t in fixed if len(t) > 1 for v in t):
            self.fail(at, "an offset() cannot be part of an interaction")
        fixed = tuple(t for t in fixed if not (len(t) == 1 and t[0] in offsets))
        dropped = tuple(term_label(t) for t in fixed if name in t)
        return Formula(self.text, name, tuple(t for t in fixed if name not in t), value.intercept is not False,
                       tuple(value.random or ()), dropped, offsets)

    def bounded(self, terms: list[frozenset[str]], at: int) -> list[frozenset[str]]:
        """``terms`` without repeats, refused (before any work on them) beyond the term limit."""
        unique = list(dict.fromkeys(terms))
        check("terms", len(unique), f"formula {self.text!r} (at character {at + 1})",
              "a study's ratings cannot estimate that many")
        return unique

    def ordered(self, terms: list[frozenset[str]]) -> tuple[Term, ...]:
        unique = list(dict.fromkeys(t for t in terms if t))
        by_degree = sorted(unique, key=len)   # stable: written order within a degree
        return tuple(tuple(sorted(t, key=self.order.__getitem__)) for t in by_degree)

    def sum(self, top: bool = False) -> _Value:
        left = self.product()
        self.check_random(left, top)
        while self.peek()[1] in ("+", "-"):
            _, op, at = self.take()
            right = self.product()
            self.check_random(right, top)
            if op == "-":
                if right.random:
                    self.fail(at, "a random-effect term cannot be subtracted")
                removed = set(right.terms)
                left.terms = [t for t in left.terms if t not in removed]
                if right.intercept is not None:   # "- 1" removes the intercept, "- 0" puts it back
                    left.intercept = not right.intercept
            else:
                left.terms += right.terms
                if right.intercept is not None:   # the later of "0 + ..." and "... + 1" wins, as in R
                    left.intercept = right.intercept
                if right.random:
                    left.random = (left.random or []) + right.random
        return left

    def check_random(self, value: _Value, top: bool) -> None:
        if value.random and not top:
            self.fail(value.start, "a random-effect term (expr | g) may only be added to the formula's right-hand "
                                   "side, not nested in another term")

    def product(self) -> _Value:
        left = self.interaction()
        while self.peek()[1] in ("*", "/"):
            _, op, at = self.take()
            right = self.interaction()
            for side in (left, right):
                if side.random:
                    self.fail(at, f"a random-effect term cannot be combined with {op!r}")
            if op == "*":
                crossed = [a | b for a in left.terms for b in right.terms]
                left = _Value(self.bounded(left.terms + right.terms + crossed, at), left.intercept, start=left.start)
            else:
                whole = frozenset().union(*left.terms) if left.terms else frozenset()
                left = _Value(self.bounded(left.terms + [whole | b for b in right.terms], at), left.intercept,
                              start=left.start)
        return left

    def interaction(self) -> _Value:
        left = self.power()
        while self.peek()[1] == ":":
            _, _, at = self.take()
            right = self.power()
            if left.random or right.random:
                self.fail(at, "a random-effect term cannot be part of an interaction")
            left = _Value(self.bounded([a | b for a in left.terms for b in right.terms], at), start=left.start)
        return left

    def power(self) -> _Value:
        base = self.atom()
        if self.peek()[1] == "^":
            _, _, at = self.take()
            kind, number, where = self.take()
            if kind != "number" or not number.isdigit() or int(number[:7]) < 1:
                self.fail(where, "expected a whole number after '^'")
            if base.random:
                self.fail(at, "a random-effect term cannot be raised to a power")
            # (a + b + c)^k: every interaction of up to k of the terms; it stops growing after
            # as many steps as there are variables (case^30 is case)
            result = list(dict.fromkeys(base.terms))
            for _ in range(min(int(number[:7]), len(result) + 1) - 1):
                grown = self.bounded(result + [a | b for a in result for b in base.terms], at)
                if len(grown) == len(result):
                    break
                result = grown
            base = _Value(result, base.intercept, start=base.start)
        return base

    def atom(self) -> _Value:
        kind, value, at = self.take()
        if kind == "name":
            self.order.setdefault(value, len(self.order))
            return _Value([frozenset([value])], start=at)
        if kind == "number":
            if value not in ("0", "1"):
                self.fail(at, f"a number in a formula is 0 or 1 (the intercept), not {value}")
            return _Value([], intercept=value == "1", start=at)
        if value == "-":
            inner = self.atom()
            if inner.random:
                self.fail(at, "a random-effect term cannot be negated")
            return _Value([], intercept=not inner.intercept if inner.intercept is not None else None, start=at) \
                if not inner.terms else self.fail(at, "'-' removes terms: write a - b")
        if value == "(":
            inner = self.sum()
            _, bar, bar_at = self.peek()
            if bar in ("|", "||"):
                self.take()
                group = self.grouping()
                self.take(")")
                return _Value([], random=self.random_terms(inner, group, bar == "||", bar_at), start=at)
            self.take(")")
            inner.start = at
            return inner
        if kind == "end":
            self.fail(at, "the formula ends where a term is expected")
        self.fail(at, f"expected a term, found {value!r}")
        raise AssertionError  # pragma: no cover - fail always raises

    def grouping(self) -> list[tuple[str, ...]]:
        """``g``, ``a:b`` or ``a/b/c``: the grouping factors the term is repeated for."""
        parts: list[list[str]] = [[]]
        while True:
            kind, value, at = self.take()
            if kind != "name":
                self.fail(at, "expected the grouping column's name after '|'")
            self.order.setdefault(value, len(self.order))
            parts[-1].append(value)
            op = self.peek()[1]
            if op == ":":
                self.take()
            elif op == "/":
                self.take()
                parts.append([])
            else:
                break
        # a/b/c: a, b:a, c:b:a - each level nested in the ones before, named innermost first (lme4's)
        out: list[tuple[str, ...]] = []
        prefix: list[str] = []
        for part in parts:
            prefix = part + prefix
            out.append(tuple(prefix))
        return out

    def random_terms(self, inner: _Value, groups: list[tuple[str, ...]], uncorrelated: bool,
                     at: int) -> list[RandomTerm]:
        if inner.random:
            self.fail(at, "random-effect terms cannot be nested in one another")
        terms = self.ordered(inner.terms)
        intercept = inner.intercept is not False
        if not terms and not intercept:
            self.fail(at, "the random-effect term has no columns: (0 | g)")
        out = []
        for group in groups:
            if uncorrelated:
                # lme4's (x || g): (1 | g) + (0 + x | g) + ..., one independent term per column
                out += ([RandomTerm((), True, group)] if intercept else [])
                out += [RandomTerm((t,), False, group) for t in terms]
            else:
                out.append(RandomTerm(terms, intercept, group))
        return out


def parse_formula(text: str) -> Formula:
    """Parse an lme4 model formula.

    >>> f = parse_formula("Reaction ~ Days + (Days | Subject)")
    >>> f.response, f.fixed_labels, f.random[0].label
    ('Reaction', ('Days',), '(1 + Days | Subject)')
    >>> [r.label for r in parse_formula("y ~ a*b + (1 | g/h)").random], parse_formula("y ~ a*b").fixed_labels
    (['(1 | g)', '(1 | h:g)'], ('a', 'b', 'a:b'))
    """
    if not isinstance(text, str):
        if hasattr(text, "columns"):   # hl.lmer(data, formula): R users' other order, in some packages
            raise ModelError("the formula comes first, then the data, as in R's lmer(formula, data): "
                             "hl.lmer('score ~ case + (1 | rater)', data); a DataFrame was given as the formula")
        raise ModelError(f"a model formula is text reading 'response ~ terms', e.g. 'score ~ case + (1 | rater)'; "
                         f"got a {type(text).__name__}")
    if "~" not in text:
        shown = text if len(text) <= 80 else text[:77] + "..."
        raise ModelError(f"a model formula reads 'response ~ terms', e.g. 'score ~ case + (1 | rater)'; got {shown!r}")
    return _Parser(text).formula()
