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


def _run_maxima(flat: np.ndarray) -> np.ndarray:
    """Middles of the finite runs of equal values whose neighbouring runs are both lower."""
    starts = np.concatenate([[0], np.flatnonzero(flat[1:] != flat[:-1]) + 1])
    ends = np.concatenate([starts[1:] - 1, [flat.size - 1]])
    values = flat[starts]
    inner = slice(1, values.size - 1)
    peak = (values[:-2] < values[inner]) & (values[2:] < values[inner]) & np.isfinite(values[inner])
    return ((starts[inner] + ends[inner])[peak] // 2).astype(np.intp)


def _between_sentinels(signals: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The signals end to end, each between +inf sentinels (which end a flat top or a search
    for higher ground as a signal's ends do), and where each signal starts in it."""
    sentinel = np.array([np.inf])
    flat = np.concatenate([part for v in signals for part in (sentinel, np.asarray(v, dtype=float))] + [sentinel])
    lengths = np.array([len(v) for v in signals], dtype=np.intp)
    return flat, np.concatenate([[0], np.cumsum(lengths + 1)[:-1]]) + 1


def _prominences(values: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Prominence of the peak at ``at[i]`` of row ``i`` of ``values`` (a signal per peak,
    padded with +inf): its height above the higher of the lowest points on either side,
    up to the nearest strictly higher sample (or the signal's end)."""
    position = np.arange(values.shape[1])
    height = values[np.arange(len(at)), at]
    higher = values > height[:, None]
    left_stop = np.where(higher & (position < at[:, None]), position, -1).max(axis=1)
    right_stop = np.where(higher & (position > at[:, None]), position, values.shape[1]).min(axis=1)
    left = (position > left_stop[:, None]) & (position <= at[:, None])
    right = (position >= at[:, None]) & (position < right_stop[:, None])
    return height - np.maximum(np.where(left, values, np.inf).min(axis=1), np.where(right, values, np.inf).min(axis=1))


def local_maxima(x: np.ndarray) -> np.ndarray:
    """Indices of the local maxima of ``x`` (flat tops at their middle, rounded down).

    >>> local_maxima(np.array([0, 2, 1, 3, 3, 3, 0, 4.])).tolist()
    [1, 4]
    """
    flat, _ = _between_sentinels([x])
    return _run_maxima(flat) - 1


def peak_prominences(x: np.ndarray, peaks: np.ndarray) -> np.ndarray:
    """Prominence of each peak of ``x`` (same units as ``x``).

    >>> peak_prominences(np.array([0, 2, 1, 3, 0.]), np.array([1, 3])).tolist()
    [1.0, 3.0]
    """
    x = np.asarray(x, dtype=float)
    peaks = np.asarray(peaks, dtype=np.intp)
    return _prominences(np.broadcast_to(x, (peaks.size, x.size)), peaks) if peaks.size else np.zeros(0)


def count_prominent_peaks(x: np.ndarray, min_prominence: float) -> int:
    """Number of local maxima of ``x`` whose prominence is at least ``min_prominence``:
    ``len(scipy.signal.find_peaks(x, prominence=min_prominence)[0])``.

    >>> count_prominent_peaks(np.array([0, 5, 4.5, 6, 1, 3, 0]), 1.0)
    2
    """
    return int(count_prominent_peaks_many([np.asarray(x, dtype=float)], np.array([min_prominence]))[0])


def count_prominent_peaks_many(signals: list[np.ndarray], min_prominence: np.ndarray, group: int = 64) -> np.ndarray:
    """:func:`count_prominent_peaks` of each signal with its own ``min_prominence``, all at
    once: the maxima from one pass over the signals laid end to end, the prominences with
    signals of similar length side by side in a matrix (padded with +inf).  Thousands of
    strokes then cost a few dozen array operations instead of a few dozen each (4,685
    strokes: 0.45 s instead of 1.2 s); the same counts (a test checks it against scipy).

    >>> count_prominent_peaks_many([np.array([0, 5, 4.5, 6, 1, 3, 0]), np.array([0, 1, 0.])], np.array([1.0, 0.5]))
    array([2, 1])
    """
    limits = np.asarray(min_prominence, dtype=float)
    counts = np.zeros(len(signals), dtype=np.int64)
    if not signals:
        return counts
    lengths = np.array([len(v) for v in signals], dtype=np.intp)
    flat, first = _between_sentinels(signals)
    at = _run_maxima(flat)
    owner = np.searchsorted(first, at, side="right") - 1
    # A peak less than min_prominence above its signal's minimum cannot be prominent enough.
    lowest = np.array([np.min(v) if len(v) else np.inf for v in signals])
    tall = flat[at] - lowest[owner] >= limits[owner]
    owner, at = owner[tall], at[tall] - first[owner[tall]]
    order = np.argsort(lengths, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    for start in range(0, order.size, group):
        members = order[start:start + group]
        chosen = (rank[owner] >= start) & (rank[owner] < start + members.size)
        if not chosen.any():
            continue
        matrix = np.full((members.size, int(lengths[members].max())), np.inf)
        for row, k in enumerate(members):
            matrix[row, :lengths[k]] = signals[k]
        prominent = _prominences(matrix[rank[owner[chosen]] - start], at[chosen]) >= limits[owner[chosen]]
        counts += np.bincount(owner[chosen][prominent], minlength=counts.size)
    return counts
