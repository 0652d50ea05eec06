"""Step 1 of the learner: each human demonstration as 200 arc-length samples of
``[x_mm, y_mm, force_n, t_norm]``.

As in the authors' published pipeline (``Prepare_4D_mat_file.m``): the demonstration is
split at pen lifts (:func:`hlstudy.kinematics.strokes.human_stroke_index`); repeated
positions are dropped within each stroke; the 200 samples are shared among strokes in
proportion to their arc length (at least 2 each; rounding half away from zero; the
largest stroke absorbs the remainder); each stroke is resampled uniformly in arc length
with a shape-preserving cubic (pchip) for x, y, force and time; time is divided by the
demonstration's last resampled time stamp, so ``t_norm`` runs 0-1 and encodes speed.

The clock, as the authors' code: each record's time stamps minus their minimum
(``clock="authors"``, the default).  ``clock="joined"`` uses
:func:`hlstudy.data.demonstrations.continuous_time` instead (resets joined into one
increasing clock); the two differ only on the three ``P_Lowercase`` recordings whose
clock resets, and only the authors' clock reproduces their selection of 21 on all 52
characters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from hlstudy.data.demonstrations import TRAJECTORY_KEYS, continuous_time
from hlstudy.kinematics.segments import (
    bounds_of,
    groups_end_to_end,
    positions_in_segment,
    run_starts,
    segment_cumsums,
    segment_extremes,
    segment_ids,
    segment_sums,
)
from hlstudy.kinematics.strokes import human_stroke_index

N_SAMPLES = 200


@dataclass(frozen=True)
class ResampledDemonstration:
    """One demonstration: ``pos`` is (200, 4) = x (mm), y (mm), force (N), t_norm (0-1)."""

    participant: int
    repetition: int
    duration_s: float
    pos: np.ndarray


def round_half_away(values: np.ndarray) -> np.ndarray:
    """Round half away from zero, as MATLAB's ``round`` (numpy rounds half to even).

    >>> round_half_away(np.array([0.5, 1.5, 2.5, -0.5])).tolist()
    [1.0, 2.0, 3.0, -1.0]
    """
    return np.sign(values) * np.floor(np.abs(values) + 0.5)


def stroke_sample_counts(lengths_mm: np.ndarray, n_samples: int = N_SAMPLES) -> np.ndarray:
    """Samples per stroke, proportional to arc length, at least 2 each, summing to ``n_samples``.

    >>> stroke_sample_counts(np.array([30.0, 10.0, 0.1])).tolist()
    [148, 50, 2]
    """
    counts = np.maximum(2, round_half_away(lengths_mm / lengths_mm.sum() * n_samples)).astype(int)
    counts[int(np.argmax(counts))] += n_samples - int(counts.sum())
    return counts


def _edge_slope(h0: np.ndarray, h1: np.ndarray, m0: np.ndarray, m1: np.ndarray) -> np.ndarray:
    """PCHIP's one-sided three-point end slope, kept to the data's shape (Moler 2004, pchiptx)."""
    d = ((2 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    mask = np.sign(d) != np.sign(m0)
    mmm = ~mask & (np.sign(m0) != np.sign(m1)) & (np.abs(d) > 3.0 * np.abs(m0))
    d[mask] = 0.0
    d[mmm] = 3.0 * m0[mmm]
    return d


def pchip_resample(x: np.ndarray, y: np.ndarray, new: np.ndarray) -> np.ndarray:
    """The shape-preserving cubic (PCHIP) through ``(x, y[:, j])`` at ``new`` (within
    ``[x[0], x[-1]]``), every column at once: scipy's ``PchipInterpolator(x, y, axis=0)(new)``
    to the last bit, the same operations in the same order, without its per-call checks
    and dispatch (4 ms a call, and the learner makes about 6,000).  Fritsch & Butland (1984)
    slopes inside, Moler's one-sided ones at the ends.

    >>> x = np.array([0.0, 0.3, 0.5, 1.0]); y = np.column_stack([x ** 2, np.sin(3 * x)])
    >>> from scipy import interpolate
    >>> new = np.linspace(0, 1, 7)
    >>> bool((pchip_resample(x, y, new) == interpolate.PchipInterpolator(x, y, axis=0)(new)).all())
    True
    """
    x, new = np.asarray(x, dtype=float), np.asarray(new, dtype=float)
    return pchip_resample_segments(x, np.asarray(y, dtype=float), np.array([0, x.size]), new,
                                   np.array([0, new.size]))


def pchip_resample_segments(x: np.ndarray, y: np.ndarray, bounds: np.ndarray, new: np.ndarray,
                            new_bounds: np.ndarray) -> np.ndarray:
    """:func:`pchip_resample` of every segment at once: the knots ``x[bounds[i]:bounds[i + 1]]``
    (at least 2, increasing) with the rows of ``y`` there, at ``new[new_bounds[i]:new_bounds[i + 1]]``;
    the same bits as one segment at a time.

    >>> x = np.array([0, 1, 0, 0.5, 1]); y = np.array([[0.0], [2], [0], [1], [4]])
    >>> pchip_resample_segments(x, y, np.array([0, 2, 5]), np.array([0.5, 0.25, 0.75]), np.array([0, 1, 3])).ravel()
    array([1.    , 0.3125, 2.1875])
    """
    lengths = np.diff(bounds)
    inner = positions_in_segment(bounds)
    segment = segment_ids(bounds)
    starts = bounds[:-1]
    # Interval k runs from knot left[k] to knot left[k] + 1 (knots of one segment only).
    left = np.flatnonzero(inner < np.repeat(lengths, lengths) - 1)
    interval_bounds = bounds_of(lengths - 1)
    hk = (x[left + 1] - x[left])[:, None]
    mk = (y[left + 1] - y[left]) / hk
    dk = np.zeros_like(y)
    two = lengths == 2
    dk[starts[two]] = mk[interval_bounds[:-1][two]]
    dk[starts[two] + 1] = mk[interval_bounds[:-1][two]]
    middle = np.flatnonzero((inner > 0) & (inner < np.repeat(lengths, lengths) - 1))
    before = interval_bounds[:-1][segment[middle]] + inner[middle] - 1  # the interval left of each knot
    after = before + 1
    smk = np.sign(mk)
    condition = (smk[after] != smk[before]) | (mk[after] == 0) | (mk[before] == 0)
    w1 = 2 * hk[after] + hk[before]
    w2 = hk[after] + 2 * hk[before]
    with np.errstate(divide="ignore", invalid="ignore"):
        whmean = (w1 / mk[before] + w2 / mk[after]) / (w1 + w2)
    slopes = np.zeros_like(whmean)
    slopes[~condition] = 1.0 / whmean[~condition]
    dk[middle] = slopes
    many = np.flatnonzero(lengths > 2)
    first, last = interval_bounds[:-1][many], interval_bounds[1:][many] - 1
    dk[starts[many]] = _edge_slope(hk[first], hk[first + 1], mk[first], mk[first + 1])
    dk[bounds[1:][many] - 1] = _edge_slope(hk[last], hk[last - 1], mk[last], mk[last - 1])
    if not np.isfinite(dk).all():  # knots closer than floats resolve: scipy refuses these too
        raise ValueError("PCHIP slopes are not finite: knots too close together")
    # the cubic Hermite coefficients (scipy's CubicHermiteSpline), then its power-basis evaluation
    slope = mk
    t = (dk[left] + dk[left + 1] - 2 * slope) / hk
    c0, c1, c2, c3 = t / hk, (slope - dk[left]) / hk - t, dk[left], y[left]
    interval = np.empty(new.size, dtype=np.intp)
    for i, (a, b, c, d) in enumerate(zip(starts.tolist(), bounds[1:].tolist(), new_bounds[:-1].tolist(),
                                         new_bounds[1:].tolist(), strict=True)):
        local = np.clip(np.searchsorted(x[a:b], new[c:d], side="right") - 1, 0, b - a - 2)
        interval[c:d] = local + interval_bounds[i]
    s = (new - x[left[interval]])[:, None]
    s2 = s * s
    return ((c3[interval] + c2[interval] * s) + c1[interval] * s2) + c0[interval] * (s2 * s)


def resample_demonstrations(t: np.ndarray, x: np.ndarray, y: np.ndarray, force: np.ndarray, bounds: np.ndarray,
                            n_samples: int = N_SAMPLES) -> np.ndarray:
    """:func:`resample_demonstration` of every demonstration laid end to end (``bounds``),
    all at once: shape (demonstrations, n_samples, 4), the same bits as one at a time.

    >>> t = np.linspace(0, 1, 11); pos = resample_demonstrations(np.r_[t, t], np.r_[10 * t, 5 * t], 0 * np.r_[t, t],
    ...                                                          1 + 0 * np.r_[t, t], np.array([0, 11, 22]), 3)
    >>> pos[:, :, 0].tolist()
    [[0.0, 5.0, 10.0], [0.0, 2.5, 5.0]]
    """
    eps = np.finfo(float).eps
    stroke = human_stroke_index(x, y, force, bounds=bounds)
    raw = np.column_stack([x, y, force, t]).astype(float)
    owner = segment_ids(bounds)
    begins = run_starts(stroke, owner)
    # Repeated positions dropped within each stroke (a stroke of one position keeps it twice).
    moved = begins.copy()
    moved[1:] |= np.sum(np.diff(raw[:, :2], axis=0) ** 2, axis=1) > 1e-12
    stroke_of = np.cumsum(begins) - 1
    kept = np.flatnonzero(moved)
    kept_count = np.bincount(stroke_of[kept], minlength=int(begins.sum()))
    points = raw[np.repeat(kept, np.where(kept_count[stroke_of[kept]] == 1, 2, 1))]
    point_bounds = bounds_of(np.maximum(kept_count, 2))
    within = np.ones(points.shape[0], dtype=bool)
    within[point_bounds[:-1]] = False
    steps = np.hypot(*np.diff(points[:, :2], axis=0).T)[within[1:]]
    step_bounds = bounds_of(np.diff(point_bounds) - 1)
    lengths = np.maximum(segment_sums(steps, step_bounds), eps)
    stroke_owner = owner[np.flatnonzero(begins)]
    demo_strokes = bounds_of(np.bincount(stroke_owner, minlength=len(bounds) - 1))
    counts = np.concatenate([stroke_sample_counts(lengths[a:b], n_samples)
                             for a, b in zip(demo_strokes[:-1], demo_strokes[1:], strict=True)])
    # Arc length from 0 to 1 along each stroke; repeated arc values (zero steps) dropped.
    arc = np.zeros(points.shape[0])
    arc[within] = segment_cumsums(steps, step_bounds)
    arc /= np.repeat(np.maximum(arc[point_bounds[1:] - 1], eps), np.diff(point_bounds))
    distinct = ~within
    distinct[1:] |= arc[1:] != arc[:-1]
    arc_count = np.bincount(segment_ids(point_bounds)[distinct], minlength=point_bounds.size - 1)
    knots, values = arc[distinct], points[distinct]
    single = np.flatnonzero(arc_count < 2)
    if single.size:  # one distinct arc value: the stroke's point twice, at 0 and 1
        at = bounds_of(arc_count)[single]
        knots = np.insert(knots, at + 1, 1.0)
        knots[at + np.arange(single.size)] = 0.0
        values = np.insert(values, at + 1, values[at], axis=0)
        arc_count = np.maximum(arc_count, 2)
    new = np.concatenate([np.linspace(0.0, 1.0, c) for c in counts.tolist()])
    pos = pchip_resample_segments(knots, values, bounds_of(arc_count), new, bounds_of(counts))
    pos = pos.reshape(len(bounds) - 1, n_samples, 4)
    pos[:, :, 3] = pos[:, :, 3] / np.maximum(pos[:, -1, 3], eps)[:, None]
    return pos


def resample_demonstration(t: np.ndarray, x: np.ndarray, y: np.ndarray, force: np.ndarray,
                           n_samples: int = N_SAMPLES) -> np.ndarray:
    """The (n_samples, 4) arc-length resampling of one demonstration (module docstring).

    >>> t = np.linspace(0, 1, 11); pos = resample_demonstration(t, 10 * t, 0 * t, 1 + 0 * t, 5)
    >>> pos[:, 0].round(3).tolist(), pos[:, 3].round(3).tolist()
    ([0.0, 2.5, 5.0, 7.5, 10.0], [0.0, 0.25, 0.5, 0.75, 1.0])
    """
    t = np.asarray(t, dtype=float)
    return resample_demonstrations(t, x, y, force, np.array([0, t.size]), n_samples)[0]


CLOCKS = ("authors", "joined")


def resample_character(demonstrations: pd.DataFrame, clock: str = "authors") -> list[ResampledDemonstration]:
    """Every demonstration of one character, resampled, in (participant, repetition) order.

    ``clock``: ``"authors"`` (time minus the record's minimum, as published) or
    ``"joined"`` (clock resets joined; see the module docstring).

    >>> import hlstudy as hl
    >>> demos = resample_character(hl.load_demonstrations(characters=["E_Uppercase"]))
    >>> len(demos), demos[0].pos.shape
    (65, (200, 4))
    """
    if clock not in CLOCKS:
        raise ValueError(f"clock must be one of {CLOCKS}, not {clock!r}")
    times = (continuous_time(demonstrations) if clock == "joined" else demonstrations["t_s"]).to_numpy(float)
    columns = {c: demonstrations[c].to_numpy(float) for c in ("x_mm", "y_mm", "force_n")}
    keys, rows, bounds = groups_end_to_end(demonstrations, TRAJECTORY_KEYS)
    if not keys:
        return []
    t = times[rows] - np.repeat(segment_extremes(times[rows], bounds, largest=False), np.diff(bounds))
    pos = resample_demonstrations(t, columns["x_mm"][rows], columns["y_mm"][rows], columns["force_n"][rows], bounds)
    duration = segment_extremes(t, bounds) - segment_extremes(t, bounds, largest=False)
    return [ResampledDemonstration(int(key[1]), int(key[2]), float(d), p)
            for key, d, p in zip(keys, duration, pos, strict=True)]
