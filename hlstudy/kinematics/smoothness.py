"""Smoothness of a speed profile: SPARC and the log dimensionless jerk (LDLJ).

Both follow Balasubramanian, Melendez-Calderon, Roby-Brami & Burdet (2015), "On the
analysis of movement smoothness", J NeuroEng Rehabil 12:112, and reproduce their reference
values for ``speed = exp(-5 t^2)``, ``t in [-1, 1)``, 100 Hz: SPARC -1.41403,
LDLJ -5.81636.  Larger (less negative) is smoother for both.  Compute them per pen-down
stroke: a pen lift is not part of a movement's speed profile.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from hlstudy.kinematics.segments import (
    bounds_of,
    positions_in_segment,
    positions_of,
    segment_extremes,
    segment_sums,
)

SPARC_PADLEVEL = 4
SPARC_CUTOFF_HZ = 10.0
SPARC_AMPLITUDE_THRESHOLD = 0.05


def sparc(speed: np.ndarray, fs: float, padlevel: int = SPARC_PADLEVEL, cutoff_hz: float = SPARC_CUTOFF_HZ,
          amplitude_threshold: float = SPARC_AMPLITUDE_THRESHOLD) -> float:
    """Spectral arc length of a speed profile sampled at ``fs`` Hz (dimensionless, <= 0).

    The magnitude spectrum (zero-padded to ``2^(ceil(log2 N) + padlevel)`` points) is
    normalised by its maximum and kept up to ``cutoff_hz``, then from the first to the last
    bin at or above ``amplitude_threshold``; SPARC is minus the length of that curve with
    frequency scaled to [0, 1].  NaN for fewer than 2 samples or a speed that is zero throughout.

    >>> t = np.arange(-1, 1, 0.01)
    >>> round(sparc(np.exp(-5 * t ** 2), 100.0), 5)
    -1.41403
    """
    speed = np.asarray(speed, dtype=float)
    return float(sparc_segments(speed, np.array([0, speed.size]), fs, padlevel, cutoff_hz, amplitude_threshold)[0])


def sparc_segments(speed: np.ndarray, bounds: np.ndarray, fs: float, padlevel: int = SPARC_PADLEVEL,
                   cutoff_hz: float = SPARC_CUTOFF_HZ,
                   amplitude_threshold: float = SPARC_AMPLITUDE_THRESHOLD) -> np.ndarray:
    """:func:`sparc` of every segment ``speed[bounds[i]:bounds[i + 1]]``: one batched FFT per
    padded length, the same bits as one segment at a time.

    >>> t = np.arange(-1, 1, 0.01); v = np.exp(-5 * t ** 2)
    >>> sparc_segments(np.r_[v, v[:1]], np.array([0, 200, 201]), 100.0).round(5).tolist()
    [-1.41403, nan]
    """
    speed = np.asarray(speed, dtype=float)
    lengths = np.diff(bounds)
    out = np.full(lengths.size, np.nan)
    moving = (lengths >= 2) & (segment_extremes(np.abs(speed), bounds) > 0)
    todo = np.flatnonzero(moving)
    if not todo.size:
        return out
    nfft_of = (2 ** (np.ceil(np.log2(lengths[todo])) + padlevel)).astype(np.int64)
    for nfft in np.unique(nfft_of):
        members = todo[nfft_of == nfft]
        sizes = lengths[members]
        padded = np.zeros((members.size, int(sizes.max())))
        rows = np.repeat(np.arange(members.size), sizes)
        padded[rows, positions_in_segment(bounds_of(sizes))] = speed[positions_of(bounds[:-1][members], sizes)]
        magnitude = np.abs(np.fft.rfft(padded, int(nfft), axis=1))
        freq = _frequencies_up_to(int(nfft), float(fs), float(cutoff_hz))
        magnitude = magnitude[:, :freq.size] / magnitude.max(axis=1)[:, None]
        above = magnitude >= amplitude_threshold
        first = np.argmax(above, axis=1)
        last = freq.size - 1 - np.argmax(above[:, ::-1], axis=1)
        # The zero-frequency bin holds the largest magnitude of a speed (>= 0), so a bin is above.
        span = freq[last] - freq[first]
        with np.errstate(divide="ignore", invalid="ignore"):
            arc = np.sqrt((np.diff(freq)[None, :] / span[:, None]) ** 2 + np.diff(magnitude, axis=1) ** 2)
        column = np.arange(freq.size - 1)
        inside = (column >= first[:, None]) & (column < last[:, None])
        lengths_inside = inside.sum(axis=1)
        value = -segment_sums(arc[inside], bounds_of(lengths_inside))
        out[members] = np.where(lengths_inside > 0, value, 0.0)
    return out


@lru_cache(maxsize=64)
def _frequencies_up_to(nfft: int, fs: float, cutoff_hz: float) -> np.ndarray:
    """The rfft bin frequencies (Hz) of an ``nfft``-point spectrum up to ``cutoff_hz``."""
    freq = np.fft.rfftfreq(nfft, 1.0 / fs)
    freq = freq[freq <= cutoff_hz]
    freq.setflags(write=False)
    return freq


def dimensionless_jerk(speed: np.ndarray, fs: float) -> float:
    """Dimensionless jerk from speed: ``-(T^3 / v_peak^2) * integral (d^2 v / dt^2)^2 dt`` (<= 0).

    ``T = N / fs`` and the second derivative is the second difference, as in the authors'
    reference code, so the reference value is met exactly.  NaN for fewer than 3 samples or
    a speed that is zero throughout.

    >>> t = np.arange(-1, 1, 0.01)
    >>> round(dimensionless_jerk(np.exp(-5 * t ** 2), 100.0), 5)
    -335.74684
    """
    speed = np.asarray(speed, dtype=float)
    return float(dimensionless_jerk_segments(speed, np.array([0, speed.size]), fs)[0])


def dimensionless_jerk_segments(speed: np.ndarray, bounds: np.ndarray, fs: float) -> np.ndarray:
    """:func:`dimensionless_jerk` of every segment ``speed[bounds[i]:bounds[i + 1]]`` (the
    same bits as one segment at a time).

    >>> t = np.arange(-1, 1, 0.01); v = np.exp(-5 * t ** 2)
    >>> dimensionless_jerk_segments(np.r_[v, v[:2]], np.array([0, 200, 202]), 100.0).round(5).tolist()
    [-335.74684, nan]
    """
    speed = np.asarray(speed, dtype=float)
    lengths = np.diff(bounds)
    peak = segment_extremes(np.abs(speed), bounds)
    usable = (lengths >= 3) & (peak > 0)
    dt = 1.0 / fs
    # Second differences within a segment: positions a .. b - 3 of a segment [a, b).
    second = np.diff(speed, 2) / dt ** 2 if speed.size >= 3 else np.zeros(0)
    within = np.zeros(second.size, dtype=bool)
    counts = lengths[usable] - 2
    within[positions_of(np.asarray(bounds[:-1])[usable], counts)] = True
    sums = np.full(lengths.size, np.nan)
    sums[usable] = segment_sums(second[within] ** 2, bounds_of(counts))
    # The scale in Python floats: numpy's power of an array rounds other last digits than pow().
    scale = np.array([-((n / fs) ** 3 / p ** 2) if ok else np.nan
                      for n, p, ok in zip(lengths.tolist(), peak.tolist(), usable.tolist(), strict=True)])
    return scale * sums * dt


# |dimensionless jerk| below this is round-off of a constant speed, not a movement's jerk:
# any movement that speeds up or slows down has a dimensionless jerk of order 1 or more (a
# minimum-jerk reach: 720), while a constant-speed line gives ~1e-14 and LDLJ ~ +32.
ROUND_OFF_JERK = 1e-6


def ldlj(speed: np.ndarray, fs: float) -> float:
    """Log dimensionless jerk of a speed profile: ``-ln |dimensionless_jerk|`` (larger = smoother).

    NaN for a profile without measurable jerk (constant speed: :data:`ROUND_OFF_JERK`).

    >>> t = np.arange(-1, 1, 0.01)
    >>> round(ldlj(np.exp(-5 * t ** 2), 100.0), 5), ldlj(np.full(50, 30.0), 100.0)
    (-5.81636, nan)
    """
    speed = np.asarray(speed, dtype=float)
    return float(ldlj_segments(speed, np.array([0, speed.size]), fs)[0])


def ldlj_segments(speed: np.ndarray, bounds: np.ndarray, fs: float) -> np.ndarray:
    """:func:`ldlj` of every segment ``speed[bounds[i]:bounds[i + 1]]``.

    >>> t = np.arange(-1, 1, 0.01); v = np.exp(-5 * t ** 2)
    >>> ldlj_segments(np.r_[v, np.full(50, 30.0)], np.array([0, 200, 250]), 100.0).round(5).tolist()
    [-5.81636, nan]
    """
    jerk = dimensionless_jerk_segments(speed, bounds, fs)
    measurable = np.isfinite(jerk) & (np.abs(jerk) >= ROUND_OFF_JERK)
    return np.where(measurable, -np.log(-np.where(measurable, jerk, -1.0)), np.nan)
