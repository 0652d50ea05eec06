"""Step ``figures``: the paper's figures (Fig. 3-6), the Likert bars and the scores per case,
and ``FIGURES``, the registry behind ``hlstudy figure NAME``.

The drawing functions (:mod:`hlstudy.figures`) are pure: frames in, a matplotlib figure
out.  The registry entries here are the I/O edge: they load what a figure needs from a
project's folders (and retrain the learner for Fig. 4) and name the files.
"""

from __future__ import annotations

from pathlib import Path

from hlstudy.outputs import OutputFolder
from hlstudy.parallel import default_jobs, map_in_order
from hlstudy.paths import ProjectPaths
from hlstudy.products.figures import FIGURES, FigureRequest, render_figure
from hlstudy.report.context import ReportContext, Step, StepOutput, all_inputs


def _render(job: tuple[str, ProjectPaths, OutputFolder, FigureRequest]) -> list[Path]:
    return render_figure(*job)


def run(ctx: ReportContext) -> StepOutput:
    """Every registered figure for the selected cohorts (the Likert bars only with a questionnaire),
    drawn in worker processes (a figure's bytes do not depend on where it is drawn; the output
    folder's manifest is kept under a lock across processes)."""
    study = ctx.study()
    request = FigureRequest(cohorts=list(study.cohorts), allow_mixed=ctx.selection.allow_mixed)
    notes, jobs = [], []
    for name, spec in FIGURES.items():
        if spec.needs_questionnaire and not len(study.likert):
            notes.append(f"figure {name!r} skipped: no questionnaire in {', '.join(study.cohorts)}")
            continue
        jobs.append((name, ctx.paths, ctx.folder, request))
    written = [path for files in map_in_order(_render, jobs, default_jobs()) for path in files]
    return StepOutput(written, notes)


STEP = Step("figures", "the paper's figures (Fig. 3-6), Likert bars and scores per case", run, all_inputs,
            side=True)
