"""Speed peaks of a stroke: local maxima and their topographic prominence.

The definitions are those of ``scipy.signal.find_peaks`` and ``peak_prominences`` (a flat
top counts once, at its middle sample; a maximum at either end of the signal is not a
peak; prominence is the height above the higher of the two lowest points on the way to
higher ground on either side, or to the signal's ends).  They are computed here because
importing ``scipy.signal`` imports ``scipy.stats`` with it (1-2 s), longer than the whole
feature table takes; ``tests/test_kinematics.py`` checks both against scipy on random and
plateau-heavy signals.
"""

from __future__ import annotations

import numpy as np


def local_maxima(x: np.ndarray) -> np.ndarray:
    """Indices of the local maxima of ``x`` (flat tops at their middle, rounded down).

    >>> local_maxima(np.array([0, 2, 1, 3, 3, 3, 0, 4.])).tolist()
    [1, 4]
    """
    x = np.asarray(x, dtype=float)
    if x.size < 3:
        return np.zeros(0, dtype=np.intp)
    rise = x[1:] > x[:-1]
    fall = x[1:] < x[:-1]
    if not (rise | fall).all():
        return _plateau_maxima(x)
    # No two neighbours equal (the usual filtered speed): a peak rises, then falls.
    return (np.flatnonzero(rise[:-1] & fall[1:]) + 1).astype(np.intp)


def _plateau_maxima(x: np.ndarray) -> np.ndarray:
    # Runs of equal neighbours: a run is a peak when both neighbouring runs are lower.
    starts = np.concatenate([[0], np.flatnonzero(x[1:] != x[:-1]) + 1])
    ends = np.concatenate([starts[1:] - 1, [x.size - 1]])
    values = x[starts]
    inner = slice(1, values.size - 1)
    peak = (values[:-2] < values[inner]) & (values[2:] < values[inner])
    return ((starts[inner] + ends[inner]) // 2)[peak].astype(np.intp)


def peak_prominences(x: np.ndarray, peaks: np.ndarray) -> np.ndarray:
    """Prominence of each peak of ``x`` (same units as ``x``).

    >>> peak_prominences(np.array([0, 2, 1, 3, 0.]), np.array([1, 3])).tolist()
    [1.0, 3.0]
    """
    x = np.asarray(x, dtype=float)
    peaks = np.asarray(peaks, dtype=np.intp)
    if peaks.size == 0:
        return np.zeros(0)
    # One row per peak: the stretch around it up to the nearest strictly higher sample on
    # each side (or the signal's end); its lowest point on either side is the base.
    height = x[peaks][:, None]
    position = np.arange(x.size)
    higher = x[None, :] > height
    left_stop = np.where(higher & (position < peaks[:, None]), position, -1).max(axis=1)
    right_stop = np.where(higher & (position > peaks[:, None]), position, x.size).min(axis=1)
    left = (position > left_stop[:, None]) & (position <= peaks[:, None])
    right = (position >= peaks[:, None]) & (position < right_stop[:, None])
    left_base = np.where(left, x, np.inf).min(axis=1)
    right_base = np.where(right, x, np.inf).min(axis=1)
    return x[peaks] - np.maximum(left_base, right_base)


def count_prominent_peaks(x: np.ndarray, min_prominence: float) -> int:
    """Number of local maxima of ``x`` whose prominence is at least ``min_prominence``:
    ``len(scipy.signal.find_peaks(x, prominence=min_prominence)[0])``.

    >>> count_prominent_peaks(np.array([0, 5, 4.5, 6, 1, 3, 0]), 1.0)
    2
    """
    peaks = local_maxima(x)
    if peaks.size == 0:
        return 0
    # A peak lower than min_prominence above the signal's minimum cannot be prominent enough.
    x = np.asarray(x, dtype=float)
    peaks = peaks[x[peaks] - x.min() >= min_prominence]
    return int(np.count_nonzero(peak_prominences(x, peaks) >= min_prominence))


def count_prominent_peaks_many(signals: list[np.ndarray], min_prominence: np.ndarray, group: int = 64) -> np.ndarray:
    """:func:`count_prominent_peaks` of each signal with its own ``min_prominence``, all at
    once: the maxima from one pass over the signals laid end to end between +inf sentinels
    (which end a flat top or a search for higher ground as a signal's ends do), the
    prominences with signals of similar length side by side in a matrix.  Thousands of strokes
    then cost a few dozen array operations instead of a few dozen each; the same counts (a
    test checks it against scipy).

    >>> count_prominent_peaks_many([np.array([0, 5, 4.5, 6, 1, 3, 0]), np.array([0, 1, 0.])], np.array([1.0, 0.5]))
    array([2, 1])
    """
    lengths = np.array([len(v) for v in signals], dtype=np.intp)
    limits = np.asarray(min_prominence, dtype=float)
    counts = np.zeros(len(signals), dtype=np.int64)
    if not signals:
        return counts
    sentinel = np.array([np.inf])
    flat = np.concatenate([part for v in signals for part in (sentinel, np.asarray(v, dtype=float))] + [sentinel])
    first = np.concatenate([[0], np.cumsum(lengths + 1)[:-1]]) + 1  # where each signal starts in flat
    # runs of equal values; a finite run between two lower runs is a peak, at its middle
    starts = np.concatenate([[0], np.flatnonzero(flat[1:] != flat[:-1]) + 1])
    ends = np.concatenate([starts[1:] - 1, [flat.size - 1]])
    values = flat[starts]
    inner = slice(1, values.size - 1)
    peak = (values[:-2] < values[inner]) & (values[2:] < values[inner]) & np.isfinite(values[inner])
    at = (starts[inner] + ends[inner])[peak] // 2
    owner = np.searchsorted(first, at, side="right") - 1
    height = flat[at]
    lowest = np.array([v.min() if len(v) else np.inf for v in signals])
    tall = height - lowest[owner] >= limits[owner]  # lower than that above the minimum: not prominent
    owner, at, height = owner[tall], at[tall] - first[owner[tall]], height[tall]
    order = np.argsort(lengths, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    for start in range(0, order.size, group):
        members = order[start:start + group]
        chosen = (rank[owner] >= start) & (rank[owner] < start + members.size)
        if not chosen.any():
            continue
        width = int(lengths[members].max())
        matrix = np.full((members.size, width), np.inf)
        for row, k in enumerate(members):
            matrix[row, :lengths[k]] = signals[k]
        row_of = rank[owner[chosen]] - start
        prominent = _prominent(matrix[row_of], at[chosen], height[chosen], limits[owner[chosen]])
        counts += np.bincount(owner[chosen][prominent], minlength=counts.size)
    return counts


def _prominent(values: np.ndarray, at: np.ndarray, height: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """Whether each peak (one row of ``values`` per peak, padded with +inf) is prominent enough."""
    position = np.arange(values.shape[1])
    higher = values > height[:, None]
    left_stop = np.where(higher & (position < at[:, None]), position, -1).max(axis=1)
    right_stop = np.where(higher & (position > at[:, None]), position, values.shape[1]).min(axis=1)
    left = (position > left_stop[:, None]) & (position <= at[:, None])
    right = (position >= at[:, None]) & (position < right_stop[:, None])
    base = np.maximum(np.where(left, values, np.inf).min(axis=1), np.where(right, values, np.inf).min(axis=1))
    return height - base >= limits
