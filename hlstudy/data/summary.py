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

# Values printed in the paper (Tables I and II, and the text beside them).
PAPER_TABLE_1 = {
    "duration_s": {"mean": 2.802, "std": 1.543, "min": 0.302, "max": 14.674},
    "data_points": {"mean": 95.5, "std": 49.5, "min": 13, "max": 360},
    "force_n": {"mean": 1.268, "std": 0.572, "min": 0.100, "max": 5.380},
    "path_length_mm": {"mean": 65.31, "std": 20.38, "min": 19.91, "max": 128.45},
}
PAPER_TABLE_1_TEXT = {
    "n_trajectories": 3142, "n_participants": 22, "per_character_mean": 60.4,
    "workspace_x_min": 3.53, "workspace_x_max": 36.11,
    "workspace_y_min": 0.00, "workspace_y_max": 37.03,
}
PAPER_TABLE_2 = {
    "duration_s": {"mean": 2.702, "std": 0.744, "min": 1.030, "max": 4.390},
    "data_points": {"mean": 271.0, "std": 74.4, "min": 104, "max": 440},
    "force_n": {"mean": 1.084, "std": 0.257, "min": 0.000, "max": 1.868},
    "path_length_mm": {"mean": 63.87, "std": 19.09, "min": 23.77, "max": 113.60},
    "contact_activation": {"mean": 0.864, "std": 0.159},
}
# Printed decimals per metric: (mean, std, min, max).
DECIMALS = {
    "duration_s": (3, 3, 3, 3),
    "data_points": (1, 1, 0, 0),
    "force_n": (3, 3, 3, 3),
    "path_length_mm": (2, 2, 2, 2),
    "contact_activation": (3, 3, None, None),
}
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


def _printed_decimals(metric: str, stat: str) -> int:
    if metric in DECIMALS:
        return DECIMALS[metric][STATS.index(stat)]
    return 2 if metric.startswith("workspace") else (1 if metric == "per_character_mean" else 0)


def comparison_frame(summary: dict, paper: dict, extra_paper: dict | None = None) -> pd.DataFrame:
    """Paper vs. these files: metric, statistic, value, paper, difference, match.

    ``match`` is True when the value rounded to the paper's printed decimals equals the
    printed value.
    """
    rows = []
    for metric, stats in paper.items():
        for stat, printed in stats.items():
            value = summary[metric][stat]
            rows.append((metric, stat, value, printed, _printed_decimals(metric, stat)))
    for key, printed in (extra_paper or {}).items():
        if key.startswith("workspace_"):
            axis, end = key.split("_")[1:]
            value = summary["workspace_mm"][axis][0 if end == "min" else 1]
            rows.append(("workspace_mm", f"{axis}_{end}", value, printed, 2))
        else:
            rows.append((key, "value", summary[key], printed, _printed_decimals(key, "")))
    frame = pd.DataFrame(rows, columns=["metric", "statistic", "value", "paper", "decimals"])
    frame["difference"] = frame["value"] - frame["paper"]
    frame["match"] = [
        round(v, d) == round(p, d) for v, p, d in zip(frame["value"], frame["paper"],
                                                      frame["decimals"], strict=True)
    ]
    return frame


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


def paper_comparisons(summaries: dict) -> dict[str, pd.DataFrame]:
    """Tables I and II beside the values the paper prints: :func:`comparison_frame` of each.

    >>> import hlstudy as hl
    >>> frames = hl.paper_comparisons(hl.dataset_summaries(hl.load_demonstrations(), hl.load_generated()))
    >>> {name: f"{int(f['match'].sum())} of {len(f)}" for name, f in frames.items()}
    {'table1': '23 of 23', 'table2': '13 of 18'}
    """
    return {"table1": comparison_frame(summaries["table1"], PAPER_TABLE_1, PAPER_TABLE_1_TEXT),
            "table2": comparison_frame(summaries["table2"], PAPER_TABLE_2)}
