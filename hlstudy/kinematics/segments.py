"""Many short signals laid end to end: one flat array and the bounds of each segment.

The feature table computes the same few numbers for thousands of strokes (3,142 human
demonstrations have 4,685 strokes of 5-300 samples).  One numpy call per stroke and number
made a Python loop of ~40 calls per stroke; here each computation runs once over all
strokes.  ``bounds`` has one more entry than there are segments: segment ``i`` is
``values[bounds[i]:bounds[i + 1]]``.

Sums are where a batched computation usually gives other last digits than a loop:
``np.add.reduceat`` adds in another order than ``np.sum``'s pairwise summation.  Segments of
equal length, stacked as the rows of a matrix, are summed row by row in exactly
``np.sum``'s order, so :func:`segment_sums` (and every row-wise computation on
:func:`equal_length_groups`) gives the bits a loop over the segments gives.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pandas as pd


def bounds_of(lengths: np.ndarray) -> np.ndarray:
    """Segment bounds (``lengths.size + 1`` offsets) of segments of these lengths.

    >>> bounds_of(np.array([2, 0, 3])).tolist()
    [0, 2, 2, 5]
    """
    bounds = np.zeros(len(lengths) + 1, dtype=np.intp)
    np.cumsum(lengths, out=bounds[1:])
    return bounds


def segment_ids(bounds: np.ndarray) -> np.ndarray:
    """The segment number of every position of the flat array.

    >>> segment_ids(np.array([0, 2, 2, 5])).tolist()
    [0, 0, 2, 2, 2]
    """
    return np.repeat(np.arange(len(bounds) - 1), np.diff(bounds))


def positions_in_segment(bounds: np.ndarray) -> np.ndarray:
    """Each position's place within its segment (0 at a segment's first sample).

    >>> positions_in_segment(np.array([0, 2, 2, 5])).tolist()
    [0, 1, 0, 1, 2]
    """
    lengths = np.diff(bounds)
    return np.arange(int(bounds[-1])) - np.repeat(bounds[:-1], lengths)


def positions_of(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """The flat positions of the segments ``[starts[i], starts[i] + lengths[i])``, one after another.

    >>> positions_of(np.array([5, 0]), np.array([2, 3])).tolist()
    [5, 6, 0, 1, 2]
    """
    lengths = np.asarray(lengths)
    return np.repeat(np.asarray(starts), lengths) + positions_in_segment(bounds_of(lengths))


def run_starts(*labels: np.ndarray) -> np.ndarray:
    """True where a run begins: at the first position and wherever any of the labels changes.

    >>> run_starts(np.array([0, 0, 1, 1]), np.array([7, 8, 8, 8])).tolist()
    [True, True, True, False]
    """
    begins = np.zeros(len(labels[0]), dtype=bool)
    for label in labels:
        begins[1:] |= label[1:] != label[:-1]
    begins[:1] = True
    return begins


def groups_end_to_end(frame: pd.DataFrame, keys: list[str]) -> tuple[list[tuple], np.ndarray, np.ndarray]:
    """(the key of each group, its rows laid end to end, their bounds) of ``frame`` grouped by
    ``keys``, in sorted key order, each group's rows in frame order.

    >>> k, rows, bounds = groups_end_to_end(pd.DataFrame({"a": ["y", "x", "y"]}), ["a"])
    >>> k, rows.tolist(), bounds.tolist()
    ([('x',), ('y',)], [1, 0, 2], [0, 1, 3])
    """
    groups = frame.groupby(keys, observed=True, sort=True).indices
    names = [key if isinstance(key, tuple) else (key,) for key in groups]
    rows = np.concatenate(list(groups.values())) if groups else np.zeros(0, dtype=np.intp)
    return names, rows, bounds_of(np.array([len(r) for r in groups.values()], dtype=np.intp))


def equal_length_groups(lengths: np.ndarray) -> Iterator[tuple[np.ndarray, int]]:
    """(segment numbers, their common length) for every length that occurs, shortest first.

    >>> [(m.tolist(), n) for m, n in equal_length_groups(np.array([3, 1, 3]))]
    [([1], 1), ([0, 2], 3)]
    """
    lengths = np.asarray(lengths)
    order = np.argsort(lengths, kind="stable")
    cuts = np.flatnonzero(np.diff(lengths[order])) + 1
    for members in np.split(order, cuts):
        if members.size:
            yield members, int(lengths[members[0]])


def gather_rows(values: np.ndarray, starts: np.ndarray, n: int) -> np.ndarray:
    """The ``n`` values from each start as the rows of a matrix, shape ``(starts.size, n)``.

    >>> gather_rows(np.arange(6.0), np.array([0, 3]), 2).tolist()
    [[0.0, 1.0], [3.0, 4.0]]
    """
    return values[np.asarray(starts)[:, None] + np.arange(n)]


def segment_sums(values: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """``values[a:b].sum()`` of every segment, to the bit (0 for an empty segment).

    >>> segment_sums(np.array([1.0, 2.0, 4.0]), np.array([0, 2, 2, 3])).tolist()
    [3.0, 0.0, 4.0]
    """
    values = np.asarray(values, dtype=float)
    starts = np.asarray(bounds[:-1])
    out = np.zeros(starts.size)
    for members, n in equal_length_groups(np.diff(bounds)):
        if n:
            out[members] = gather_rows(values, starts[members], n).sum(axis=1)
    return out


def segment_cumsums(values: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """``np.cumsum(values[a:b])`` of every segment, laid end to end, to the bit.

    >>> segment_cumsums(np.array([1.0, 2.0, 4.0]), np.array([0, 2, 3])).tolist()
    [1.0, 3.0, 4.0]
    """
    values = np.asarray(values, dtype=float)
    out = np.empty(values.size)
    starts = np.asarray(bounds[:-1])
    for members, n in equal_length_groups(np.diff(bounds)):
        if n:
            where = starts[members][:, None] + np.arange(n)
            out[where] = np.cumsum(values[where], axis=1)
    return out


def segment_extremes(values: np.ndarray, bounds: np.ndarray, largest: bool = True) -> np.ndarray:
    """The largest (or smallest) value of every segment; NaN for an empty segment.

    >>> segment_extremes(np.array([1.0, 5.0, 4.0]), np.array([0, 2, 2, 3])).tolist()
    [5.0, nan, 4.0]
    """
    values = np.asarray(values, dtype=float)
    lengths = np.diff(bounds)
    out = np.full(lengths.size, np.nan)
    filled = lengths > 0
    if filled.any():
        ufunc = np.maximum if largest else np.minimum
        out[filled] = ufunc.reduceat(values, np.asarray(bounds[:-1])[filled])
    return out


def select_segments(bounds: np.ndarray, keep: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(positions, new bounds) of the kept positions of every segment, segments kept in
    order (a segment with nothing kept becomes empty).

    >>> pos, b = select_segments(np.array([0, 2, 5]), np.array([True, False, True, True, False]))
    >>> pos.tolist(), b.tolist()
    ([0, 2, 3], [0, 1, 3])
    """
    keep = np.asarray(keep, dtype=bool)
    positions = np.flatnonzero(keep)
    counts = np.bincount(np.searchsorted(bounds, positions, side="right") - 1, minlength=len(bounds) - 1)
    return positions, bounds_of(counts)
