"""Step 5 of the learner: the robot-ready 100 Hz trajectory and its CSV files.

As in the authors' ``Robot_Learning_Code.m`` (Sections 5-7): per stroke, the regressed
``t_norm`` is made monotone (running maximum) and scaled by the average duration; repeated
time stamps are dropped (first kept); the stroke is linearly interpolated onto the 10 ms
grid points inside its time span (force clipped at 0, ``contact`` Yes); between strokes a
straight pen-up segment (force 0, ``contact`` No) runs in 10 ms steps from the end of one
stroke to the start of the next; the clock is shifted to start at 0.  The CSV has exactly
the published columns ``Character,x (mm),y (mm),Force (N),Time (s),Contact (Yes/No)`` with
4 decimals (3 for time).

The side file ``gmr_sd/RL_<id>_gmr_sd.csv`` (a subfolder, so the output folder holds exactly
the 52 trajectory files the loaders expect) holds the GMR standard deviations of x, y and force
at every output row (linearly interpolated like the means; empty on pen-up rows): the
confidence tube the trajectory figure draws.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from hlstudy.data.generated import GENERATED_COLUMNS

DT_S = 0.01
EPS_GRID = 1e-9  # a time stamp within 1e-9 of a grid point counts as on it


@dataclass(frozen=True)
class StrokeRegression:
    """GMR output of one stroke: columns x, y, force, t_norm (n, 4) and their SDs (n, 3)."""

    mean: np.ndarray
    sd: np.ndarray


def _monotone_absolute(stroke: StrokeRegression, avg_duration_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.maximum.accumulate(stroke.mean[:, 3]) * avg_duration_s
    t, first = np.unique(t, return_index=True)  # monotone, so sorted unique = first occurrences
    return t, stroke.mean[first, :3], stroke.sd[first]


def assemble_trajectory(strokes: list[StrokeRegression], avg_duration_s: float, dt_s: float = DT_S) -> pd.DataFrame:
    """The output trajectory: t_s, x_mm, y_mm, force_n, contact, x_sd_mm, y_sd_mm, force_sd_n.

    >>> s = StrokeRegression(np.column_stack([np.linspace(0, 1, 5), np.zeros(5), np.ones(5),
    ...                                       np.linspace(0, 1, 5)]), np.zeros((5, 3)))
    >>> assemble_trajectory([s], 0.04)["t_s"].round(3).tolist()
    [0.0, 0.01, 0.02, 0.03, 0.04]
    """
    parts = []
    prepared = [_monotone_absolute(s, avg_duration_s) for s in strokes]
    for i, (t, values, sd) in enumerate(prepared):
        start = np.ceil(t[0] / dt_s - EPS_GRID) * dt_s
        end = np.floor(t[-1] / dt_s + EPS_GRID) * dt_s
        grid = np.arange(round((end - start) / dt_s) + 1) * dt_s + start if end >= start else np.array([t[0]])
        columns = [np.interp(grid, t, values[:, j]) if len(t) > 1 else np.full(grid.size, values[0, j])
                   for j in range(3)]
        sds = [np.interp(grid, t, sd[:, j]) if len(t) > 1 else np.full(grid.size, sd[0, j]) for j in range(3)]
        parts.append(pd.DataFrame({"t_s": grid, "x_mm": columns[0], "y_mm": columns[1],
                                   "force_n": np.maximum(columns[2], 0.0), "contact": True,
                                   "x_sd_mm": sds[0], "y_sd_mm": sds[1], "force_sd_n": sds[2]}))
        if i + 1 < len(prepared):
            t_next, values_next, _ = prepared[i + 1]
            lift_start, lift_end = t[-1], t_next[0]
            if lift_end <= lift_start:
                lift_end = lift_start + dt_s
            steps = np.arange(1, int(np.floor((lift_end - lift_start) / dt_s + EPS_GRID)) + 1)
            lift = lift_start + steps * dt_s if steps.size else np.array([lift_end])
            # The next stroke starts at lift_end: a pen-up row there would duplicate its first row.
            if lift.size > 1:
                lift = lift[lift < lift_end - EPS_GRID]
            frac = (lift - lift_start) / (lift_end - lift_start)
            if lift.size == 1:
                frac = np.array([0.5])
            parts.append(pd.DataFrame({
                "t_s": lift,
                "x_mm": values[-1, 0] + frac * (values_next[0, 0] - values[-1, 0]),
                "y_mm": values[-1, 1] + frac * (values_next[0, 1] - values[-1, 1]),
                "force_n": 0.0, "contact": False, "x_sd_mm": np.nan, "y_sd_mm": np.nan, "force_sd_n": np.nan}))
    out = pd.concat(parts, ignore_index=True)
    out["t_s"] = out["t_s"] - out["t_s"].iloc[0]
    out = out.sort_values("t_s", kind="stable")
    out = out[~out["t_s"].round(9).duplicated(keep="first")].reset_index(drop=True)
    return out


def trajectory_csv(char_id: str, trajectory: pd.DataFrame) -> str:
    """The trajectory in the published CSV format (header + one line per 10 ms row).

    >>> df = pd.DataFrame({"t_s": [0.0], "x_mm": [1.0], "y_mm": [2.0], "force_n": [0.5], "contact": [True]})
    >>> trajectory_csv("A_Uppercase", df).splitlines()[1]
    'A_Uppercase,1.0000,2.0000,0.5000,0.000,Yes'
    """
    lines = [",".join(GENERATED_COLUMNS)]
    for t, x, y, f, c in trajectory[["t_s", "x_mm", "y_mm", "force_n", "contact"]].itertuples(index=False):
        # "%.4f" of -0.0 would print "-0.0000"; the published files never do.
        lines.append(f"{char_id},{x + 0.0:.4f},{y + 0.0:.4f},{f + 0.0:.4f},{t + 0.0:.3f},{'Yes' if c else 'No'}")
    return "\n".join(lines) + "\n"
