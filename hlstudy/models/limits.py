"""How big a model hlstudy fits before it refuses: each limit checked before any work.

A study's ratings estimate tens of fixed effects and a few variance parameters; a formula
that expands to thousands of terms, a factor with a thousand levels among the fixed effects
or a random term with hundreds of parameters is a typing slip far more often than a design,
and would run for minutes and then fail on memory.  Each limit is refused in one line that
names it and the environment variable that raises it (``HLSTUDY_MAX_<NAME>``).

>>> limit("fixed_columns")
1000
"""

from __future__ import annotations

import os

from hlstudy.models.design import ModelError

#: name -> (default, what it counts)
LIMITS: dict[str, tuple[int, str]] = {
    "terms": (256, "fixed-effect terms"),
    "fixed_columns": (1000, "fixed-effect columns"),
    "factor_levels": (1000, "levels of a factor among the fixed effects"),
    "random_parameters": (120, "random-effect variance and covariance parameters"),
    "grid_rows": (100_000, "rows of the reference grid"),
    "dense_effects": (3000, "random effects outside the largest grouping factor"),
    "nagq": (100, "adaptive Gauss-Hermite quadrature nodes"),
}
#: numpy's Gauss-Hermite rule loses its weights (NaN) beyond about 350 nodes: no limit goes past this.
NAGQ_CEILING = 300


def variable(name: str) -> str:
    """The environment variable that sets a limit.

    >>> variable("grid_rows")
    'HLSTUDY_MAX_GRID_ROWS'
    """
    return f"HLSTUDY_MAX_{name.upper()}"


def limit(name: str) -> int:
    """The limit ``name`` (:data:`LIMITS`), or the whole number its environment variable gives."""
    default, _ = LIMITS[name]
    given = os.environ.get(variable(name), "").strip()
    if not given:
        return default
    try:
        value = int(given)
    except ValueError:
        raise ModelError(f"{variable(name)}={given!r} is not a whole number (the limit of {LIMITS[name][1]}, "
                         f"default {default})") from None
    if value < 1:
        raise ModelError(f"{variable(name)}={value} must be at least 1")
    return value


def check(name: str, count: int, what: str, advice: str = "") -> None:
    """Refuse ``count`` of limit ``name`` when it is over the limit: ``what`` says where.

    >>> check("random_parameters", 378, "(a*b*c | g)")
    Traceback (most recent call last):
    ...
    hlstudy.models.design.ModelError: (a*b*c | g) has 378 random-effect ... parameters, over the limit of 120; set ...
    """
    bound = min(limit(name), NAGQ_CEILING) if name == "nagq" else limit(name)
    if count > bound:
        if name == "nagq" and count > NAGQ_CEILING:
            raise ModelError(f"{what} asks for {count:,} {LIMITS[name][1]}: beyond {NAGQ_CEILING} the Gauss-Hermite "
                             "rule's weights underflow (the likelihood becomes -inf); 5 to 25 nodes are accurate "
                             "for a study's models")
        raise ModelError(f"{what} has {count:,} {LIMITS[name][1]}, over the limit of {bound:,}"
                         + (f"; {advice}" if advice else "") + f"; set {variable(name)} to raise it")
