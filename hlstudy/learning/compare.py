"""How close a retrained trajectory set is to the published one.

Per character: stroke counts, durations and row counts of both, and the mean and maximum
absolute difference of x, y and force after interpolating the retrained trajectory
(linearly, in time) onto the published time stamps; beyond the retrained trajectory's end
its last sample is held.  The reference spread is the authors' own code rerun with another
seed: median mean |dx| about 0.3 mm, |dy| 0.45 mm, |dF| 0.03 N (REFERENCES.md).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from hlstudy.kinematics.strokes import contact_stroke_index

AUTHORS_SEED_SPREAD = {"dx_mean_mm": 0.30, "dy_mean_mm": 0.45, "dforce_mean_n": 0.03}


def _n_strokes(contact: np.ndarray) -> int:
    return int(contact_stroke_index(contact).max()) + 1 if np.any(contact) else 0


def compare_trajectory(retrained: pd.DataFrame, published: pd.DataFrame) -> dict[str, float]:
    """The comparison of one character (both frames: t_s, x_mm, y_mm, force_n, contact).

    >>> a = pd.DataFrame({"t_s": [0, .01], "x_mm": [0, 1.], "y_mm": [0, 0.], "force_n": [1, 1.], "contact": True})
    >>> compare_trajectory(a, a.assign(x_mm=[0.5, 1.5]))["dx_mean_mm"]
    0.5
    """
    t = published["t_s"].to_numpy(float)
    row: dict[str, float] = {
        "strokes_retrained": _n_strokes(retrained["contact"].to_numpy(bool)),
        "strokes_published": _n_strokes(published["contact"].to_numpy(bool)),
        "duration_retrained_s": float(retrained["t_s"].iloc[-1]),
        "duration_published_s": float(t[-1]),
        "rows_retrained": int(len(retrained)),
        "rows_published": int(len(published)),
    }
    for column, name in (("x_mm", "dx"), ("y_mm", "dy"), ("force_n", "dforce")):
        diff = np.abs(np.interp(t, retrained["t_s"].to_numpy(float), retrained[column].to_numpy(float))
                      - published[column].to_numpy(float))
        unit = "n" if column == "force_n" else "mm"
        row[f"{name}_mean_{unit}"] = float(diff.mean())
        row[f"{name}_max_{unit}"] = float(diff.max())
    return row


def compare_sets(retrained: pd.DataFrame, published: pd.DataFrame) -> pd.DataFrame:
    """One comparison row per character present in both tidy generated frames."""
    rows = []
    for char_id, pub in published.groupby("char_id", observed=True, sort=True):
        mine = retrained[retrained["char_id"] == char_id]
        if len(mine):
            rows.append({"char_id": str(char_id), **compare_trajectory(mine, pub)})
    return pd.DataFrame(rows)


def comparison_summary(table: pd.DataFrame) -> dict:
    """Medians over characters, the worst character per measure, and stroke agreement."""
    medians = {c: float(table[c].median()) for c in ("dx_mean_mm", "dy_mean_mm", "dforce_mean_n")}
    worst = {c: {"char_id": str(table.loc[table[c].idxmax(), "char_id"]), "value": float(table[c].max())}
             for c in ("dx_mean_mm", "dy_mean_mm", "dforce_mean_n")}
    same = int((table["strokes_retrained"] == table["strokes_published"]).sum())
    return {"median": medians, "worst": worst, "same_stroke_count": same, "n_characters": int(len(table)),
            "authors_seed_spread": AUTHORS_SEED_SPREAD,
            "median_abs_duration_difference_s": float(
                (table["duration_retrained_s"] - table["duration_published_s"]).abs().median())}
