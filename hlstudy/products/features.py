"""Kinematic and force features of the trajectories as tables (``hlstudy features`` and the
report's ``features`` step), with their column dictionary and the power-law baseline."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from hlstudy.kinematics.derivatives import DEFAULT_WINDOW_S
from hlstudy.kinematics.features import dictionary_frame, feature_tables, generated_feature_table, powerlaw_summary
from hlstudy.outputs import OutputFolder

FeatureTables = dict[str, tuple[pd.DataFrame, pd.DataFrame]]  # kind -> (per trajectory, per stroke)


def compute_features(demonstrations: pd.DataFrame, generated: pd.DataFrame | None,
                     window_s: float = DEFAULT_WINDOW_S, human: tuple[pd.DataFrame, pd.DataFrame] | None = None,
                     include_human: bool = True) -> FeatureTables:
    """``{"generated": ..., "human": ...}`` feature tables (trajectory, stroke).

    The generated table carries the distance to the human demonstrations, so the human
    features are computed in either case (or taken from ``human``).
    """
    human = human or feature_tables(demonstrations, window_s)
    tables: FeatureTables = {}
    if generated is not None:
        tables["generated"] = generated_feature_table(generated, human[0], window_s)
    if include_human:
        tables["human"] = human
    return tables


def write_feature_tables(tables: FeatureTables, folder: OutputFolder,
                         window_s: float = DEFAULT_WINDOW_S) -> tuple[list[Path], dict]:
    """Write ``features_<kind>.csv``, ``features_<kind>_strokes.csv``, ``features_dictionary.csv``
    and ``powerlaw_baseline.json``; returns the files and the baseline summary."""
    written: list[Path] = []
    columns: list[str] = []
    stroke_columns: list[str] = []
    for kind, (traj, strokes) in tables.items():
        for name, frame in ((f"features_{kind}.csv", traj), (f"features_{kind}_strokes.csv", strokes)):
            written.append(folder.write_csv(name, frame, index=False, float_format="%.10g"))
        columns += [c for c in traj.columns if c not in columns]
        stroke_columns += [c for c in strokes.columns if c not in stroke_columns]
    written.append(folder.write_csv("features_dictionary.csv", dictionary_frame(columns, stroke_columns), index=False))
    baseline = powerlaw_summary({k: v[0] for k, v in tables.items()}, window_s)
    written.append(folder.write_json("powerlaw_baseline.json", baseline))
    return written, baseline
