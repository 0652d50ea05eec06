"""Tables I and II of the paper: summary statistics of the human and generated datasets.

Definitions (they reproduce the paper's Table I to the printed digit, and are what the
authors' own analysis script does):

* trajectory: one (participant, repetition) of one character file (generated: one file);
  every row is used.
* duration = max(t - min(t)); data points = rows.
* force: mean and std of the per-trajectory mean force; min and max over all samples
  (generated files: pen-up rows have force 0 and are included).
* path length: sum of distances between consecutive raw samples, pen-lift jumps (and the
  generated files' straight pen-up segments) included.
* std with ddof = 1; workspace = min/max of x and y over all samples.
* contact activation (generated): share of rows with contact, per trajectory.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

LABELS = {
    "duration_s": "Duration (s)",
    "data_points": "Data points",
    "force_n": "Force (N)",
    "path_length_mm": "Path length (mm)",
    "contact_activation": "Mean contact activation",
}
STATS = ("mean", "std", "min", "max")


def per_trajectory(frame: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """One row per trajectory: duration_s, data_points, force_mean_n, path_length_mm
    (and contact_share when the frame has a ``contact`` column).  Each trajectory's rows
    must be contiguous and in time order, as both loaders give them.

    >>> df = pd.DataFrame({"k": [1, 1, 1], "t_s": [0, .5, 1], "x_mm": [0, 3, 3],
    ...                    "y_mm": [0, 4, 4], "force_n": [1, 2, 3]})
    >>> per_trajectory(df, ["k"]).iloc[0].tolist()
    [1.0, 3.0, 2.0, 5.0]
    """
    grouped = frame.groupby(keys, observed=True, sort=True)
    first = grouped.cumcount().to_numpy() == 0
    step = np.hypot(np.diff(frame["x_mm"].to_numpy(), prepend=np.nan),
                    np.diff(frame["y_mm"].to_numpy(), prepend=np.nan))
    step[first] = 0.0
    out = pd.DataFrame(
        {
            "duration_s": grouped["t_s"].max() - grouped["t_s"].min(),
            "data_points": grouped.size().astype(float),
            "force_mean_n": grouped["force_n"].mean(),
            "path_length_mm": pd.Series(step, index=frame.index).groupby(
                [frame[k] for k in keys], observed=True, sort=True).sum(),
        }
    )
    if "contact" in frame.columns:
        out["contact_share"] = grouped["contact"].mean()
    return out


def _describe(values: pd.Series) -> dict[str, float]:
    return {"mean": float(values.mean()), "std": float(values.std(ddof=1)),
            "min": float(values.min()), "max": float(values.max())}


def _metrics(frame: pd.DataFrame, traj: pd.DataFrame) -> dict[str, dict[str, float]]:
    force = _describe(traj["force_mean_n"])
    force["min"], force["max"] = float(frame["force_n"].min()), float(frame["force_n"].max())
    return {
        "duration_s": _describe(traj["duration_s"]),
        "data_points": _describe(traj["data_points"]),
        "force_n": force,
        "path_length_mm": _describe(traj["path_length_mm"]),
    }


def table_1_summary(demonstrations: pd.DataFrame) -> dict:
    """Table I (human demonstrations) as the ``hlstudy tables --json`` ``table1`` object.

    >>> import hlstudy as hl
    >>> table_1_summary(hl.load_demonstrations())["n_trajectories"]
    3142
    """
    keys = ["char_id", "participant", "repetition"]
    traj = per_trajectory(demonstrations, keys)
    per_char = traj.groupby(level="char_id", observed=True).size()
    return {
        "n_trajectories": int(len(traj)),
        "n_participants": int(demonstrations["participant"].nunique()),
        "per_character_mean": float(per_char.mean()),
        **_metrics(demonstrations, traj),
        "workspace_mm": {
            "x": [float(demonstrations["x_mm"].min()), float(demonstrations["x_mm"].max())],
            "y": [float(demonstrations["y_mm"].min()), float(demonstrations["y_mm"].max())],
        },
    }


def table_2_summary(generated: pd.DataFrame) -> dict:
    """Table II (generated trajectories) as the ``hlstudy tables --json`` ``table2`` object.

    >>> import hlstudy as hl
    >>> table_2_summary(hl.load_generated())["n_trajectories"]
    52
    """
    traj = per_trajectory(generated, ["char_id"])
    share = traj["contact_share"]
    return {
        "n_trajectories": int(len(traj)),
        **_metrics(generated, traj),
        "contact_activation": {"mean": float(share.mean()), "std": float(share.std(ddof=1))},
    }


def dataset_summaries(demonstrations: pd.DataFrame, generated: pd.DataFrame) -> dict:
    """Tables I and II: ``{"table1": ..., "table2": ...}`` (unrounded floats).

    Parameters
    ----------
    demonstrations, generated : DataFrame
        The tidy human and generated frames (:func:`hlstudy.load_demonstrations`,
        :func:`hlstudy.load_generated`).

    Returns
    -------
    dict
        :func:`table_1_summary` and :func:`table_2_summary`.

    Examples
    --------
    >>> import hlstudy as hl
    >>> s = hl.dataset_summaries(hl.load_demonstrations(), hl.load_generated())
    >>> s["table1"]["n_trajectories"], round(s["table2"]["duration_s"]["mean"], 3)
    (3142, 2.702)
    """
    return {"table1": table_1_summary(demonstrations), "table2": table_2_summary(generated)}
