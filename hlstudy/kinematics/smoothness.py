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

SPARC_PADLEVEL = 4
SPARC_CUTOFF_HZ = 10.0
SPARC_AMPLITUDE_THRESHOLD = 0.05


def sparc(speed: np.ndarray, fs: float, padlevel: int = SPARC_PADLEVEL, cutoff_hz: float = SPARC_CUTOFF_HZ,
          amplitude_threshold: float = SPARC_AMPLITUDE_THRESHOLD) -> float:
    """Spectral arc length of a speed profile sampled at ``fs`` Hz (dimensionless, <= 0).

    The magnitude spectrum (zero-padded to ``2^(ceil(log2 N) + padlevel)`` points) is
    normalised by its maximum and kept up to ``cutoff_hz``, then from the first to the last
    bin at or above ``amplitude_threshold``; SPARC is minus the length of that curve with
    frequency scaled to [0, 1].

    >>> t = np.arange(-1, 1, 0.01)
    >>> round(sparc(np.exp(-5 * t ** 2), 100.0), 5)
    -1.41403
    """
    speed = np.asarray(speed, dtype=float)
    if speed.size < 2 or not np.any(speed):
        return float("nan")
    nfft = int(2 ** (np.ceil(np.log2(speed.size)) + padlevel))
    magnitude = np.abs(np.fft.rfft(speed, nfft))
    freq = _frequencies_up_to(nfft, float(fs), float(cutoff_hz))
    magnitude = magnitude[:freq.size] / magnitude.max()
    above = np.flatnonzero(magnitude >= amplitude_threshold)
    freq, magnitude = freq[above[0]:above[-1] + 1], magnitude[above[0]:above[-1] + 1]
    if freq.size < 2:
        return 0.0
    span = freq[-1] - freq[0]
    return float(-np.sum(np.sqrt((np.diff(freq) / span) ** 2 + np.diff(magnitude) ** 2)))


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
    reference code, so the reference value is met exactly.

    >>> t = np.arange(-1, 1, 0.01)
    >>> round(dimensionless_jerk(np.exp(-5 * t ** 2), 100.0), 5)
    -335.74684
    """
    speed = np.asarray(speed, dtype=float)
    peak = float(np.max(np.abs(speed))) if speed.size else 0.0
    if speed.size < 3 or peak == 0:
        return float("nan")
    dt = 1.0 / fs
    second = np.diff(speed, 2) / dt ** 2
    duration = speed.size / fs
    return float(-(duration ** 3 / peak ** 2) * np.sum(second ** 2) * dt)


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
    dj = dimensionless_jerk(speed, fs)
    if not np.isfinite(dj) or abs(dj) < ROUND_OFF_JERK:
        return float("nan")
    return float(-np.log(-dj))
