"""Step ``forced_choice``: human or robot? The forced-choice cohorts' shares judged human, the glmer
of the source, each rater's d', the link to the generated trajectories' features, the figure and
the R calls (``hlstudy forced-choice`` writes the same files)."""

from __future__ import annotations

import pandas as pd

from hlstudy.kinematics.features import feature_label
from hlstudy.products.forced_choice import R_CALLS, forced_choice_results, write_forced_choice_outputs
from hlstudy.report.context import Block, ReportContext, Step, StepOutput, forced_choice_inputs
from hlstudy.report.steps.features import generated_features

TITLE = "Human or robot? The forced-choice cohorts"


def section(payload: dict, cohorts: tuple[str, ...]) -> list[Block]:
    """The report's forced-choice section, from the ``forced_choice.json`` payload."""
    shares = payload["judged_human"]
    said = "; ".join(f"{source} drawings {v['judged_human']} of {v['n']} ({100 * v['share']:.1f}%)"
                     for source, v in sorted(shares.items(), key=lambda item: item[0] != "robot"))
    blocks: list[Block] = []
    if payload["simulated"]:
        blocks.append(("banner", "SIMULATED DATA: the forced-choice answers below come from hlstudy's seeded simulator "
                                 "(no real raters; the paper ran no forced-choice study)."))
    blocks += [
        ("p", f"Cohorts: {', '.join(cohorts)}; {payload['n_raters']} raters. Answers judged human: {said}."),
        ("p", f"answer ~ source + (1 | rater) + (1 | stimulus), binomial, logit: a robot drawing's odds of being "
              f"judged human are {payload['odds_ratio']:.3f} times a human demonstration's (95% Wald CI "
              f"[{payload['ci_low']:.3f}, {payload['ci_high']:.3f}], p = {payload['p']:.3g}). Per rater, d' "
              f"(log-linear correction) has mean {payload['d_prime_mean']:.3f}"
              + (f" (SD {payload['d_prime_sd']:.3f})" if payload.get("d_prime_sd") is not None else "")
              + f" and the criterion mean {payload['criterion_mean']:.3f} (negative: a bias towards 'human')."),
        ("image", ("forced_choice.png", "share judged human per character and source; d' against criterion")),
    ]
    link = sorted(payload["link"].items(), key=lambda item: item[1]["p"])
    if link:
        blocks.append(("table", pd.DataFrame([
            {"Feature": feature_label(name), "odds ratio per SD": f"{v['odds_ratio']:.3f}", "p": f"{v['p']:.3g}",
             "p (BH)": f"{v['p_fdr']:.3g}", "Spearman rho": f"{v['spearman_rho']:.2f}"} for name, v in link])))
    blocks.append(("p", "In R: " + "; ".join(f"`{call}`" for call in R_CALLS) + "."))
    return blocks


def run(ctx: ReportContext) -> StepOutput:
    """Analyse the selected forced-choice cohorts (none: a section that says why)."""
    if ctx.forced_choice is None:
        return StepOutput([], notes=[f"not run: {ctx.forced_choice_note}"],
                          section=[("p", f"No forced-choice analysis: {ctx.forced_choice_note}.")])
    from hlstudy.cohorts.forced_choice import load_forced_choice

    answers = load_forced_choice(list(ctx.forced_choice.names), project=ctx.paths,
                                 allow_mixed=ctx.forced_choice.allow_mixed)
    result, link = forced_choice_results(answers, generated_features(ctx)[0])
    written, payload = write_forced_choice_outputs(result, link, ctx.folder)
    return StepOutput(written, section=section(payload, ctx.forced_choice.names))


STEP = Step("forced_choice", "human or robot: shares judged human, glmer of the source, d', features", run,
            forced_choice_inputs, title=TITLE, slot="analyses")
