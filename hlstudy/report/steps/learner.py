"""Step ``learner``: retrain the GMM+GMR learner on all 52 characters, write the trajectories
in the published format and compare them with the published files (``hlstudy learn``
writes the same trajectory files)."""

from __future__ import annotations

from hlstudy.parallel import default_jobs
from hlstudy.products.learner import retrain_and_compare
from hlstudy.report.context import Block, ReportContext, Step, StepOutput, dataset_inputs

TITLE = "Retrained learner against the published trajectories"


def section(payload: dict) -> list[Block]:
    """The report's learner section, from ``learner.json``'s content."""
    s = payload["summary"]
    m, w = s["median"], s["worst"]
    return [("list", [
        f"same stroke count: {s['same_stroke_count']} of {s['n_characters']} characters",
        f"median mean |dx| {m['dx_mean_mm']:.3f} mm, |dy| {m['dy_mean_mm']:.3f} mm, "
        f"|dF| {m['dforce_mean_n']:.3f} N (the authors' code with another seed: 0.3 mm, 0.45 mm, 0.03 N)",
        f"worst: |dx| {w['dx_mean_mm']['char_id']} {w['dx_mean_mm']['value']:.2f} mm, |dy| "
        f"{w['dy_mean_mm']['char_id']} {w['dy_mean_mm']['value']:.2f} mm, |dF| {w['dforce_mean_n']['char_id']} "
        f"{w['dforce_mean_n']['value']:.3f} N",
        f"median |duration difference| {s['median_abs_duration_difference_s']:.3f} s"])]


def run(ctx: ReportContext) -> StepOutput:
    """Retrain every character, write the trajectories and their comparison with the published ones."""
    written, payload = retrain_and_compare(ctx.demonstrations(), ctx.generated(), ctx.folder,
                                           jobs=default_jobs(), progress=ctx.progress)
    return StepOutput(written, section=section(payload))


STEP = Step("learner", "retrain the GMM+GMR learner on all 52 characters and compare with the published files",
            run, dataset_inputs, title=TITLE, slot="analyses")
