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
