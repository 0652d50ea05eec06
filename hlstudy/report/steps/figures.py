"""Step ``figures``: the paper's figures (Fig. 3-6), the Likert bars and the scores per case,
and ``FIGURES``, the registry behind ``hlstudy figure NAME``.

The drawing functions (:mod:`hlstudy.figures`) are pure: frames in, a matplotlib figure
out.  The registry entries here are the I/O edge: they load what a figure needs from a
project's folders (and retrain the learner for Fig. 4) and name the files.
"""

from __future__ import annotations

from pathlib import Path

from hlstudy.products.figures import FIGURES, FigureRequest, render_figure
from hlstudy.report.context import ReportContext, Step, StepOutput, all_inputs


def run(ctx: ReportContext) -> StepOutput:
    """Every registered figure for the selected cohorts (the Likert bars only with a questionnaire)."""
    study = ctx.study()
    request = FigureRequest(cohorts=list(study.cohorts), allow_mixed=ctx.selection.allow_mixed)
    written: list[Path] = []
    notes = []
    for name, spec in FIGURES.items():
        if spec.needs_questionnaire and not len(study.likert):
            notes.append(f"figure {name!r} skipped: no questionnaire in {', '.join(study.cohorts)}")
            continue
        written += render_figure(name, ctx.paths, ctx.folder, request)
    return StepOutput(written, notes)


STEP = Step("figures", "the paper's figures (Fig. 3-6), Likert bars and scores per case", run, all_inputs)
