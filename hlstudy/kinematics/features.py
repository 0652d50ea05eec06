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
from functools import partial

import numpy as np
import pandas as pd

from hlstudy.characters import char_id_categorical
from hlstudy.data.demonstrations import TRAJECTORY_KEYS, continuous_time
from hlstudy.kinematics.derivatives import DEFAULT_WINDOW_S, stroke_kinematics
from hlstudy.kinematics.peaks import count_prominent_peaks_many
from hlstudy.kinematics.powerlaw import PowerLawFit, curvature, fit_power_law, usable_samples
from hlstudy.kinematics.smoothness import ldlj, sparc
from hlstudy.kinematics.strokes import contact_stroke_index, human_stroke_index
from hlstudy.parallel import map_in_order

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


def _weighted(values: list[float], weights: list[float]) -> float:
    v, w = np.asarray(values, float), np.asarray(weights, float)
    ok = np.isfinite(v)
    return float(np.sum(v[ok] * w[ok]) / np.sum(w[ok])) if ok.any() and w[ok].sum() > 0 else float("nan")


def _pearson(a: np.ndarray, b: np.ndarray) -> float:
    """``np.corrcoef(a, b)[0, 1]`` by the same operations, without its per-call overhead
    (a third of the feature table's time on 3,142 trajectories)."""
    both = np.vstack([a, b])
    both -= both.mean(axis=1)[:, None]
    cov = np.dot(both, both.T.conj())
    cov *= np.true_divide(1, both.shape[1] - 1)
    sd = np.sqrt(np.diag(cov))
    return float(np.clip(cov[0, 1] / sd[0] / sd[1], -1, 1))


def _is_still(x: np.ndarray, y: np.ndarray) -> bool:
    # A hair above one pixel, so that a 0.077 mm step read back from the CSV still counts.
    return bool(np.ptp(x) <= STILL_EXTENT_MM + 1e-9 and np.ptp(y) <= STILL_EXTENT_MM + 1e-9)


def _stroke_row(s: int, duration: float, path: float) -> dict:
    return {"stroke": int(s), "duration_s": duration, "path_length_mm": path, "n_samples_100hz": 0,
            "still": False, "peak_speed_mm_s": np.nan, "speed_peaks": 0, "ldlj": np.nan, "sparc": np.nan,
            "smoothness_reason": TOO_SHORT, "powerlaw_beta": np.nan, "powerlaw_k": np.nan, "powerlaw_r2": np.nan,
            "powerlaw_ci_low": np.nan, "powerlaw_ci_high": np.nan, "powerlaw_n": 0, "powerlaw_reason": TOO_SHORT}


def _smoothness_reason(rows: list[dict]) -> str:
    """Why a trajectory's duration-weighted smoothness is NaN (empty when it is not)."""
    if any(np.isfinite(r["ldlj"]) or np.isfinite(r["sparc"]) for r in rows):
        return ""
    reasons = sorted({r["smoothness_reason"] for r in rows if r["smoothness_reason"]})
    return "; ".join(reasons) or "no stroke could be filtered"


