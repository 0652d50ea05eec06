"""Step ``power``: simulation-based power of the next cohort for a case difference and for
a feature effect, from the crossed model fitted to the selected cohorts (``hlstudy power``
writes the same tables)."""

from __future__ import annotations

import pandas as pd

from hlstudy.parallel import default_jobs
from hlstudy.products.power import write_planned_power
from hlstudy.report.context import Block, ReportContext, Step, StepOutput, all_inputs

TITLE = "Power of the next cohort"


def section(payloads: list[dict]) -> list[Block]:
    """The report's power section, from the results' ``to_dict()``."""
    rows = [{"effect": f"{p['kind']} {p['effect']:g}" + (f" ({p['feature']})" if p["feature"] else ""),
             "raters": r["n_raters"], "power": f"{r['power']:.3f}", "MC SE": f"{r['mc_se']:.3f}"}
            for p in payloads for r in p["rows"]]
    return [("table", pd.DataFrame(rows)), ("image", ("power.png", "power against raters"))]


def run(ctx: ReportContext) -> StepOutput:
    """Plan a case difference and an ldlj effect (:func:`hlstudy.products.power.write_planned_power`)."""
    written, payloads = write_planned_power(ctx.study().ratings, ctx.generated(), ctx.folder, jobs=default_jobs(),
                                            progress=ctx.progress)
    return StepOutput(written, section=section(payloads))


STEP = Step("power", "simulation-based power of the next cohort (case difference, feature effect)", run, all_inputs,
            title=TITLE, slot="analyses", side=True)
