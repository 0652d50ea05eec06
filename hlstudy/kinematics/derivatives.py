"""Uniform resampling and Savitzky-Golay derivatives of one pen-down stroke.

Human recordings are 40 Hz with jittered time stamps (18.8-34.1 ms, 1st-99th percentile)
and positions that step in 0.077 mm screen pixels; the generated files are 100 Hz.  Every
stroke is therefore put on one uniform 100 Hz clock (linear interpolation; repeated time
stamps averaged) before differentiation, so that human and generated trajectories pass
through the same filter.

Derivatives come from a Savitzky-Golay filter (cubic, ``DEFAULT_WINDOW_S`` = 0.21 s =
21 samples at 100 Hz; polynomial fit at the edges).  Shorter windows let the pixel steps
through as jerk: the mean human LDLJ is -14.70 at 0.07 s, -12.96 at 0.13 s, -11.82 at
0.21 s and -11.19 at 0.31 s.  Around 0.21 s the per-character ranking is stable: against
0.21 s, Spearman 0.999 / 0.996 (human) and 0.987 / 0.973 (generated) at 0.17 / 0.25 s,
falling to 0.78 for the generated set at 0.07 s (``tests/test_features.py`` checks 0.17
and 0.25 s).  A stroke shorter than the window is filtered with the longest odd window it
allows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.linalg import lstsq

from hlstudy.kinematics.segments import bounds_of, positions_in_segment, segment_ids

RESAMPLE_HZ = 100.0
DEFAULT_WINDOW_S = 0.21
POLYORDER = 3


@dataclass(frozen=True)
class StrokeKinematics:
    """One stroke on a uniform clock: positions (mm), velocity (mm/s), acceleration (mm/s^2),
    force (N), sampled at ``fs`` Hz from ``t[0]``."""

    fs: float
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    ax: np.ndarray
    ay: np.ndarray
    force: np.ndarray

    @property
    def speed(self) -> np.ndarray:
        """Tangential speed (mm/s)."""
        return np.hypot(self.vx, self.vy)


def to_uniform_clock(t: np.ndarray, values: list[np.ndarray], fs: float = RESAMPLE_HZ) -> tuple[np.ndarray, list]:
    """Linear interpolation of ``values`` onto ``t[0] + k / fs`` up to ``t[-1]``.

    Samples sharing a time stamp are averaged first (np.interp needs increasing times).

    >>> t, (v,) = to_uniform_clock(np.array([0, .02, .02, .05]), [np.array([0, 2, 4, 5.])], 100)
    >>> t.round(2).tolist(), v.round(3).tolist()
    ([0.0, 0.01, 0.02, 0.03, 0.04, 0.05], [0.0, 1.5, 3.0, 3.667, 4.333, 5.0])
    """
    t = np.asarray(t, dtype=float)
    if t.size > 1 and np.any(np.diff(t) <= 0):
        order = np.argsort(t, kind="stable")
        t = t[order]
        unique, inverse = np.unique(t, return_inverse=True)
        counts = np.bincount(inverse)
        values = [np.bincount(inverse, weights=np.asarray(v, float)[order]) / counts for v in values]
        t = unique
    n = int(np.floor((t[-1] - t[0]) * fs + 1e-9)) + 1 if t.size else 0
    grid = t[0] + np.arange(n) / fs if n else np.zeros(0)
    return grid, [np.interp(grid, t, np.asarray(v, float)) for v in values]


def to_uniform_clock_segments(t: np.ndarray, values: list[np.ndarray], bounds: np.ndarray,
                              fs: float = RESAMPLE_HZ) -> tuple[list[np.ndarray], np.ndarray]:
    """:func:`to_uniform_clock` of every segment ``[bounds[i], bounds[i + 1])`` (none empty,
    none whose clock goes back), all at once: (the values on each segment's grid, the grids'
    bounds); the same bits as np.interp of each segment, by its own operations.

    >>> (v,), grid = to_uniform_clock_segments(np.array([0, .02, .02, .05, 1, 1.02]),
    ...                                        [np.array([0, 2, 4, 5., 0, 1])], np.array([0, 4, 6]), 100)
    >>> v.round(3).tolist(), grid.tolist()
    ([0.0, 1.5, 3.0, 3.667, 4.333, 5.0, 0.0, 0.5, 1.0], [0, 6, 9])
    """
    # Samples sharing a time stamp are averaged (np.interp needs increasing times).
    distinct = np.ones(t.size, dtype=bool)
    distinct[1:] = t[1:] != t[:-1]
    distinct[bounds[:-1]] = True
    group = np.cumsum(distinct) - 1
    counts = np.bincount(group)
    times = t[distinct]
    averaged = [np.bincount(group, weights=v) / counts for v in values]
    segment = segment_ids(bounds)[distinct]
    sample_bounds = bounds_of(np.bincount(segment, minlength=len(bounds) - 1))
    first = times[sample_bounds[:-1]]
    lengths = np.floor((times[sample_bounds[1:] - 1] - first) * fs + 1e-9).astype(np.intp) + 1
    grid_bounds = bounds_of(lengths)
    grid_segment = segment_ids(grid_bounds)
    grid = first[grid_segment] + positions_in_segment(grid_bounds) / fs
    # The last sample at or before each grid time, within its segment: a first guess from one
    # search over all segments (times shifted apart, which may round), then put right by
    # comparing the times themselves, as np.interp's own search does.
    offset = np.arange(len(bounds) - 1) * (2.0 * (float(np.abs(t).max()) + 1.0) if t.size else 0.0)
    guess = np.searchsorted((times - first[segment]) + offset[segment], (grid - first[grid_segment])
                            + offset[grid_segment], side="right") - 1
    low, high = sample_bounds[:-1][grid_segment], sample_bounds[1:][grid_segment] - 1
    below = np.clip(guess, low, high)
    todo = np.arange(grid.size)
    while todo.size:
        at = below[todo]
        up = (at < high[todo]) & (times[np.minimum(at + 1, times.size - 1)] <= grid[todo])
        down = (at > low[todo]) & (times[at] > grid[todo])
        moved = up | down
        below[todo[moved]] = at[moved] + up[moved] - down[moved]
        todo = todo[moved]
    # np.interp: a segment's last sample (or beyond) takes its value, a sample's own time its
    # value, anything between two samples slope * (time - left time) + left value.
    j = np.minimum(below, max(times.size - 2, 0))
    left_time, right_time = times[j], times[np.minimum(j + 1, times.size - 1)]
    at_end, exact = below >= high, left_time == grid
    on_grid = []
    for v in averaged:
        left, right = v[j], v[np.minimum(j + 1, times.size - 1)]
        with np.errstate(divide="ignore", invalid="ignore"):  # the unused slopes across two segments
            between = (right - left) / (right_time - left_time) * (grid - left_time) + left
        on_grid.append(np.where(at_end, v[high], np.where(exact, left, between)))
    return on_grid, grid_bounds


@lru_cache(maxsize=64)
def _window(n: int, window: int, polyorder: int) -> int:
    window = min(window, n if n % 2 else n - 1)
    return window if window > polyorder else 0


def stroke_kinematics(t: np.ndarray, x: np.ndarray, y: np.ndarray, force: np.ndarray,
                      fs: float = RESAMPLE_HZ, window_s: float = DEFAULT_WINDOW_S,
                      polyorder: int = POLYORDER, uniform: bool = False) -> StrokeKinematics | None:
    """Filtered positions and derivatives of one stroke, or None if it is too short to filter.

    ``uniform=True`` says the samples already lie on a ``1/fs`` grid (generated files).
    Samples sharing a time stamp are averaged; a clock that goes back (a reset: join it
    first with :func:`hlstudy.data.demonstrations.continuous_time`) or a NaN is a
    ``ValueError`` naming the input.

    >>> t = np.arange(0, 1, 0.01); k = stroke_kinematics(t, 30 * t, 0 * t, 1 + 0 * t, uniform=True)
    >>> round(float(k.speed.mean()), 6)
    30.0
    """
    t, x, y, force = (np.asarray(v, dtype=float) for v in (t, x, y, force))
    if not (np.isfinite(t).all() and np.isfinite(x).all() and np.isfinite(y).all() and np.isfinite(force).all()):
        for name, values in (("t", t), ("x", x), ("y", y), ("force", force)):
            if not np.isfinite(values).all():
                i = int(np.flatnonzero(~np.isfinite(values))[0])
                raise ValueError(f"{name} is NaN or infinite at sample {i}")
    if t.size > 1 and (t[1:] < t[:-1]).any():
        back = int(np.flatnonzero(t[1:] < t[:-1])[0])
        raise ValueError(f"the clock goes back at sample {back + 1} (a reset): join it first "
                         "(hlstudy.data.demonstrations.continuous_time)")
    if not uniform:
        t, (x, y, force) = to_uniform_clock(t, [x, y, force], fs)
    window = _window(t.size, int(round(window_s * fs)) | 1, polyorder)
    if window == 0:
        return None
    (x_s, vx, ax), (y_s, vy, ay) = savgol_derivatives(np.vstack([x, y]), window, polyorder, fs)
    return StrokeKinematics(fs, t, x_s, y_s, vx, vy, ax, ay, force)


def savgol_weights(window: int, polyorder: int, deriv: int, delta: float, pos: int) -> np.ndarray:
    """Weights that give the ``deriv``-th derivative at sample ``pos`` of a ``window``-sample
    stretch: of the least-squares polynomial of degree ``polyorder`` through it, ``delta``
    seconds between samples (``scipy.signal.savgol_coeffs(..., use="dot")``, to the bit: a
    test checks it; ``scipy.signal`` itself imports ``scipy.stats``, 1-2 s).

    >>> savgol_weights(5, 2, 0, 1.0, 2).round(6).tolist()
    [-0.085714, 0.342857, 0.485714, 0.342857, -0.085714]
    """
    positions = np.arange(-pos, window - pos, dtype=float)
    vandermonde = positions ** np.arange(polyorder + 1, dtype=float).reshape(-1, 1)
    target = np.zeros(polyorder + 1)
    target[deriv] = math.factorial(deriv) / delta ** deriv
    # The rcond of numpy / scipy's polynomial fits: machine epsilon times the larger dimension.
    return lstsq(vandermonde, target, cond=np.finfo(float).eps * max(vandermonde.shape))[0]


@lru_cache(maxsize=64)
def _savgol_operator(window: int, polyorder: int, fs: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Weights of derivative orders 0-2: centre (3, W), head and tail (3, W//2, W).

    The head and tail rows evaluate the window's least-squares polynomial at the first and
    last half-window positions, which is what ``savgol_filter(mode="interp")`` does.
    """
    half = window // 2
    delta = 1.0 / fs
    centre = np.stack([savgol_weights(window, polyorder, d, delta, half) for d in range(3)])
    head = np.stack([[savgol_weights(window, polyorder, d, delta, i) for i in range(half)] for d in range(3)])
    tail = np.stack([[savgol_weights(window, polyorder, d, delta, half + 1 + i) for i in range(half)]
                     for d in range(3)])
    return centre, head, tail