def _one_trajectory(t: np.ndarray, x: np.ndarray, y: np.ndarray, f: np.ndarray, stroke: np.ndarray,
                    uniform: bool, window_s: float) -> tuple[dict, list[dict], list[tuple[int, np.ndarray]]]:
    """(features, stroke rows, (row, speed) of each filtered stroke): the speed peaks are
    counted by :func:`_compute_chunk`, for all the chunk's strokes at once."""
    steps = np.hypot(np.diff(x), np.diff(y))
    within = (stroke[1:] == stroke[:-1]) & (stroke[1:] >= 0)
    rows: list[dict] = []
    pooled_v, pooled_c, force_all, speed_all = [], [], [], []
    peak_speed = 0.0
    speeds: list[tuple[int, np.ndarray]] = []
    down_time = 0.0
    for s in np.unique(stroke[stroke >= 0]):
        idx = np.flatnonzero(stroke == s)
        duration = float(t[idx[-1]] - t[idx[0]])
        down_time += duration
        row = _stroke_row(s, duration, float(steps[idx[:-1]].sum()) if idx.size > 1 else 0.0)
        rows.append(row)
        if _is_still(x[idx], y[idx]):
            row.update(still=True, smoothness_reason=STILL, powerlaw_reason=STILL)
            continue
        kin = stroke_kinematics(t[idx], x[idx], y[idx], f[idx], window_s=window_s, uniform=uniform) \
            if idx.size > 1 else None
        if kin is None:
            continue
        speed = kin.speed
        curv = curvature(kin.vx, kin.vy, kin.ax, kin.ay)
        keep = usable_samples(speed, curv, kin.fs)
        fit = fit_power_law(speed[keep], curv[keep])
        stroke_ldlj = ldlj(speed, kin.fs)
        row.update(n_samples_100hz=int(speed.size), peak_speed_mm_s=float(speed.max()),
                   ldlj=stroke_ldlj, sparc=sparc(speed, kin.fs),
                   smoothness_reason="" if np.isfinite(stroke_ldlj) else CONSTANT_SPEED, powerlaw_beta=fit.beta,
                   powerlaw_k=fit.k, powerlaw_r2=fit.r2, powerlaw_ci_low=fit.ci95[0], powerlaw_ci_high=fit.ci95[1],
                   powerlaw_n=fit.n, powerlaw_reason=fit.reason)
        pooled_v.append(speed[keep])
        pooled_c.append(curv[keep])
        force_all.append(kin.force)
        speed_all.append(speed)
        peak_speed = max(peak_speed, float(speed.max()))
        speeds.append((len(rows) - 1, speed))
    n_strokes = len(rows)
    n_still = sum(r["still"] for r in rows)
    if pooled_v:
        pooled = fit_power_law(np.concatenate(pooled_v), np.concatenate(pooled_c))
    else:
        pooled = PowerLawFit.unusable(0, STILL if n_still == n_strokes and n_strokes else TOO_SHORT)
    down = stroke >= 0
    force = f[down]
    duration = float(t[-1] - t[0])
    path_down = float(steps[within].sum())
    fs_, ss_ = (np.concatenate(force_all), np.concatenate(speed_all)) if force_all else (np.zeros(0),) * 2
    r = _pearson(fs_, ss_) if fs_.size > 2 and np.std(fs_) > 0 and np.std(ss_) > 0 else np.nan
    mean_force = float(force.mean()) if force.size else np.nan
    sd_force = float(force.std(ddof=1)) if force.size > 1 else np.nan
    weights = [row["duration_s"] for row in rows]
    features = {
        "duration_s": duration,
        "n_strokes": n_strokes,
        "n_still_strokes": n_still,
        "path_length_mm": path_down,
        "path_length_with_lifts_mm": float(steps.sum()),
        "contact_share": float(down.mean()) if uniform else (down_time / duration if duration > 0 else np.nan),
        "mean_speed_mm_s": path_down / down_time if down_time > 0 else np.nan,
        "peak_speed_mm_s": peak_speed if speed_all else np.nan,
        "speed_peaks_per_stroke": np.nan,  # counted with the chunk's other strokes (_compute_chunk)
        "ldlj": _weighted([row["ldlj"] for row in rows], weights),
        "sparc": _weighted([row["sparc"] for row in rows], weights),
        "smoothness_reason": _smoothness_reason(rows),
        "powerlaw_beta": pooled.beta, "powerlaw_k": pooled.k, "powerlaw_r2": pooled.r2,
        "powerlaw_ci_low": pooled.ci95[0], "powerlaw_ci_high": pooled.ci95[1],
        "powerlaw_n": pooled.n, "powerlaw_reason": pooled.reason,
        "force_mean_n": mean_force,
        "force_var_n2": sd_force ** 2,
        "force_cv": sd_force / mean_force if mean_force else np.nan,
        "force_speed_r": r,
    }
    return features, rows, speeds


def _trajectories(frame: pd.DataFrame) -> Iterable[tuple[tuple, dict[str, np.ndarray], bool]]:
    """(key, arrays, uniform) per trajectory of a human or generated frame."""
    generated = "contact" in frame.columns
    keys = ["char_id"] if generated else TRAJECTORY_KEYS
    t_all = frame["t_s"].to_numpy(float) if generated else continuous_time(frame).to_numpy(float)
    cols = {c: frame[c].to_numpy() for c in ("x_mm", "y_mm", "force_n")}
    contact = frame["contact"].to_numpy(bool) if generated else None
    for key, rows in frame.groupby(keys, observed=True, sort=True).indices.items():
        key = key if isinstance(key, tuple) else (key,)
        x, y, f = (cols[c][rows].astype(float) for c in ("x_mm", "y_mm", "force_n"))
        stroke = contact_stroke_index(contact[rows]) if generated else human_stroke_index(x, y, f)
        yield key, {"t": t_all[rows], "x": x, "y": y, "f": f, "stroke": stroke}, generated


