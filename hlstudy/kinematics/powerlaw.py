"""The two-thirds power law: tangential speed against curvature, ``v = k C^beta``.

Lacquaniti, Terzuolo & Viviani (1983) state it as angular speed ``A = K C^(2/3)``, which is
``v = K C^(-1/3)``; beta near -1/3 is the classic value, and exponents vary with shape
(Huh & Sejnowski 2015).  We regress ``ln v`` on ``ln C`` by ordinary least squares (not
``ln A`` on ``ln C``: since ``A = v C`` that regression shares ``ln C`` on both sides and
inflates R^2).

Curvature ``C = |x' y'' - y' x''| / v^3`` (1/mm) and speed come from the Savitzky-Golay
derivatives of :mod:`hlstudy.kinematics.derivatives`.  Samples are excluded when

* they lie within ``EDGE_S`` (0.05 s) of either end of a stroke (filter edge effects, pen
  landing and lifting);
* speed is below ``MIN_SPEED_FRACTION`` (10 %) of the stroke's peak (near-stops, where C
  explodes and ln v is noise);
* curvature is below ``MIN_CURVATURE_PER_MM`` (0.01 / mm, a radius above 100 mm, far beyond
  the 37 mm workspace): straight parts whose ln C is a noise tail.

A fit needs ``MIN_SAMPLES`` (20) samples and curvature that varies at least 8-fold between
its 10th and 90th percentile (``MIN_LOG_CURVATURE_IDR`` = ln 8 on the log scale); otherwise
it is NaN with the reason.  Round letters have nearly constant curvature and land there:
on the 52 generated trajectories the rule flags C, c, O, o, S, U and b (a bowl once the
straight stem is excluded), and I, whose few curved samples are noise around a straight
line.  Their R^2 would be 0.002-0.13: the law is not testable on them.
The 95 % CI of beta is the OLS t interval; neighbouring samples are correlated, so it is
too narrow as an inference about a movement and serves as a precision indicator.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import special  # t quantiles without importing scipy.stats

from hlstudy.kinematics.segments import (
    equal_length_groups,
    gather_rows,
    positions_in_segment,
    segment_extremes,
    select_segments,
)

EDGE_S = 0.05
MIN_SPEED_FRACTION = 0.10
MIN_CURVATURE_PER_MM = 0.01
MIN_SAMPLES = 20
MIN_LOG_CURVATURE_IDR = float(np.log(8.0))


@dataclass(frozen=True)
class PowerLawFit:
    """``ln v = ln k + beta ln C``: beta, gain k (mm/s * mm^beta), R^2, 95 % CI, samples used."""

    beta: float
    k: float
    r2: float
    ci95: tuple[float, float]
    n: int
    reason: str = ""

    @classmethod
    def unusable(cls, n: int, reason: str) -> PowerLawFit:
        """A fit that could not be made, with why."""
        nan = float("nan")
        return cls(nan, nan, nan, (nan, nan), n, reason)


@lru_cache(maxsize=4096)
def _t975(df: int) -> float:
    return float(special.stdtrit(df, 0.975))


def curvature(vx: np.ndarray, vy: np.ndarray, ax: np.ndarray, ay: np.ndarray) -> np.ndarray:
    """Unsigned curvature (1/mm) from velocity and acceleration.

    >>> t = np.linspace(0, 6, 7); round(float(curvature(-np.sin(t), np.cos(t), -np.cos(t), -np.sin(t))[0]), 9)
    1.0
    """
    speed = np.hypot(vx, vy)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.abs(vx * ay - vy * ax) / speed ** 3


def usable_samples(speed: np.ndarray, curv: np.ndarray, fs: float) -> np.ndarray:
    """Boolean mask of the samples the fit may use (the exclusions of the module docstring).

    >>> int(usable_samples(np.ones(20), np.full(20, 0.1), 100.0).sum())
    10
    """
    speed = np.asarray(speed, dtype=float)
    return usable_samples_segments(speed, np.asarray(curv, dtype=float), np.array([0, speed.size]), fs)


def usable_samples_segments(speed: np.ndarray, curv: np.ndarray, bounds: np.ndarray, fs: float) -> np.ndarray:
    """:func:`usable_samples` of every segment ``[bounds[i], bounds[i + 1])``, as one mask.

    >>> usable_samples_segments(np.ones(24), np.full(24, 0.1), np.array([0, 12, 24]), 100.0).sum()
    np.int64(4)
    """
    lengths = np.diff(bounds)
    edge = int(round(EDGE_S * fs))
    inner = positions_in_segment(bounds)
    peak = segment_extremes(speed, bounds)
    keep = (inner >= edge) & (inner < np.repeat(lengths, lengths) - edge)
    keep &= speed >= MIN_SPEED_FRACTION * np.repeat(peak, lengths)
    keep &= np.isfinite(curv) & (curv >= MIN_CURVATURE_PER_MM)
    return keep


def fit_power_law(speed: np.ndarray, curv: np.ndarray) -> PowerLawFit:
    """OLS of ln speed on ln curvature over samples already selected by :func:`usable_samples`.

    >>> c = np.geomspace(0.01, 1, 50); fit = fit_power_law(3 * c ** (-1 / 3), c)
    >>> round(fit.beta, 6), round(fit.k, 6), round(fit.r2, 6)
    (-0.333333, 3.0, 1.0)
    """
    speed, curv = np.asarray(speed, dtype=float), np.asarray(curv, dtype=float)
    return fit_power_law_segments(speed, curv, np.array([0, speed.size])).fit(0)


@dataclass(frozen=True)
class PowerLawFits:
    """The fits of many segments, one array entry per segment (the fields of :class:`PowerLawFit`)."""

    beta: np.ndarray
    k: np.ndarray
    r2: np.ndarray
    ci_low: np.ndarray
    ci_high: np.ndarray
    n: np.ndarray
    reason: np.ndarray

    def fit(self, i: int) -> PowerLawFit:
        """Segment ``i``'s fit."""
        return PowerLawFit(float(self.beta[i]), float(self.k[i]), float(self.r2[i]),
                           (float(self.ci_low[i]), float(self.ci_high[i])), int(self.n[i]), str(self.reason[i]))


