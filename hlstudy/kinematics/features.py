"""Per-trajectory kinematic and force features, generated and human, and how far each
generated trajectory lies from the human demonstrations of its character.

:func:`stroke_features` gives one row per pen-down stroke, :func:`trajectory_features` one
row per trajectory, :func:`feature_tables` both at once (first column ``char_id``;
``participant``, ``repetition`` for human trajectories).  ``FEATURE_DICTIONARY`` documents
every column (unit, definition); it is written beside the CSV by ``hlstudy features``.

Aggregation over strokes: smoothness (``ldlj``, ``sparc``) is the mean over strokes
weighted by stroke duration, since a long stroke is more of the movement than a dot;
``speed_peaks_per_stroke`` is the total number of speed peaks over the number of strokes;
the power law is fitted once on the pooled usable samples of all strokes (and per stroke
in the stroke table).  Strokes too short to filter (under 5 samples at 100 Hz: the cubic
Savitzky-Golay filter needs a window of 5) count for the basic features only.

Still strokes.  A pen-down stroke whose x and y each stay within ``STILL_EXTENT_MM``
(0.077 mm, one screen pixel: the dataset's positions step in 0.076-0.077 mm) does not move
above the data's resolution: the dot of an i or j, a pen resting before it starts.  Its
"speed" is filter round-off (about 1e-13 mm/s) or pixel jitter, so it has no smoothness
and no power law (NaN, ``smoothness_reason`` / ``powerlaw_reason`` say so); it is left out
of the trajectory's smoothness means, pooled power-law fit, peak speed and speed peaks,
and counted in ``n_still_strokes``.  In the 3,142 human demonstrations 71 strokes are
still (41 of them never move at all); in the generated set the dots of i and j.
A speed profile without measurable jerk (constant speed) has NaN LDLJ, with its reason.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from hlstudy.characters import char_id_categorical
from hlstudy.data.demonstrations import TRAJECTORY_KEYS, continuous_time
from hlstudy.kinematics.derivatives import (
    DEFAULT_WINDOW_S,
    POLYORDER,
    RESAMPLE_HZ,
    savgol_segments,
    to_uniform_clock_segments,
)
from hlstudy.kinematics.peaks import count_prominent_peaks_many
from hlstudy.kinematics.powerlaw import curvature, fit_power_law_segments, usable_samples_segments
from hlstudy.kinematics.segments import (
    bounds_of,
    equal_length_groups,
    gather_rows,
    groups_end_to_end,
    positions_in_segment,
    positions_of,
    run_starts,
    segment_extremes,
    segment_ids,
    segment_sums,
    select_segments,
)
from hlstudy.kinematics.smoothness import ldlj_segments, sparc_segments
from hlstudy.kinematics.strokes import contact_stroke_index, human_stroke_index

SPEED_PEAK_PROMINENCE = 0.10  # of the stroke's peak speed: smaller bumps are pixel noise
STILL_EXTENT_MM = 0.077  # one screen pixel of the demonstration touchscreen
TOO_SHORT = "stroke too short to filter (under 5 samples at 100 Hz)"
STILL = "still stroke: no movement above the 0.077 mm screen resolution"
CONSTANT_SPEED = "constant speed: no jerk to measure"

FEATURE_DICTIONARY: dict[str, tuple[str, str]] = {
    "char_id": ("-", "character id (A_Uppercase ... Z_Lowercase)"),
    "participant": ("-", "demonstrator (human trajectories only)"),
    "repetition": ("-", "repetition 1-3 (human trajectories only)"),
    "duration_s": ("s", "last minus first time stamp (human: continuous clock, resets joined)"),
    "n_strokes": ("-", "pen-down strokes (generated: contact runs; human: jump > 5 mm with force < 0.75 N)"),
    "path_length_mm": ("mm", "pen-down path length: sum of sample-to-sample steps within strokes"),
    "path_length_with_lifts_mm": ("mm", "path length including the pen-lift jumps / pen-up rows"),
    "contact_share": ("-", "pen-down time over duration (generated: share of contact rows)"),
    "mean_speed_mm_s": ("mm/s", "pen-down path length over pen-down time"),
    "peak_speed_mm_s": ("mm/s", "maximum filtered tangential speed over all strokes"),
    "speed_peaks_per_stroke": ("-", "speed maxima with prominence >= 10 % of the stroke peak, per stroke"),
    "ldlj": ("-", "log dimensionless jerk of the speed profile, stroke-duration weighted (larger = smoother)"),
    "sparc": ("-", "spectral arc length of the speed profile (pad 4, 10 Hz, 0.05), duration weighted"),
    "powerlaw_beta": ("-", "exponent beta of ln v = ln k + beta ln C, pooled usable samples (NaN: see reason)"),
    "powerlaw_k": ("mm/s mm^beta", "gain k of the power-law fit"),
    "powerlaw_r2": ("-", "R^2 of the power-law fit"),
    "powerlaw_ci_low": ("-", "95 % OLS t interval of beta, lower end"),
    "powerlaw_ci_high": ("-", "95 % OLS t interval of beta, upper end"),
    "powerlaw_n": ("-", "samples used by the power-law fit"),
    "powerlaw_reason": ("-", "why the fit is NaN (empty when it is usable)"),
    "force_mean_n": ("N", "mean force over pen-down samples"),
    "force_var_n2": ("N^2", "variance (ddof 1) of force over pen-down samples"),
    "force_cv": ("-", "coefficient of variation of force (sd / mean) over pen-down samples"),
    "force_speed_r": ("-", "Pearson correlation of force with filtered speed on the 100 Hz clock"),
    "n_still_strokes": ("-", "pen-down strokes that stay within 0.077 mm (one screen pixel): no smoothness, no power "
                             "law, left out of the aggregates"),
    "smoothness_reason": ("-", "why ldlj / sparc are NaN (empty when they are usable)"),
}
#: Each feature's name for a figure or a table a reader sees (the column names stay as they are).
FEATURE_NAMES: dict[str, str] = {
    "duration_s": "Duration", "n_strokes": "Strokes", "path_length_mm": "Path length",
    "path_length_with_lifts_mm": "Path length with lifts", "contact_share": "Pen-down share",
    "mean_speed_mm_s": "Mean speed", "peak_speed_mm_s": "Peak speed",
    "speed_peaks_per_stroke": "Speed peaks per stroke",
    "ldlj": "Smoothness (LDLJ)", "sparc": "Smoothness (SPARC)", "powerlaw_beta": "Power-law exponent \u03b2",
    "powerlaw_k": "Power-law gain k", "powerlaw_r2": "Power-law R\u00b2", "force_mean_n": "Mean force",
    "force_var_n2": "Force variance", "force_cv": "Force CV", "force_speed_r": "Force-speed correlation",
    "n_still_strokes": "Still strokes", "humanlike_distance": "Distance to the human demonstrations",
}
def feature_label(name: str, unit: bool = True) -> str:
    """A feature as a reader sees it: its name from :data:`FEATURE_NAMES` and its unit
    (``duration_s`` -> ``Duration (s)``; ``force_var_n2`` -> ``Force variance (N²)``); a column the
    dictionary does not know keeps its own name.

    >>> feature_label("duration_s"), feature_label("force_var_n2"), feature_label("ldlj"), feature_label("xyz")
    ('Duration (s)', 'Force variance (N²)', 'Smoothness (LDLJ)', 'xyz')
    """
    shown = FEATURE_NAMES.get(name, name)
    symbol = FEATURE_DICTIONARY.get(name, ("-", ""))[0].replace("^2", "²").replace("^beta", "^β")
    return shown if symbol == "-" or not unit else f"{shown} ({symbol})"


# The per-stroke tables: their own wording, one stroke at a time.
STROKE_DICTIONARY: dict[str, tuple[str, str]] = {
    "char_id": FEATURE_DICTIONARY["char_id"],
    "participant": FEATURE_DICTIONARY["participant"],
    "repetition": FEATURE_DICTIONARY["repetition"],
    "stroke": ("-", "stroke number within the trajectory, 0-based, in time order"),
    "duration_s": ("s", "last minus first time stamp of the stroke"),
    "path_length_mm": ("mm", "sum of the stroke's sample-to-sample steps"),
    "n_samples_100hz": ("-", "samples of the stroke on the uniform 100 Hz clock (0: too short to filter)"),
    "still": ("-", "True if x and y stay within 0.077 mm (one screen pixel): the stroke does not move"),
    "peak_speed_mm_s": ("mm/s", "maximum filtered tangential speed of the stroke"),
    "speed_peaks": ("-", "speed maxima of the stroke with prominence >= 10 % of its peak speed"),
    "ldlj": ("-", "log dimensionless jerk of the stroke's speed profile (larger = smoother)"),
    "sparc": ("-", "spectral arc length of the stroke's speed profile (pad 4, 10 Hz, 0.05)"),
    "smoothness_reason": ("-", "why the stroke's ldlj / sparc are NaN (empty when usable)"),
    "powerlaw_beta": ("-", "exponent beta of ln v = ln k + beta ln C over the stroke's usable samples"),
    "powerlaw_k": ("mm/s mm^beta", "gain k of the stroke's power-law fit"),
    "powerlaw_r2": ("-", "R^2 of the stroke's power-law fit"),
    "powerlaw_ci_low": ("-", "95 % OLS t interval of the stroke's beta, lower end"),
    "powerlaw_ci_high": ("-", "95 % OLS t interval of the stroke's beta, upper end"),
    "powerlaw_n": ("-", "samples of the stroke used by its power-law fit"),
    "powerlaw_reason": ("-", "why the stroke's fit is NaN (empty when usable)"),
}
STROKE_COLUMNS = ("stroke", "duration_s", "path_length_mm", "n_samples_100hz", "still", "peak_speed_mm_s",
                  "speed_peaks", "ldlj", "sparc", "smoothness_reason", "powerlaw_beta", "powerlaw_k", "powerlaw_r2",
                  "powerlaw_ci_low", "powerlaw_ci_high", "powerlaw_n", "powerlaw_reason")
# Features that describe the movement (the link analysis tests these; ids and counts are not).
MOVEMENT_FEATURES = ("duration_s", "n_strokes", "path_length_mm", "contact_share", "mean_speed_mm_s",
                     "peak_speed_mm_s", "speed_peaks_per_stroke", "ldlj", "sparc", "powerlaw_beta",
                     "powerlaw_r2", "force_mean_n", "force_var_n2", "force_cv", "force_speed_r")


@dataclass(frozen=True)
class _Trajectories:
    """Every trajectory of a frame laid end to end, in key order (arrays over all samples)."""

    key_names: list[str]
    keys: list[tuple]
    bounds: np.ndarray
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    f: np.ndarray
    stroke: np.ndarray  # stroke number within the trajectory; -1 on pen-up rows
    uniform: bool  # already on the 100 Hz clock (generated files)

    def name(self, trajectory: int) -> str:
        """``char_id=..., participant=..., repetition=...`` of one trajectory."""
        return ", ".join(f"{k}={v}" for k, v in zip(self.key_names, self.keys[trajectory], strict=True))


def _laid_end_to_end(frame: pd.DataFrame) -> _Trajectories:
    generated = "contact" in frame.columns
    key_names = ["char_id"] if generated else list(TRAJECTORY_KEYS)
    keys, rows, bounds = groups_end_to_end(frame, key_names)
    t = (frame["t_s"].to_numpy(float) if generated else continuous_time(frame).to_numpy(float))[rows]
    x, y, f = (frame[c].to_numpy()[rows].astype(float) for c in ("x_mm", "y_mm", "force_n"))
    stroke = (contact_stroke_index(frame["contact"].to_numpy(bool)[rows], bounds) if generated
              else human_stroke_index(x, y, f, bounds=bounds))
    return _Trajectories(key_names, keys, bounds, t, x, y, f, stroke, generated)


def _derivatives(x: np.ndarray, y: np.ndarray, bounds: np.ndarray, windows: np.ndarray,
                 fs: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """vx, vy, ax, ay of every segment, each filtered with its own window (a pass per window)."""
    vx, vy, ax, ay = (np.empty(x.size) for _ in range(4))
    lengths = np.diff(bounds)
    for window in np.unique(windows):
        members = np.flatnonzero(windows == window)
        where = positions_of(bounds[:-1][members], lengths[members])
        d = savgol_segments(np.vstack([x[where], y[where]]), bounds_of(lengths[members]), int(window), POLYORDER, fs)
        vx[where], vy[where], ax[where], ay[where] = d[0, 1], d[1, 1], d[0, 2], d[1, 2]
    return vx, vy, ax, ay


def _weighted_means(values: np.ndarray, weights: np.ndarray, owner: np.ndarray, count: int) -> np.ndarray:
    """Per owner: the mean of its finite values weighted by their weights (NaN without one)."""
    ok = np.isfinite(values)
    bounds = bounds_of(np.bincount(owner[ok], minlength=count))
    num, den = segment_sums(values[ok] * weights[ok], bounds), segment_sums(weights[ok], bounds)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where((np.diff(bounds) > 0) & (den > 0), num / den, np.nan)


def _in_order_sums(values: np.ndarray, owner: np.ndarray, count: int) -> np.ndarray:
    """Per owner, ``0.0 + v1 + v2 + ...`` in order (a Python loop's sum; owners sorted)."""
    total = np.zeros(count)
    rank = positions_in_segment(bounds_of(np.bincount(owner, minlength=count)))
    for k in range(int(rank.max()) + 1 if rank.size else 0):
        total[owner[rank == k]] += values[rank == k]
    return total


def _mean_and_sd(force: np.ndarray, bounds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard deviation (ddof 1) of every segment, by ``np.mean`` / ``np.std``'s
    own operations (NaN where too short)."""
    lengths = np.diff(bounds)
    mean, sd = np.full(lengths.size, np.nan), np.full(lengths.size, np.nan)
    for members, n in equal_length_groups(lengths):
        if n == 0:
            continue
        rows = gather_rows(force, bounds[:-1][members], n)
        centre = rows.sum(axis=1) / n
        mean[members] = centre
        if n > 1:
            deviation = rows - centre[:, None]
            sd[members] = np.sqrt((deviation * deviation).sum(axis=1) / (n - 1))
    return mean, sd


def _correlations(a: np.ndarray, b: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """Pearson r of ``a`` and ``b`` within every segment, by ``np.corrcoef``'s operations (NaN
    for under 3 samples or a constant series)."""
    lengths = np.diff(bounds)
    r = np.full(lengths.size, np.nan)
    for members, n in equal_length_groups(lengths):
        if n <= 2:
            continue
        both = np.stack([gather_rows(a, bounds[:-1][members], n), gather_rows(b, bounds[:-1][members], n)], axis=1)
        both -= both.mean(axis=2)[:, :, None]
        varies = ((both * both).sum(axis=2) > 0).all(axis=1)
        cov = np.matmul(both, np.swapaxes(both, 1, 2))
        cov *= np.true_divide(1, n - 1)
        sd = np.sqrt(np.diagonal(cov, axis1=1, axis2=2))
        with np.errstate(divide="ignore", invalid="ignore"):
            r[members] = np.where(varies, np.clip(cov[:, 0, 1] / sd[:, 0] / sd[:, 1], -1, 1), np.nan)
    return r


@dataclass(frozen=True)
class _Strokes:
    """Every pen-down stroke of the trajectories, laid end to end in their pen-down samples."""

    owner: np.ndarray  # the trajectory of each stroke
    number: np.ndarray  # its stroke number within the trajectory
    bounds: np.ndarray  # over the pen-down samples
    owner_of_sample: np.ndarray
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    f: np.ndarray
    duration: np.ndarray  # s
    steps: np.ndarray  # mm, sample to sample within each stroke, stroke after stroke
    still: np.ndarray


def _pen_down_strokes(tr: _Trajectories) -> _Strokes:
    down = np.flatnonzero(tr.stroke >= 0)
    number, owner_of_sample = tr.stroke[down], segment_ids(tr.bounds)[down]
    begins = run_starts(number, owner_of_sample)
    bounds = bounds_of(np.diff(np.r_[np.flatnonzero(begins), down.size]))
    t, x, y, f = tr.t[down], tr.x[down], tr.y[down], tr.f[down]
    extent = STILL_EXTENT_MM + 1e-9  # a hair above one pixel: a 0.077 mm step read back from CSV
    still = ((segment_extremes(x, bounds) - segment_extremes(x, bounds, largest=False) <= extent)
             & (segment_extremes(y, bounds) - segment_extremes(y, bounds, largest=False) <= extent))
    return _Strokes(owner_of_sample[bounds[:-1]], number[bounds[:-1]].astype(np.int64), bounds, owner_of_sample,
                    t, x, y, f, t[bounds[1:] - 1] - t[bounds[:-1]], np.hypot(np.diff(x), np.diff(y))[~begins[1:]],
                    still)


@dataclass(frozen=True)
class _Filtered:
    """The strokes long enough to filter, on the 100 Hz clock, laid end to end."""

    index: np.ndarray  # their places among all strokes
    bounds: np.ndarray
    force: np.ndarray  # N
    speed: np.ndarray  # mm/s
    curvature: np.ndarray  # 1/mm
    usable: np.ndarray  # the samples the power law may use (positions), stroke after stroke
    usable_bounds: np.ndarray  # their bounds, one segment per filtered stroke


def _filtered_strokes(tr: _Trajectories, strokes: _Strokes, window_s: float) -> _Filtered:
    sizes = np.diff(strokes.bounds)
    moving = np.flatnonzero(~strokes.still & (sizes > 1))
    bounds = bounds_of(sizes[moving])
    where = positions_of(strokes.bounds[:-1][moving], sizes[moving])
    t = strokes.t[where]
    back = np.flatnonzero(t[1:] < t[:-1]) + 1
    back = back[positions_in_segment(bounds)[back] > 0]
    if back.size:
        row = int(np.flatnonzero(tr.stroke >= 0)[where[back[0]]])
        trajectory = int(np.searchsorted(tr.bounds, row, side="right") - 1)
        raise ValueError(f"the clock goes back at sample {row - int(tr.bounds[trajectory])} of trajectory "
                         f"{tr.name(trajectory)} (a reset): join it first "
                         "(hlstudy.data.demonstrations.continuous_time)")
    values = [strokes.x[where], strokes.y[where], strokes.f[where]]
    if not tr.uniform:
        values, bounds = to_uniform_clock_segments(t, values, bounds, RESAMPLE_HZ)
    n = np.diff(bounds)
    # The longest odd window up to window_s a stroke allows; too short under POLYORDER + 2.
    windows = np.minimum(int(round(window_s * RESAMPLE_HZ)) | 1, np.where(n % 2 == 1, n, n - 1))
    kept = windows > POLYORDER
    x, y, force = (v[np.repeat(kept, n)] for v in values)
    bounds = bounds_of(n[kept])
    vx, vy, ax, ay = _derivatives(x, y, bounds, windows[kept], RESAMPLE_HZ)
    speed, curv = np.hypot(vx, vy), curvature(vx, vy, ax, ay)
    usable, usable_bounds = select_segments(bounds, usable_samples_segments(speed, curv, bounds, RESAMPLE_HZ))
    return _Filtered(moving[kept], bounds, force, speed, curv, usable, usable_bounds)


def _stroke_columns(strokes: _Strokes, filtered: _Filtered) -> dict[str, np.ndarray]:
    count, at = strokes.owner.size, filtered.index
    speed, bounds = filtered.speed, filtered.bounds
    peak = segment_extremes(speed, bounds)
    fits = fit_power_law_segments(speed[filtered.usable], filtered.curvature[filtered.usable], filtered.usable_bounds)
    ldlj = ldlj_segments(speed, bounds, RESAMPLE_HZ)
    reason = np.where(strokes.still, STILL, TOO_SHORT).astype(object)
    columns = {
        "stroke": strokes.number, "duration_s": strokes.duration,
        "path_length_mm": segment_sums(strokes.steps, bounds_of(np.diff(strokes.bounds) - 1)),
        "n_samples_100hz": np.zeros(count, dtype=np.int64), "still": strokes.still,
        "peak_speed_mm_s": np.full(count, np.nan), "speed_peaks": np.zeros(count, dtype=np.int64),
        "ldlj": np.full(count, np.nan), "sparc": np.full(count, np.nan), "smoothness_reason": reason.copy(),
        **{f"powerlaw_{k}": np.full(count, np.nan) for k in ("beta", "k", "r2", "ci_low", "ci_high")},
        "powerlaw_n": np.zeros(count, dtype=np.int64), "powerlaw_reason": reason,
    }
    columns["n_samples_100hz"][at] = np.diff(bounds)
    columns["peak_speed_mm_s"][at] = peak
    columns["speed_peaks"][at] = count_prominent_peaks_many(
        [speed[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True)], SPEED_PEAK_PROMINENCE * peak)
    columns["ldlj"][at], columns["sparc"][at] = ldlj, sparc_segments(speed, bounds, RESAMPLE_HZ)
    columns["smoothness_reason"][at] = np.where(np.isfinite(ldlj), "", CONSTANT_SPEED)
    for name in ("beta", "k", "r2", "ci_low", "ci_high", "n", "reason"):
        columns[f"powerlaw_{name}"][at] = getattr(fits, name)
    return columns


def _trajectory_columns(tr: _Trajectories, strokes: _Strokes, filtered: _Filtered,
                        per_stroke: dict) -> dict[str, np.ndarray]:
    count, owner = len(tr.keys), strokes.owner
    filtered_owner = owner[filtered.index]

    def per_trajectory(weights: np.ndarray | None = None, of: np.ndarray = filtered_owner) -> np.ndarray:
        # Bounds over items laid out trajectory after trajectory (counts or summed weights).
        return bounds_of(np.bincount(of, weights=weights, minlength=count).astype(np.intp))

    n_strokes = np.bincount(owner, minlength=count).astype(np.int64)
    n_still = np.bincount(owner, weights=strokes.still, minlength=count).astype(np.int64)
    # The power law once on the pooled usable samples of each trajectory's strokes.
    usable = filtered.usable
    pooled = fit_power_law_segments(filtered.speed[usable], filtered.curvature[usable],
                                    per_trajectory(np.diff(filtered.usable_bounds)))
    unfiltered = np.bincount(filtered_owner, minlength=count) == 0
    pooled_reason = np.where(unfiltered, np.where((n_still == n_strokes) & (n_strokes > 0), STILL, TOO_SHORT),
                             pooled.reason).astype(object)
    duration = tr.t[tr.bounds[1:] - 1] - tr.t[tr.bounds[:-1]]
    path_down = segment_sums(strokes.steps, per_trajectory(np.diff(strokes.bounds) - 1, of=owner))
    first = np.zeros(tr.t.size, dtype=bool)
    first[tr.bounds[:-1]] = True
    path_all = segment_sums(np.hypot(np.diff(tr.x), np.diff(tr.y))[~first[1:]],
                            bounds_of(np.maximum(np.diff(tr.bounds) - 1, 0)))
    down_time = _in_order_sums(strokes.duration, owner, count)
    n_moving = n_strokes - n_still
    with np.errstate(divide="ignore", invalid="ignore"):
        contact_share = (np.bincount(strokes.owner_of_sample, minlength=count) / np.diff(tr.bounds) if tr.uniform
                         else np.where(duration > 0, down_time / duration, np.nan))
        mean_speed = np.where(down_time > 0, path_down / down_time, np.nan)
        peaks_per_stroke = np.where(n_moving > 0, np.bincount(owner, weights=per_stroke["speed_peaks"],
                                                              minlength=count) / n_moving, np.nan)
    force_mean, force_sd = _mean_and_sd(strokes.f, per_trajectory(of=strokes.owner_of_sample))
    smoothness_reason = np.full(count, "", dtype=object)
    finite = np.isfinite(per_stroke["ldlj"]) | np.isfinite(per_stroke["sparc"])
    reasons = np.split(per_stroke["smoothness_reason"], np.cumsum(n_strokes)[:-1])
    for i in np.flatnonzero(np.bincount(owner, weights=finite, minlength=count) == 0):
        smoothness_reason[i] = "; ".join(sorted({r for r in reasons[i] if r})) or "no stroke could be filtered"
    return {
        "duration_s": duration, "n_strokes": n_strokes, "n_still_strokes": n_still, "path_length_mm": path_down,
        "path_length_with_lifts_mm": path_all, "contact_share": contact_share, "mean_speed_mm_s": mean_speed,
        "peak_speed_mm_s": segment_extremes(per_stroke["peak_speed_mm_s"][filtered.index], per_trajectory()),
        "speed_peaks_per_stroke": peaks_per_stroke,
        "ldlj": _weighted_means(per_stroke["ldlj"], strokes.duration, owner, count),
        "sparc": _weighted_means(per_stroke["sparc"], strokes.duration, owner, count),
        "smoothness_reason": smoothness_reason,
        "powerlaw_beta": pooled.beta, "powerlaw_k": pooled.k, "powerlaw_r2": pooled.r2,
        "powerlaw_ci_low": pooled.ci_low, "powerlaw_ci_high": pooled.ci_high,
        "powerlaw_n": np.where(unfiltered, 0, pooled.n), "powerlaw_reason": pooled_reason,
        "force_mean_n": force_mean,
        # In Python floats: numpy's power of an array rounds other last digits than pow().
        "force_var_n2": np.array([s ** 2 for s in force_sd.tolist()]),
        "force_cv": np.where(force_mean != 0, force_sd / np.where(force_mean != 0, force_mean, 1.0), np.nan),
        "force_speed_r": _correlations(filtered.force, filtered.speed, per_trajectory(np.diff(filtered.bounds))),
    }


def feature_tables(frame: pd.DataFrame, window_s: float = DEFAULT_WINDOW_S) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(per-trajectory features, per-stroke features) of a tidy human or generated frame.

    Every stroke of every trajectory is computed at once, on their samples laid end to end
    (:mod:`hlstudy.kinematics.segments`): the 3,142 human demonstrations in about half a
    second, with the numbers one stroke at a time gives, to the bit.

    >>> import hlstudy as hl
    >>> traj, strokes = feature_tables(hl.load_generated())
    >>> traj.shape[0], strokes.shape[0]
    (52, 79)
    """
    for column in ("t_s", "x_mm", "y_mm", "force_n"):
        if column not in frame.columns:
            raise ValueError(f"the frame has no {column!r} column (a tidy demonstration or generated frame)")
        values = pd.to_numeric(frame[column], errors="coerce").to_numpy(dtype=float)
        if not np.isfinite(values).all():
            row = int(np.flatnonzero(~np.isfinite(values))[0]) + 1
            raise ValueError(f"column {column!r} is NaN or not a number at row {row} (of the frame, the first "
                             "being row 1)")
    trajectories = _laid_end_to_end(frame)
    pen_down = _pen_down_strokes(trajectories)
    filtered = _filtered_strokes(trajectories, pen_down, window_s)
    stroke_columns = _stroke_columns(pen_down, filtered)
    columns = _trajectory_columns(trajectories, pen_down, filtered, stroke_columns)
    keys = pd.DataFrame(trajectories.keys, columns=trajectories.key_names)
    traj = pd.concat([keys, pd.DataFrame(columns)], axis=1)
    per_stroke = keys.iloc[np.repeat(np.arange(len(keys)), columns["n_strokes"])].reset_index(drop=True)
    strokes = pd.concat([per_stroke, pd.DataFrame(stroke_columns)], axis=1)
    for table in (traj, strokes):
        table["char_id"] = char_id_categorical(table["char_id"].astype(str))
    return traj, strokes


def trajectory_features(frame: pd.DataFrame, *, reference: pd.DataFrame | None = None,
                        window_s: float = DEFAULT_WINDOW_S) -> pd.DataFrame:
    """Kinematic and force features of every trajectory in a frame, one row per trajectory.

    Parameters
    ----------
    frame : DataFrame
        Tidy human demonstrations (:func:`hlstudy.load_demonstrations`) or generated
        trajectories (:func:`hlstudy.load_generated`; told apart by the ``contact`` column).
    reference : DataFrame, optional
        The features of human demonstrations (this function's output on them): each
        trajectory then also gets its place among the demonstrations of its character
        (``<feature>_percentile``, ``<feature>_robust_z``, ``humanlike_distance``; see
        :func:`humanlike_distance`).
    window_s : float
        Savitzky-Golay window (s) of the derivatives, on a uniform 100 Hz clock.

    Returns
    -------
    DataFrame
        ``char_id`` (and ``participant``, ``repetition`` for human trajectories), then the
        columns of ``FEATURE_DICTIONARY`` (units there): duration, strokes, path length,
        speeds, ``ldlj`` and ``sparc`` (smoothness), the two-thirds power law fit
        (``powerlaw_beta`` ...), force mean / variance / CV, force-speed correlation, and the
        reasons why a value is NaN.

    Notes
    -----
    See the module docstring: smoothness is the stroke-duration weighted mean over strokes;
    the power law is fitted on the pooled usable samples of all strokes; still strokes (no
    movement above one 0.077 mm pixel) are counted and left out.

    References
    ----------
    Balasubramanian, Melendez-Calderon, Roby-Brami & Burdet (2015), J NeuroEng Rehabil 12
    (SPARC, LDLJ); Lacquaniti, Terzuolo & Viviani (1983), Acta Psychol 54 (power law).

    Examples
    --------
    >>> import hlstudy as hl
    >>> features = hl.trajectory_features(hl.load_generated())
    >>> features[["char_id", "n_strokes", "ldlj"]].head(2).round(2).values.tolist()
    [['A_Uppercase', 2, -11.05], ['A_Lowercase', 2, -10.59]]
    >>> human = hl.trajectory_features(hl.load_demonstrations(characters=["C_Lowercase"]))
    >>> hl.trajectory_features(hl.load_generated(characters=["C_Lowercase"]), reference=human)[
    ...     "humanlike_distance"].round(2).tolist()
    [2.71]
    """
    table = feature_tables(frame, window_s)[0]
    if reference is None:
        return table
    return table.merge(humanlike_distance(table, reference), on="char_id", how="left")


def stroke_features(frame: pd.DataFrame, *, window_s: float = DEFAULT_WINDOW_S) -> pd.DataFrame:
    """The features of every pen-down stroke (``STROKE_DICTIONARY``), one row per stroke.

    >>> import hlstudy as hl
    >>> strokes = hl.stroke_features(hl.load_generated(characters=["E_Uppercase"]))
    >>> strokes[["stroke", "still"]].values.tolist()
    [[0, False], [1, False], [2, False]]
    """
    return feature_tables(frame, window_s)[1]


def dictionary_frame(columns: Iterable[str], stroke_columns: Iterable[str] = ()) -> pd.DataFrame:
    """The column dictionary (table, column, unit, definition) of the trajectory table's
    ``columns`` and the stroke table's ``stroke_columns``.

    >>> dictionary_frame(["ldlj_percentile", "ldlj_robust_z"])["unit"].tolist()
    ['%', '-']
    """
    columns, stroke_columns = list(columns), list(stroke_columns)
    rows = [("trajectory", c, *FEATURE_DICTIONARY[c]) for c in columns if c in FEATURE_DICTIONARY]
    rows += [("trajectory", c, "%" if c.endswith("_percentile") else "-",
              f"percentile (0-100) of {c.removesuffix('_percentile')} among the character's human demonstrations"
              if c.endswith("_percentile") else
              f"robust z of {c.removesuffix('_robust_z')} among the character's human demonstrations: "
              "(value - median) / (1.4826 MAD), dimensionless")
             for c in columns if c.endswith(("_percentile", "_robust_z"))]
    if "humanlike_distance" in columns:
        rows.append(("trajectory", "humanlike_distance", "-", "Mahalanobis distance of the robust z vector "
                     "(Ledoit-Wolf covariance of the human demonstrations' robust z vectors)"))
    rows += [("stroke", c, *STROKE_DICTIONARY[c]) for c in stroke_columns if c in STROKE_DICTIONARY]
    return pd.DataFrame(rows, columns=["table", "column", "unit", "definition"])


DISTANCE_FEATURES = ("duration_s", "path_length_mm", "mean_speed_mm_s", "peak_speed_mm_s", "speed_peaks_per_stroke",
                     "ldlj", "sparc", "force_mean_n", "force_cv", "force_speed_r")


def humanlike_distance(generated: pd.DataFrame, human: pd.DataFrame,
                       features: tuple[str, ...] = DISTANCE_FEATURES) -> pd.DataFrame:
    """Where each generated trajectory lies among the human demonstrations of its character.

    For every feature: the percentile (0-100, ties counted half) and the robust z-score
    ``(value - median) / (1.4826 MAD)`` among that character's demonstrations; combined as
    the Mahalanobis distance of the robust z vector, with the covariance of the humans'
    own robust z vectors shrunk by Ledoit-Wolf (about 60 demonstrations for 10 features).
    The power law is left out of the distance: it is NaN for round letters.

    >>> import hlstudy as hl
    >>> human = hl.trajectory_features(hl.load_demonstrations(characters=["C_Lowercase"]))
    >>> generated = hl.trajectory_features(hl.load_generated(characters=["C_Lowercase"]))
    >>> humanlike_distance(generated, human)["humanlike_distance"].round(2).tolist()
    [2.71]
    """
    from scipy.stats import percentileofscore
    from sklearn.covariance import LedoitWolf

    rows = []
    for char_id, gen in generated.groupby("char_id", observed=True, sort=True):
        demos = human.loc[human["char_id"] == char_id, list(features)].astype(float)
        value = gen.iloc[0]
        median = demos.median()
        mad = 1.4826 * (demos - median).abs().median()
        mad = mad.where(mad > 0, demos.std(ddof=1))
        z_gen = (value[list(features)].astype(float) - median) / mad
        row = {"char_id": char_id}
        for f in features:
            # A NaN feature (a still or constant-speed profile) has no place among the humans'.
            known = np.isfinite(float(value[f])) and demos[f].notna().any()
            row[f"{f}_percentile"] = (float(percentileofscore(demos[f].dropna(), value[f], kind="mean")) if known
                                      else float("nan"))
            row[f"{f}_robust_z"] = float(z_gen[f]) if known else float("nan")
        z_demos = ((demos - median) / mad).dropna()
        cov = LedoitWolf().fit(z_demos.to_numpy()).covariance_
        diff = z_gen.to_numpy()
        row["humanlike_distance"] = float(np.sqrt(diff @ np.linalg.solve(cov, diff))) if np.isfinite(diff).all() \
            else float("nan")
        rows.append(row)
    out = pd.DataFrame(rows)
    out["char_id"] = char_id_categorical(out["char_id"].astype(str))
    return out


def generated_feature_table(generated: pd.DataFrame, human_features: pd.DataFrame,
                            window_s: float = DEFAULT_WINDOW_S) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Features of the generated trajectories joined with their distance to the human ones."""
    traj, strokes = feature_tables(generated, window_s)
    return traj.merge(humanlike_distance(traj, human_features), on="char_id", how="left"), strokes


def powerlaw_summary(features: dict[str, pd.DataFrame], window_s: float = DEFAULT_WINDOW_S) -> dict:
    """Median power-law beta and R^2 of each feature table beside the noise baselines."""
    from hlstudy.kinematics.powerlaw import noise_baseline

    data = {kind: {"beta_median": float(t["powerlaw_beta"].median()), "r2_median": float(t["powerlaw_r2"].median()),
                   "n_fitted": int(t["powerlaw_beta"].notna().sum()), "n_trajectories": int(len(t))}
            for kind, t in features.items()}
    return {"data": data, "noise": [noise_baseline(kind, window_s=window_s) for kind in ("random_walk", "white")]}
