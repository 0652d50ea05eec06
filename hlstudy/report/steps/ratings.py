"""Step ``ratings``: the descriptive results of the rating cohorts (the paper's Sec. V-C),
Tables III and IV with the questionnaire tests, and the participants; its section of the
report is the participants table (``hlstudy ratings describe`` writes the same tables)."""

from __future__ import annotations

import pandas as pd

from hlstudy.analyses.describe import questionnaire_summary
from hlstudy.cohorts import StudyRatings
from hlstudy.products.ratings import describe_tables, participants_rows, participants_table, questionnaire_note
from hlstudy.report.context import Block, ReportContext, Step, StepOutput, cohort_inputs
from hlstudy.tables import write_tables

TITLE = "Participants"


def section(study: StudyRatings) -> list[Block]:
    """The report's participants section."""
    return [("h2", TITLE),
            ("p", "Demographics from each cohort's questionnaire (the codebook's demographic items) beside the "
                  "paper's second study; an item no rater answered is said to be absent."),
            ("table", pd.DataFrame(participants_rows(study)))]


def run(ctx: ReportContext) -> StepOutput:
    """Describe the selected cohorts, write the tables, render the participants section."""
    study = ctx.study()
    tables = describe_tables(study.ratings, questionnaire_summary(study, models=True))
    tables.append(participants_table(study))
    return StepOutput(write_tables(tables, ctx.folder), questionnaire_note(study), section(study))


STEP = Step("ratings", "descriptive results of the rating cohorts and questionnaires, participants", run,
            cohort_inputs, title=TITLE, slot="participants", level="h2", side=True)
