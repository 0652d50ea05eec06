"""Step ``paper``: every number of the paper's results beside the reproduced value
(``paper_comparison.csv``); its section of the report is that comparison."""

from __future__ import annotations

import pandas as pd

from hlstudy.analyses.dataset_summary import dataset_summaries
from hlstudy.analyses.describe import questionnaire_summary
from hlstudy.products.paper import SIMULATED, results_vs_paper
from hlstudy.report.context import Block, ReportContext, Step, StepOutput, all_inputs

TITLE = "The paper's results, reproduced"
NOT_RUN: list[Block] = [("h2", TITLE), ("p", "Not available: the `paper` step did not run.")]


def section(frame: pd.DataFrame) -> list[Block]:
    """The report's comparison section: the counts of matches per source and the table."""
    blocks: list[Block] = [("h2", TITLE)]
    counts = []
    for source, group in frame.groupby("source", sort=False):
        counts.append(f"{source}: {int(group['match'].sum())} of {len(group)} printed values match at the "
                      "paper's precision")
    blocks.append(("list", counts))
    text = "Values from the dataset are a reproduction from the public files."
    if (frame["source"] == SIMULATED).any():
        text += (" Values marked SIMULATED cohort come from a simulated cohort calibrated to the paper's summary "
                 "numbers: their agreement shows the calibration, not a reproduction of the study.")
    else:
        text += " Values from a rating cohort compare this cohort's ratings with the paper's cohort."
    blocks.append(("p", text))
    shown = frame.assign(match=frame["match"].map({True: "yes", False: "NO"}))
    blocks.append(("table", shown.rename(columns=str.capitalize)))
    return blocks


def run(ctx: ReportContext) -> StepOutput:
    """Compare the dataset tables, the ratings and the questionnaires with the paper."""
    study = ctx.study()
    summaries = dataset_summaries(ctx.demonstrations(), ctx.generated())
    frame = results_vs_paper(summaries, ratings=study.ratings, questionnaire=questionnaire_summary(study))
    return StepOutput([ctx.folder.write_csv("paper_comparison.csv", frame, index=False)], section=section(frame))


STEP = Step("paper", "every number of the paper's results beside the reproduced value", run, all_inputs,
            title=TITLE, slot="comparison", level="h2", side=True)
