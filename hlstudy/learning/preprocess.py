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
    hk = (x[1:] - x[:-1])[:, None]
    mk = (y[1:] - y[:-1]) / hk
    if len(x) == 2:
        dk = np.zeros_like(y)
        dk[0] = mk
        dk[1] = mk
    else:
        smk = np.sign(mk)
        condition = (smk[1:] != smk[:-1]) | (mk[1:] == 0) | (mk[:-1] == 0)
        w1 = 2 * hk[1:] + hk[:-1]
        w2 = hk[1:] + 2 * hk[:-1]
        with np.errstate(divide="ignore", invalid="ignore"):
            whmean = (w1 / mk[:-1] + w2 / mk[1:]) / (w1 + w2)
        dk = np.zeros_like(y)
        dk[1:-1][~condition] = 1.0 / whmean[~condition]
        dk[0] = _edge_slope(hk[0], hk[1], mk[0], mk[1])
        dk[-1] = _edge_slope(hk[-1], hk[-2], mk[-1], mk[-2])
    if not np.isfinite(dk).all():  # knots closer than floats resolve: scipy refuses these too
        raise ValueError("PCHIP slopes are not finite: knots too close together")
    # the cubic Hermite coefficients (scipy's CubicHermiteSpline), then its power-basis evaluation
    dxr = np.diff(x)[:, None]
    slope = np.diff(y, axis=0) / dxr
    t = (dk[:-1] + dk[1:] - 2 * slope) / dxr
    c0, c1, c2, c3 = t / dxr, (slope - dk[:-1]) / dxr - t, dk[:-1], y[:-1]
    interval = np.clip(np.searchsorted(x, new, side="right") - 1, 0, len(x) - 2)
    s = (new - x[interval])[:, None]
    s2 = s * s
    return ((c3[interval] + c2[interval] * s) + c1[interval] * s2) + c0[interval] * (s2 * s)


def _without_repeats(points: np.ndarray) -> np.ndarray:
    moved = np.concatenate([[True], np.sum(np.diff(points[:, :2], axis=0) ** 2, axis=1) > 1e-12])
    points = points[moved]
    return points if len(points) >= 2 else np.vstack([points, points])


def resample_demonstration(t: np.ndarray, x: np.ndarray, y: np.ndarray, force: np.ndarray,
                           n_samples: int = N_SAMPLES) -> np.ndarray:
    """The (n_samples, 4) arc-length resampling of one demonstration (module docstring).

    >>> t = np.linspace(0, 1, 11); pos = resample_demonstration(t, 10 * t, 0 * t, 1 + 0 * t, 5)
    >>> pos[:, 0].round(3).tolist(), pos[:, 3].round(3).tolist()
    ([0.0, 2.5, 5.0, 7.5, 10.0], [0.0, 0.25, 0.5, 0.75, 1.0])
    """
    stroke = human_stroke_index(x, y, force)
    raw = np.column_stack([x, y, force, t]).astype(float)
    strokes = [_without_repeats(raw[stroke == s]) for s in range(int(stroke.max()) + 1)]
    lengths = np.array([max(np.hypot(*np.diff(p[:, :2], axis=0).T).sum(), np.finfo(float).eps) for p in strokes])
    counts = stroke_sample_counts(lengths, n_samples)
    parts = []
    for points, count in zip(strokes, counts, strict=True):
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points[:, :2], axis=0).T))])
        arc = arc / max(arc[-1], np.finfo(float).eps)
        arc, first = np.unique(arc, return_index=True)  # strictly increasing for the interpolant
        points = points[first]
        if len(arc) < 2:
            arc, points = np.array([0.0, 1.0]), np.vstack([points, points])
        parts.append(pchip_resample(arc, points, np.linspace(0.0, 1.0, count)))
    pos = np.vstack(parts)
    pos[:, 3] = pos[:, 3] / max(pos[-1, 3], np.finfo(float).eps)
    return pos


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
    out = []
    for key, rows in demonstrations.groupby(TRAJECTORY_KEYS, observed=True, sort=True).indices.items():
        t = times[rows] - times[rows].min()
        pos = resample_demonstration(t, columns["x_mm"][rows], columns["y_mm"][rows], columns["force_n"][rows])
        out.append(ResampledDemonstration(int(key[1]), int(key[2]), float(t.max() - t.min()), pos))
    return out
