"""Step ``tables``: the paper's Tables I and II from the demonstration and generated files,
and their comparison with the printed values (``hlstudy tables`` writes the same files)."""

from __future__ import annotations

from hlstudy.analyses.dataset_summary import dataset_summaries
from hlstudy.products.dataset_tables import dataset_tables
from hlstudy.report.context import ReportContext, Step, StepOutput, dataset_inputs
from hlstudy.tables import write_tables


def run(ctx: ReportContext) -> StepOutput:
    """Compute Tables I and II and write them with their comparisons."""
    summaries = dataset_summaries(ctx.demonstrations(), ctx.generated())
    return StepOutput(write_tables(dataset_tables(summaries), ctx.folder))


STEP = Step("tables", "Tables I and II from the demonstration and generated files", run, dataset_inputs,
            side=True)
