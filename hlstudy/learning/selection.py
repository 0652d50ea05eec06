"""Steps 2 and 3 of the learner: the most typical demonstrations and the training set.

Selection (as published): for each pair of resampled demonstrations, the sum over the 200
samples of the x-y distance + 30 |force difference| + 30 |t_norm difference|; each
demonstration's total distance to all others; the ``N_SELECTED`` (21) with the smallest
totals, in that order (ties keep the (participant, repetition) order), and the mean
duration of those 21.

Training set: strokes of each selected demonstration are where consecutive resampled
samples are more than ``STROKE_GAP_MM`` (3 mm) apart; the demonstrations with the most
common stroke count (the smaller count on a tie, as MATLAB's ``mode``) are kept in
selection order and the first ``N_TRAINING`` (10) are used.
"""

from __future__ import annotations

import numpy as np

from hlstudy.learning.preprocess import ResampledDemonstration

N_SELECTED = 21
N_TRAINING = 10
FORCE_WEIGHT = 30.0
TIME_WEIGHT = 30.0
STROKE_GAP_MM = 3.0


def pairwise_distances(stack: np.ndarray, block: int = 4) -> np.ndarray:
    """(n, n) selection distances of ``stack`` (n, samples, 4: x, y, force, t_norm), ``block``
    demonstrations against the rest at a time and each pair once (the distance is symmetric
    to the bit): the full (n, n, samples) arrays of the direct formula are not built.

    >>> a = np.zeros((2, 3, 4)); a[1, :, 0] = 1.0; a[1, :, 2] = 0.1
    >>> pairwise_distances(a).round(6).tolist()
    [[0.0, 12.0], [12.0, 0.0]]
    """
    n = len(stack)
    # One contiguous (n, samples) array per channel, and the x-y distance as sqrt(dx dx + dy dy):
    # the same bits as a sum over a 2-wide axis, at a third of the cost.
    x, y, force, t = (np.ascontiguousarray(stack[:, :, k]) for k in range(4))
    out = np.zeros((n, n))
    for start in range(0, n, block):
        rows = slice(start, start + block)
        dx = x[rows, None] - x[None, start:]
        dy = y[rows, None] - y[None, start:]
        d_xy = np.sqrt(dx * dx + dy * dy)
        d_f = FORCE_WEIGHT * np.abs(force[rows, None] - force[None, start:])
        d_t = TIME_WEIGHT * np.abs(t[rows, None] - t[None, start:])
        part = np.sum(d_xy + d_f + d_t, axis=-1)
        out[rows, start:] = part
        out[start:, rows] = part.T
    return out


def select_typical(demos: list[ResampledDemonstration], n_selected: int = N_SELECTED
                   ) -> tuple[list[ResampledDemonstration], float]:
    """The ``n_selected`` demonstrations closest to all others, and their mean duration (s)."""
    totals = pairwise_distances(np.stack([d.pos for d in demos])).sum(axis=1)
    order = np.argsort(totals, kind="stable")[:min(n_selected, len(demos))]
    chosen = [demos[i] for i in order]
    return chosen, float(np.mean([d.duration_s for d in chosen]))


def stroke_bounds(pos: np.ndarray, gap_mm: float = STROKE_GAP_MM) -> list[tuple[int, int]]:
    """(first, last) sample index of each stroke of a resampled demonstration (inclusive).

    >>> stroke_bounds(np.array([[0, 0], [1, 0], [9, 0], [10, 0.]]))
    [(0, 1), (2, 3)]
    """
    gaps = np.flatnonzero(np.hypot(*np.diff(pos[:, :2], axis=0).T) > gap_mm)
    starts = np.concatenate([[0], gaps + 1])
    ends = np.concatenate([gaps, [len(pos) - 1]])
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def training_set(selected: list[ResampledDemonstration], n_training: int = N_TRAINING
                 ) -> tuple[list[ResampledDemonstration], int]:
    """The first ``n_training`` selected demonstrations with the modal stroke count, and that count."""
    counts = np.array([len(stroke_bounds(d.pos)) for d in selected])
    values, freq = np.unique(counts, return_counts=True)
    modal = int(values[np.argmax(freq)])  # np.unique sorts, so a tie goes to the smaller count
    kept = [d for d, c in zip(selected, counts, strict=True) if c == modal]
    return kept[:n_training], modal
