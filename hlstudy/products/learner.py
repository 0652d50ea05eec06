"""The retrained learner's trajectories as files in the published format, and their comparison
with the published set as tables (``hlstudy learn`` and the report's ``learner`` step)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from hlstudy.data.generated import GENERATED_PREFIX, load_generated
from hlstudy.learning import LearnedCharacter, learn_characters
from hlstudy.learning.compare import compare_sets, comparison_summary
from hlstudy.learning.export import trajectory_csv
from hlstudy.outputs import OutputFolder
from hlstudy.tables import Table, write_tables


def write_trajectory(char_id: str, trajectory: pd.DataFrame, out: OutputFolder | str | Path) -> list[Path]:
    """Write ``RL_<id>.csv`` (published format) and ``gmr_sd/RL_<id>_gmr_sd.csv`` (the GMR SDs)
    into ``out`` (a folder or an :class:`~hlstudy.outputs.OutputFolder`)."""
    folder = OutputFolder.of(out)
    main = folder.write_text(f"{GENERATED_PREFIX}{char_id}.csv", trajectory_csv(char_id, trajectory))
    side = folder.write_csv(f"gmr_sd/{GENERATED_PREFIX}{char_id}_gmr_sd.csv",
                            trajectory[["t_s", "x_sd_mm", "y_sd_mm", "force_sd_n"]], index=False, float_format="%.5f")
    return [main, side]


def write_learned(learned: list[LearnedCharacter], out: OutputFolder | str | Path) -> list[Path]:
    """Every learned trajectory (and its GMR SD side file) into ``out``."""
    folder = OutputFolder.of(out)
    return [path for item in learned for path in write_trajectory(item.char_id, item.trajectory, folder)]


def comparison_tables(table: pd.DataFrame, summary: dict, seconds: float | None = None) -> list:
    """The per-character comparison table with the medians and the worst cases as notes."""
    display = pd.DataFrame({
        "Character": table["char_id"],
        "Strokes (ours/pub.)": [f"{a}/{b}" for a, b in zip(table["strokes_retrained"], table["strokes_published"],
                                                           strict=True)],
        "Duration s (ours/pub.)": [f"{a:.2f}/{b:.2f}" for a, b in
                                   zip(table["duration_retrained_s"], table["duration_published_s"], strict=True)],
        "Rows (ours/pub.)": [f"{a}/{b}" for a, b in zip(table["rows_retrained"], table["rows_published"], strict=True)],
        "mean |dx| mm": table["dx_mean_mm"].map("{:.3f}".format),
        "mean |dy| mm": table["dy_mean_mm"].map("{:.3f}".format),
        "mean |dF| N": table["dforce_mean_n"].map("{:.3f}".format),
        "max |dx| mm": table["dx_max_mm"].map("{:.2f}".format),
        "max |dy| mm": table["dy_max_mm"].map("{:.2f}".format),
        "max |dF| N": table["dforce_max_n"].map("{:.2f}".format),
    })
    m, w = summary["median"], summary["worst"]
    notes = [f"Medians over {summary['n_characters']} characters: mean |dx| {m['dx_mean_mm']:.3f} mm, "
             f"|dy| {m['dy_mean_mm']:.3f} mm, |dF| {m['dforce_mean_n']:.3f} N (the authors' code with another "
             f"seed: 0.3 mm, 0.45 mm, 0.03 N). Worst: |dx| {w['dx_mean_mm']['char_id']} "
             f"{w['dx_mean_mm']['value']:.2f} mm, |dy| {w['dy_mean_mm']['char_id']} {w['dy_mean_mm']['value']:.2f} "
             f"mm, |dF| {w['dforce_mean_n']['char_id']} {w['dforce_mean_n']['value']:.3f} N. Same stroke count: "
             f"{summary['same_stroke_count']} of {summary['n_characters']}."]
    if seconds is not None:
        notes.append(f"Retraining took {seconds:.1f} s.")
    return [Table("learner_vs_published", "Retrained GMM+GMR trajectories against the published files",
                  table, display, False, tuple(notes))]


def retrain_and_compare(demonstrations: pd.DataFrame, published: pd.DataFrame, folder: OutputFolder, *,
                        jobs: int = 1, progress: bool = False) -> tuple[list[Path], dict]:
    """Retrain every character of ``demonstrations``, write the trajectories into
    ``folder/learned``, compare them with the ``published`` set (tables and ``learner.json``);
    returns the files and ``learner.json``'s payload."""
    learned = learn_characters(demonstrations, jobs=jobs, progress=progress)
    written = write_learned(learned, folder.subfolder("learned"))
    table = compare_sets(load_generated(folder.path / "learned"), published)
    summary = comparison_summary(table)
    written += write_tables(comparison_tables(table, summary), folder)
    payload = {"summary": summary, "choices": [item.to_dict() for item in learned]}
    written.append(folder.write_json("learner.json", payload))
    return written, payload