def _compute_chunk(items: list, window_s: float) -> list[tuple[dict, list[dict]]]:
    """(features, stroke rows) of each (key, arrays, uniform) trajectory, in order."""
    computed = [_one_trajectory(a["t"], a["x"], a["y"], a["f"], a["stroke"], uniform, window_s)
                for _, a, uniform in items]
    speeds = [speed for _, _, pending in computed for _, speed in pending]
    limits = np.array([SPEED_PEAK_PROMINENCE * speed.max() for speed in speeds])
    counts = iter(count_prominent_peaks_many(speeds, limits).tolist())
    for features, rows, pending in computed:
        total = 0
        for index, _ in pending:
            rows[index]["speed_peaks"] = next(counts)
            total += rows[index]["speed_peaks"]
        n_moving = sum(not row["still"] for row in rows)
        features["speed_peaks_per_stroke"] = total / n_moving if n_moving else np.nan
    return [(features, rows) for features, rows, _ in computed]


def feature_tables(frame: pd.DataFrame, window_s: float = DEFAULT_WINDOW_S,
                   progress: bool = False, jobs: int = 1) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(per-trajectory features, per-stroke features) of a tidy human or generated frame.

    ``jobs`` > 1 computes the trajectories in that many worker processes (the same tables:
    every trajectory is computed on its own, and the rows keep their order).

    >>> import hlstudy as hl
    >>> traj, strokes = feature_tables(hl.load_generated())
    >>> traj.shape[0], strokes.shape[0]
    (52, 79)
    """
    generated = "contact" in frame.columns
    key_names = ["char_id"] if generated else TRAJECTORY_KEYS
    for column in ("t_s", "x_mm", "y_mm", "force_n"):
        if column not in frame.columns:
            raise ValueError(f"the frame has no {column!r} column (a tidy demonstration or generated frame)")
        values = pd.to_numeric(frame[column], errors="coerce").to_numpy(dtype=float)
        if not np.isfinite(values).all():
            row = int(np.flatnonzero(~np.isfinite(values))[0])
            raise ValueError(f"column {column!r} is NaN or not a number at row {row} (of the frame)")
    items = list(_trajectories(frame))
    if jobs > 1 and len(items) > 1:
        # The trajectories (cut from the whole frame, so their clocks are the same numbers)
        # go to the workers in chunks; each is computed on its own, the order is kept.
        size = -(-len(items) // (4 * jobs))
        chunks = [items[i:i + size] for i in range(0, len(items), size)]
        computed = [r for part in map_in_order(partial(_compute_chunk, window_s=window_s), chunks, jobs,
                                               "features" if progress else None) for r in part]
    elif progress:
        from tqdm.auto import tqdm

        computed = _compute_chunk(tqdm(items, desc="features", unit="traj"), window_s)
    else:
        computed = _compute_chunk(items, window_s)
    traj_rows, stroke_rows = [], []
    for (key, _, _), (features, strokes) in zip(items, computed, strict=True):
        ids = dict(zip(key_names, key, strict=True))
        traj_rows.append({**ids, **features})
        stroke_rows += [{**ids, **row} for row in strokes]
    traj = pd.DataFrame(traj_rows)
    strokes = pd.DataFrame(stroke_rows, columns=[*key_names, *STROKE_COLUMNS])
    for table in (traj, strokes):
        table["char_id"] = char_id_categorical(table["char_id"].astype(str))
    return traj, strokes


def trajectory_features(frame: pd.DataFrame, *, reference: pd.DataFrame | None = None,
                        window_s: float = DEFAULT_WINDOW_S, progress: bool = False) -> pd.DataFrame:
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
    progress : bool
        Show a progress bar.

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
    table = feature_tables(frame, window_s, progress)[0]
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
