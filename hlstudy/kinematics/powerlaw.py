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
    keep = np.ones(speed.size, dtype=bool)
    edge = int(round(EDGE_S * fs))
    keep[:edge] = False
    keep[speed.size - edge:] = False
    if speed.size:
        keep &= speed >= MIN_SPEED_FRACTION * np.max(speed)
    keep &= np.isfinite(curv) & (curv >= MIN_CURVATURE_PER_MM)
    return keep


def fit_power_law(speed: np.ndarray, curv: np.ndarray) -> PowerLawFit:
    """OLS of ln speed on ln curvature over samples already selected by :func:`usable_samples`.

    >>> c = np.geomspace(0.01, 1, 50); fit = fit_power_law(3 * c ** (-1 / 3), c)
    >>> round(fit.beta, 6), round(fit.k, 6), round(fit.r2, 6)
    (-0.333333, 3.0, 1.0)
    """
    n = int(speed.size)
    if n < MIN_SAMPLES:
        return PowerLawFit.unusable(n, f"too few usable samples ({n} < {MIN_SAMPLES})")
    log_c, log_v = np.log(curv), np.log(speed)
    ordered = np.sort(log_c)  # np.percentile's linear rule, without its per-call overhead
    low, high = (float(np.interp(q * (n - 1), np.arange(n), ordered)) for q in (0.1, 0.9))
    if high - low < MIN_LOG_CURVATURE_IDR:
        return PowerLawFit.unusable(n, f"curvature nearly constant (C90 / C10 = {np.exp(high - low):.1f} < 8)")
    mean_c, mean_v = log_c.sum() / n, log_v.sum() / n  # np.mean's own two operations
    xc, vc = log_c - mean_c, log_v - mean_v
    sxx = float(xc @ xc)
    beta = float(xc @ vc / sxx)
    intercept = float(mean_v - beta * mean_c)
    residual = log_v - intercept - beta * log_c
    ss_res = float(residual @ residual)
    ss_tot = float((vc ** 2).sum())
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else 0.0  # constant speed: nothing to explain
    se = np.sqrt(ss_res / (n - 2) / sxx)
    half = _t975(n - 2) * float(se)
    return PowerLawFit(beta, float(np.exp(intercept)), float(r2), (beta - half, beta + half), n)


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
    from hlstudy.kinematics.derivatives import DEFAULT_WINDOW_S, stroke_kinematics

    if kind not in ("random_walk", "white"):
        raise ValueError(f"kind must be 'random_walk' or 'white', not {kind!r}")
    rng = np.random.default_rng(seed)
    t = np.arange(n_samples) / fs
    betas, r2s = [], []
    for _ in range(n_trajectories):
        xy = rng.standard_normal((2, n_samples))
        if kind == "random_walk":
            xy = xy.cumsum(axis=1)
        kin = stroke_kinematics(t, xy[0], xy[1], np.ones(n_samples), fs, window_s or DEFAULT_WINDOW_S, uniform=True)
        curv = curvature(kin.vx, kin.vy, kin.ax, kin.ay)
        keep = usable_samples(kin.speed, curv, fs)
        fit = fit_power_law(kin.speed[keep], curv[keep])
        if np.isfinite(fit.beta):
            betas.append(fit.beta)
            r2s.append(fit.r2)
    q25, median, q75 = np.percentile(betas, [25, 50, 75]) if betas else (np.nan,) * 3
    return {"kind": kind, "n_trajectories": n_trajectories, "n_fitted": len(betas), "n_samples": n_samples,
            "beta_median": float(median), "beta_q25": float(q25), "beta_q75": float(q75),
            "r2_median": float(np.median(r2s)) if r2s else float("nan"), "seed": seed}
