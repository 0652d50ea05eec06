"""The one optimiser driver of every model the package fits, and what it reports
(:class:`OptSummary`, after MixedModels.jl's ``OptSummary`` and lme4's ``@optinfo``).

:func:`minimise` takes an objective that returns its value and its exact gradient:

1. L-BFGS-B from the start within the bounds (lme4's: 0 below each variance parameter that is
   a standard deviation, nothing elsewhere);
2. Newton steps on the exact gradient, with the Hessian by central differences of that
   gradient, until a step no longer moves the optimum (at most :data:`NEWTON_STEPS`).  A
   parameter that reaches its bound is held there exactly (a variance of 0, not 1e-6), as are
   the parameters the model says it makes redundant (``dependent``: in a covariance factor, the
   column under a zero diagonal).

What is reported then does not depend on the path: from any start, on any BLAS, the optimum
is the same to the rounding of the gradient (~1e-12 relative), where an optimiser that stops
at its tolerance leaves the fourth to seventh digit to chance.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import linalg, optimize

#: Newton steps after the quasi-Newton search, at most.
NEWTON_STEPS = 8
#: A parameter within this of its bound is on it (held there exactly).
BOUND_TOL = 1e-9
#: A Newton step this small, relative to the parameter, ends the polish.
STEP_TOL = 1e-12
#: The quasi-Newton search stops at a projected gradient this small relative to the objective.
SEARCH_GTOL = 1e-7


@dataclass(frozen=True)
class OptSummary:
    """What :func:`minimise` did and where it ended.

    ``x`` the optimum, ``fmin`` the objective there, ``gradient`` its gradient (the parameters
    held at their bound included), ``held`` a mask of the parameters held at their bound (or
    redundant there), ``hessian`` the Hessian over the free parameters at the optimum (central
    differences of the exact gradient; None where it was not needed), ``evaluations`` how often
    the objective and its gradient were computed, ``newton_steps`` the Newton steps taken,
    ``stationary`` whether the free gradient vanished (to :data:`STEP_TOL` steps), ``message``
    the quasi-Newton search's own.
    """

    x: np.ndarray
    fmin: float
    gradient: np.ndarray
    held: np.ndarray
    hessian: np.ndarray | None
    evaluations: int
    newton_steps: int
    stationary: bool
    message: str

    @property
    def free(self) -> np.ndarray:
        """Indices of the parameters not held at a bound."""
        return np.flatnonzero(~self.held)

    def scaled_gradient(self) -> np.ndarray:
        """lme4's check: the free gradient scaled by the Hessian's Cholesky factor, element by element
        the smaller of it and the plain gradient (``checkConv``'s ``pmin(abs(scgrad), abs(grad))``);
        NaN where the Hessian is not positive definite."""
        g = self.gradient[self.free]
        if self.hessian is None or not len(g):
            return np.abs(g)
        try:
            scaled = linalg.solve_triangular(linalg.cholesky(self.hessian, lower=False), g, lower=False,
                                             trans="T")
        except (linalg.LinAlgError, ValueError):
            return np.full(len(g), np.nan)
        return np.minimum(np.abs(scaled), np.abs(g))


class _Counted:
    """The objective with a count of its evaluations and a memory of the last point."""

    def __init__(self, fun: Callable[[np.ndarray], tuple[float, np.ndarray]]) -> None:
        self.fun, self.count = fun, 0
        self.last: tuple[bytes, float, np.ndarray] | None = None

    def __call__(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        key = np.asarray(x, dtype=float).tobytes()
        if self.last is not None and self.last[0] == key:
            return self.last[1], self.last[2]
        self.count += 1
        value, grad = self.fun(np.asarray(x, dtype=float))
        value = float(value)
        grad = np.asarray(grad, dtype=float)
        if not (np.isfinite(value) and np.all(np.isfinite(grad))):
            value, grad = np.inf, np.zeros(len(x))
        self.last = (key, value, grad)
        return value, grad


def gradient_hessian(gradient: Callable[[np.ndarray], np.ndarray], x: np.ndarray, free: np.ndarray,
                     steps: np.ndarray | None = None) -> np.ndarray:
    """The Hessian over the ``free`` parameters by central differences of an exact ``gradient``,
    symmetrised.

    >>> gradient_hessian(lambda v: np.array([2 * v[0] * v[1], v[0] ** 2]), np.array([1.0, 3.0]), np.arange(2))
    array([[6., 2.],
           [2., 0.]])
    """
    x = np.asarray(x, dtype=float)
    h = 1e-5 * np.maximum(np.abs(x), 1e-1) if steps is None else steps
    out = np.empty((len(free), len(free)))
    for column, i in enumerate(free):
        up, down = x.copy(), x.copy()
        up[i] += h[i]
        down[i] -= h[i]
        out[:, column] = (gradient(up)[free] - gradient(down)[free]) / (2 * h[i])
    return (out + out.T) / 2


def minimise(fun: Callable[[np.ndarray], tuple[float, np.ndarray]], start: np.ndarray, lower: np.ndarray,
             upper: np.ndarray | None = None, *, canonical: Callable[[np.ndarray], np.ndarray] | None = None,
             dependent: Callable[[np.ndarray], np.ndarray] | None = None, hessian: bool = True,
             search: bool = True, newton: bool = True, max_iter: int = 2000) -> OptSummary:
    """Minimise ``fun`` (value and exact gradient) within ``lower``/``upper`` from ``start``.

    ``canonical(x)``: the same model in canonical parameters (e.g. a covariance factor with a
    non-negative diagonal), applied after each stage; ``dependent(held)``: the parameters that a
    held set makes redundant.  ``hessian``: also return the free Hessian at the optimum.
    ``search=False`` starts with the Newton steps (a start already near the optimum, e.g. the
    quasi-Newton search's in other coordinates); ``newton=False`` stops after the search.

    >>> s = minimise(lambda v: ((v[0] - 2) ** 2 + v[1] ** 2, np.array([2 * (v[0] - 2), 2 * v[1]])),
    ...              np.array([5.0, 1.0]), np.array([0.0, 0.5]))
    >>> s.x.tolist(), s.held.tolist()
    ([2.0, 0.5], [False, True])
    """
    problem = _Problem(_Counted(fun), np.asarray(lower, dtype=float), upper, canonical, dependent)
    x = np.clip(np.asarray(start, dtype=float), problem.lower, problem.upper)
    message, steps = "no free parameter", 0
    held, hess, stationary = problem.held(x), None, False
    for attempt in range(1 + len(x)):
        if len(x) and (search or attempt):
            # the search only has to bring Newton close: stop it at a gradient relative to the
            # objective's size, before its line search works at the gradient's rounding
            gtol = SEARCH_GTOL * max(1.0, abs(problem.objective(x)[0])) if np.isfinite(problem.objective(x)[0]) \
                else 1e-6
            result = optimize.minimize(problem.objective, x, jac=True, method="L-BFGS-B", bounds=problem.bounds,
                                       options={"maxiter": max_iter, "ftol": 1e-12, "gtol": gtol, "maxcor": 20})
            x, message = np.clip(result.x, problem.lower, problem.upper), str(result.message)
        if not newton:
            held = problem.held(x)
            break
        x, held, hess, taken, stationary = _newton(problem, problem.canonical(x))
        steps += taken
        inside = problem.saddle_directions(x, held)
        if not len(inside):
            break
        x = x.copy()
        x[inside] = problem.lower[inside] + 10 * RELEASE_STEP   # off the saddle, inwards
        x = problem.canonical(x)
    free = np.flatnonzero(~held)
    if hessian and len(free) and hess is None:
        hess = gradient_hessian(problem.gradient, x, free)
    value, grad = problem.objective(x)
    return OptSummary(x, float(value), grad, held, hess if hessian else None, problem.objective.count, steps,
                      stationary, message)


#: How far inside its bound a held parameter is moved to see whether the objective falls there.
RELEASE_STEP = 1e-3


class _Problem:
    """The objective with its bounds and the model's canonical form."""

    def __init__(self, objective: _Counted, lower: np.ndarray, upper: np.ndarray | None,
                 canonical: Callable[[np.ndarray], np.ndarray] | None,
                 dependent: Callable[[np.ndarray], np.ndarray] | None) -> None:
        self.objective, self.lower = objective, lower
        self.upper = np.full(len(lower), np.inf) if upper is None else np.asarray(upper, dtype=float)
        self.canonical = canonical or (lambda v: v)
        self.dependent = dependent
        self.bounds = [(lo if np.isfinite(lo) else None, hi if np.isfinite(hi) else None)
                       for lo, hi in zip(self.lower, self.upper, strict=True)]

    def gradient(self, x: np.ndarray) -> np.ndarray:
        return self.objective(x)[1]

    def on_lower(self, x: np.ndarray) -> np.ndarray:
        lo = self.lower
        return np.isfinite(lo) & ((x - lo) <= BOUND_TOL * np.maximum(1.0, np.abs(np.nan_to_num(lo))))

    def on_upper(self, x: np.ndarray) -> np.ndarray:
        hi = self.upper
        return np.isfinite(hi) & ((hi - x) <= BOUND_TOL * np.maximum(1.0, np.abs(np.nan_to_num(hi))))

    def held(self, x: np.ndarray) -> np.ndarray:
        """The parameters on a bound, and those they make redundant."""
        at = self.on_lower(x) | self.on_upper(x)
        return at | self.dependent(at) if self.dependent is not None else at

    def snapped(self, x: np.ndarray) -> np.ndarray:
        """The parameters on a bound exactly there."""
        return self.canonical(np.where(self.on_lower(x), self.lower, np.where(self.on_upper(x), self.upper, x)))

    def saddle_directions(self, x: np.ndarray, held: np.ndarray) -> np.ndarray:
        """The parameters on their lower bound where the objective falls a step inside: a standard
        deviation at zero has a zero derivative there (the objective is even in it), so first
        derivatives cannot tell a boundary minimum from a saddle."""
        value = self.objective(x)[0]
        out = []
        for i in np.flatnonzero(self.on_lower(x)):
            trial = x.copy()
            trial[i] = self.lower[i] + RELEASE_STEP
            if self.objective(self.canonical(trial))[0] < value - 1e-10 * max(1.0, abs(value)):
                out.append(i)
        return np.array(out, dtype=int)


def _newton(problem: _Problem, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, int, bool]:
    """Newton steps on the exact gradient from ``x`` (the held parameters fixed): the point, the
    held mask, the free Hessian at the point (None if not computed there), the steps taken and
    whether the free gradient vanished."""
    held = problem.held(x)
    x = problem.snapped(x)
    value, grad = problem.objective(x)
    hess, hess_at, steps, reuse = None, None, 0, False
    for _ in range(NEWTON_STEPS):
        free = np.flatnonzero(~held)
        if not len(free):
            return x, held, None, steps, True
        if not (reuse and hess is not None and hess.shape[0] == len(free)):
            hess, hess_at = gradient_hessian(problem.gradient, x, free), x
        try:
            step = -linalg.cho_solve(linalg.cho_factor(hess, lower=True), grad[free])
        except linalg.LinAlgError:
            return x, held, hess, steps, False   # not positive definite: no minimum for Newton to polish
        trial = x.copy()
        trial[free] += step
        crossing = np.any((trial < problem.lower) | (trial > problem.upper))
        trial = problem.canonical(np.clip(trial, problem.lower, problem.upper))
        new_value, new_grad = problem.objective(trial)
        new_held = problem.held(trial)
        new_norm = float(np.max(np.abs(new_grad[~new_held]))) if np.any(~new_held) else 0.0
        if not np.isfinite(new_value) or (new_value > value + 1e-9 * max(1.0, abs(value))
                                          and new_norm >= np.max(np.abs(grad[free]))):
            return x, held, hess, steps, False   # the step made things worse: the search's point stays
        steps += 1
        small = float(np.max(np.abs(step) / np.maximum(np.abs(x[free]), 1.0))) <= STEP_TOL
        # near the optimum the Hessian barely changes: keep it while the gradient falls fast
        reuse = new_norm < 0.1 * float(np.max(np.abs(grad[free])))
        x, value, grad = trial, new_value, new_grad
        if crossing or np.any(new_held != held):
            held = new_held
            x = problem.snapped(x)
            value, grad = problem.objective(x)
            reuse = False
            continue
        if small or new_norm == 0.0:
            break
    else:
        return x, held, hess if hess_at is x else None, steps, False
    return x, held, hess if hess_at is x else None, steps, True