def _linear_quantile(ordered: np.ndarray, q: float) -> np.ndarray:
    """Row-wise ``np.interp(q * (n - 1), np.arange(n), row)`` of sorted rows: np.percentile's
    linear rule, by np.interp's own operations."""
    n = ordered.shape[1]
    at = q * (n - 1)
    i = int(np.floor(at))
    if i >= n - 1 or float(i) == at:
        return ordered[:, min(i, n - 1)]
    return (ordered[:, i + 1] - ordered[:, i]) / 1.0 * (at - i) + ordered[:, i]


def _row_dots(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # A stack of 1 x n times n x 1 products: each is the BLAS dot that ``a[i] @ b[i]`` is.
    return np.matmul(a[:, None, :], b[:, :, None])[:, 0, 0]


def fit_power_law_segments(speed: np.ndarray, curv: np.ndarray, bounds: np.ndarray) -> PowerLawFits:
    """:func:`fit_power_law` of every segment ``speed[bounds[i]:bounds[i + 1]]`` (with its
    curvature), computed for all segments of one length at once; the same bits as one
    segment at a time.

    >>> c = np.geomspace(0.01, 1, 50); fits = fit_power_law_segments(np.r_[c ** -0.5, c[:5]], np.r_[c, c[:5]],
    ...                                                              np.array([0, 50, 55]))
    >>> fits.beta.round(6).tolist(), fits.n.tolist(), fits.reason.tolist()
    ([-0.5, nan], [50, 5], ['', 'too few usable samples (5 < 20)'])
    """
    lengths = np.diff(bounds)
    count = lengths.size
    beta, k, r2, ci_low, ci_high = (np.full(count, np.nan) for _ in range(5))
    reason = np.full(count, "", dtype=object)
    starts = np.asarray(bounds[:-1])
    for members, n in equal_length_groups(lengths):
        if n < MIN_SAMPLES:
            reason[members] = f"too few usable samples ({n} < {MIN_SAMPLES})"
            continue
        log_c = np.log(gather_rows(curv, starts[members], n))
        log_v = np.log(gather_rows(speed, starts[members], n))
        ordered = np.sort(log_c, axis=1)
        spread = _linear_quantile(ordered, 0.9) - _linear_quantile(ordered, 0.1)
        flat = spread < MIN_LOG_CURVATURE_IDR
        for member, ratio in zip(members[flat], np.exp(spread[flat]), strict=True):
            reason[member] = f"curvature nearly constant (C90 / C10 = {ratio:.1f} < 8)"
        fitted, log_c, log_v = members[~flat], log_c[~flat], log_v[~flat]
        if not fitted.size:
            continue
        mean_c, mean_v = log_c.sum(axis=1) / n, log_v.sum(axis=1) / n  # np.mean's own two operations
        xc, vc = log_c - mean_c[:, None], log_v - mean_v[:, None]
        sxx = _row_dots(xc, xc)
        slope = _row_dots(xc, vc) / sxx
        intercept = mean_v - slope * mean_c
        residual = log_v - intercept[:, None] - slope[:, None] * log_c
        ss_res = _row_dots(residual, residual)
        ss_tot = (vc ** 2).sum(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            # Constant speed leaves nothing to explain: R^2 0.
            r2[fitted] = np.where(ss_tot > 0, 1.0 - ss_res / ss_tot, 0.0)
        half = _t975(n - 2) * np.sqrt(ss_res / (n - 2) / sxx)
        beta[fitted], k[fitted] = slope, np.exp(intercept)
        ci_low[fitted], ci_high[fitted] = slope - half, slope + half
    return PowerLawFits(beta, k, r2, ci_low, ci_high, lengths.astype(np.int64), reason)


NOISE_SEED = 20050101  # Maoz et al. 2005


def noise_baseline(kind: str = "random_walk", n_trajectories: int = 200, n_samples: int = 300, fs: float = 100.0,
                   window_s: float | None = None, seed: int = NOISE_SEED) -> dict:
    """The power law fitted, with the same filter and exclusions, to noise trajectories.

    Maoz, Portugaly, Flash & Weiss (2005) showed that smoothed noise obeys a power law
    close to the classic one; a beta or R^2 from handwriting means little unless it differs
    from this baseline.  ``kind``: ``"random_walk"`` (cumulated Gaussian steps) or
    ``"white"`` (Gaussian positions), ``n_samples`` at ``fs`` Hz each, seeded.  Measured
    (200 each): random walks give beta -0.27 (R^2 0.50), white noise -0.20 (R^2 0.39),
    against -0.31 (R^2 0.45) for the human demonstrations: the exponent alone does not
    show that handwriting follows the law.

    >>> round(noise_baseline(n_trajectories=20)["beta_median"], 1)
    -0.3
    """
    from hlstudy.kinematics.derivatives import DEFAULT_WINDOW_S, POLYORDER, savgol_segments
    from hlstudy.kinematics.segments import bounds_of

    if kind not in ("random_walk", "white"):
        raise ValueError(f"kind must be 'random_walk' or 'white', not {kind!r}")
    rng = np.random.default_rng(seed)
    paths = []
    for _ in range(n_trajectories):
        xy = rng.standard_normal((2, n_samples))
        paths.append(xy.cumsum(axis=1) if kind == "random_walk" else xy)
    # Every trajectory at once, as one stroke each on the 100 Hz clock (the feature table's filter).
    bounds = bounds_of(np.full(n_trajectories, n_samples))
    window = min(int(round((window_s or DEFAULT_WINDOW_S) * fs)) | 1, n_samples if n_samples % 2 else n_samples - 1)
    if window <= POLYORDER:
        raise ValueError(f"{n_samples} samples are too few for the filter")
    d = savgol_segments(np.hstack(paths) if paths else np.zeros((2, 0)), bounds, window, POLYORDER, fs)
    speed, curv = np.hypot(d[0, 1], d[1, 1]), curvature(d[0, 1], d[1, 1], d[0, 2], d[1, 2])
    usable, usable_bounds = select_segments(bounds, usable_samples_segments(speed, curv, bounds, fs))
    fits = fit_power_law_segments(speed[usable], curv[usable], usable_bounds)
    fitted = np.isfinite(fits.beta)
    betas, r2s = fits.beta[fitted].tolist(), fits.r2[fitted].tolist()
    q25, median, q75 = np.percentile(betas, [25, 50, 75]) if betas else (np.nan,) * 3
    return {"kind": kind, "n_trajectories": n_trajectories, "n_fitted": len(betas), "n_samples": n_samples,
            "beta_median": float(median), "beta_q25": float(q25), "beta_q75": float(q75),
            "r2_median": float(np.median(r2s)) if r2s else float("nan"), "seed": seed}
