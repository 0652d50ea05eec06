"""Pen-down strokes: where a trajectory is split at pen lifts.

Generated files carry a contact flag, so a stroke is a run of ``contact == True`` rows.
Human recordings have no flag: the touchscreen only reports the pen while it touches, so a
lift shows as a jump.  The rule is the authors' (published MATLAB pipeline): a lift lies
between samples ``i`` and ``i + 1`` when the x-y step is longer than ``jump_mm`` (5 mm)
*and* the force at sample ``i + 1`` is below ``force_n`` (0.75 N), i.e. the pen lands
lightly somewhere else.  A fast but firm pen-down movement is not a lift.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

PEN_LIFT_JUMP_MM = 5.0
PEN_LIFT_FORCE_N = 0.75


def _start_of_each(bounds: np.ndarray | None, n: int) -> np.ndarray:
    """The first position of each position's trajectory (bounds: trajectories laid end to end)."""
    bounds = np.array([0, n]) if bounds is None else np.asarray(bounds)
    return np.repeat(bounds[:-1], np.diff(bounds))


def human_stroke_index(x_mm: np.ndarray, y_mm: np.ndarray, force_n: np.ndarray,
                       jump_mm: float = PEN_LIFT_JUMP_MM, force_limit_n: float = PEN_LIFT_FORCE_N,
                       bounds: np.ndarray | None = None) -> np.ndarray:
    """Stroke number (0, 1, ...) of every sample of one human trajectory, or of every
    trajectory laid end to end when ``bounds`` gives where each starts (and the last ends).

    >>> human_stroke_index(np.array([0, 1, 9, 10.]), np.zeros(4), np.array([1, 1, .5, 1])).tolist()
    [0, 0, 1, 1]
    >>> human_stroke_index(np.array([0, 9, 0, 9.]), np.zeros(4), np.full(4, .5), bounds=np.array([0, 2, 4])).tolist()
    [0, 1, 0, 1]
    """
    x_mm, y_mm, force_n = (np.asarray(v, dtype=float) for v in (x_mm, y_mm, force_n))
    if len(x_mm) == 0:
        return np.zeros(0, dtype=np.int64)
    step = np.hypot(np.diff(x_mm), np.diff(y_mm))
    lift = (step > jump_mm) & (force_n[1:] < force_limit_n)
    if bounds is None:
        return np.concatenate([[0], np.cumsum(lift)]).astype(np.int64)
    start = _start_of_each(bounds, len(x_mm))
    count = np.concatenate([[0], np.cumsum(lift & (start[1:] != np.arange(1, len(x_mm))))]).astype(np.int64)
    return count - count[start]


def contact_stroke_index(contact: np.ndarray, bounds: np.ndarray | None = None) -> np.ndarray:
    """Stroke number of every pen-down row from a contact flag; -1 on pen-up rows (one
    trajectory, or every trajectory laid end to end when ``bounds`` gives where each starts).

    >>> contact_stroke_index(np.array([True, True, False, True])).tolist()
    [0, 0, -1, 1]
    """
    contact = np.asarray(contact, dtype=bool)
    if contact.size == 0:
        return np.zeros(0, dtype=np.int64)
    start = _start_of_each(bounds, contact.size)
    starts = contact & ((start == np.arange(contact.size)) | ~np.concatenate([[False], contact[:-1]]))
    count = np.cumsum(starts)
    # The strokes begun before each trajectory's first row belong to the trajectories before it.
    before = (count - starts)[start]
    return np.where(contact, count - before - 1, -1).astype(np.int64)


def add_stroke_column(frame: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """A copy of a tidy trajectory frame with a ``stroke`` column (-1 = pen up).

    Uses the ``contact`` column when the frame has one (generated files), the pen-lift rule
    otherwise (human files).  ``keys`` name one trajectory (e.g. ``TRAJECTORY_KEYS``).

    >>> df = pd.DataFrame({"char_id": "A", "x_mm": [0, 1, 9.], "y_mm": 0., "force_n": [1, 1, .2]})
    >>> add_stroke_column(df, ["char_id"])["stroke"].tolist()
    [0, 0, 1]
    """
    out = frame.copy()
    stroke = np.empty(len(out), dtype=np.int64)
    groups = out.groupby(keys, observed=True, sort=False).indices
    for rows in groups.values():
        if "contact" in out.columns:
            stroke[rows] = contact_stroke_index(out["contact"].to_numpy()[rows])
        else:
            stroke[rows] = human_stroke_index(out["x_mm"].to_numpy()[rows], out["y_mm"].to_numpy()[rows],
                                              out["force_n"].to_numpy()[rows])
    out["stroke"] = stroke
    return out