def savgol_derivatives(signals: np.ndarray, window: int, polyorder: int = POLYORDER,
                       fs: float = RESAMPLE_HZ) -> np.ndarray:
    """Savitzky-Golay smoothing, first and second derivative of each row of ``signals``.

    Returns shape ``(rows, 3, n)``; identical to ``scipy.signal.savgol_filter(...,
    mode="interp")`` for each derivative (a test checks it), but the weights are computed
    once per window, which makes thousands of short strokes 20 times faster.

    >>> v = np.vstack([np.arange(30.0) ** 2])
    >>> savgol_derivatives(v, 7, 3, 1.0)[0, :, 10].round(6).tolist()
    [100.0, 20.0, 2.0]
    """
    signals = np.atleast_2d(np.asarray(signals, dtype=float))
    return savgol_segments(signals, np.array([0, signals.shape[1]]), window, polyorder, fs)


def savgol_segments(signals: np.ndarray, bounds: np.ndarray, window: int, polyorder: int = POLYORDER,
                    fs: float = RESAMPLE_HZ) -> np.ndarray:
    """:func:`savgol_derivatives` of every segment ``signals[:, bounds[i]:bounds[i + 1]]``
    (segments laid end to end, each at least ``window`` long), all at once: shape
    ``(rows, 3, bounds[-1])``, the same bits as one segment at a time.

    >>> v = np.arange(30.0) ** 2
    >>> out = savgol_segments(np.vstack([np.r_[v, v]]), np.array([0, 30, 60]), 7, 3, 1.0)
    >>> out[0, :, 40].round(6).tolist()
    [100.0, 20.0, 2.0]
    """
    signals = np.ascontiguousarray(np.atleast_2d(np.asarray(signals, dtype=float)))
    lengths = np.diff(bounds)
    n = signals.shape[1]
    if window % 2 == 0 or window <= polyorder or (lengths < window).any():
        shortest = int(lengths.min()) if lengths.size else 0
        raise ValueError(f"window {window} must be odd, > polyorder {polyorder} and <= the signal length {shortest}")
    centre, head, tail = _savgol_operator(window, polyorder, float(fs))
    half = window // 2
    out = np.empty((signals.shape[0], 3, n))
    if n == 0:
        return out
    # (rows, n - W + 1, W): the view sliding_window_view gives, without its per-call checks;
    # windows that straddle two segments are computed and never used.
    windows = np.ndarray((signals.shape[0], n - window + 1, window), float, signals, 0,
                         (signals.strides[0], signals.itemsize, signals.itemsize))
    inner = positions_in_segment(bounds)
    middle = np.flatnonzero((inner >= half) & (inner < np.repeat(lengths, lengths) - half))
    out[:, :, middle] = np.einsum("rkw,dw->rdk", windows, centre)[:, :, middle - half]
    starts, ends = np.asarray(bounds[:-1]), np.asarray(bounds[1:])
    steps = np.arange(window)
    # The first and last half-windows: the least-squares polynomial of the first / last window.
    for weights, first, at in ((head, starts, starts), (tail, ends - window, ends - half)):
        # Laid out (segment, row, window): einsum then adds in the order it does for one segment.
        stretch = np.ascontiguousarray(signals[:, first[:, None] + steps].transpose(1, 0, 2))
        edge = np.einsum("dhw,srw->rdsh", weights, stretch)
        out[:, :, (at[:, None] + steps[:half]).ravel()] = edge.reshape(signals.shape[0], 3, -1)
    return out
