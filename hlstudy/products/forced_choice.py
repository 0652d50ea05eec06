"""A forced-choice cohort's results as tables, JSON and a figure (``hlstudy forced-choice`` and the
report's ``forced_choice`` step): the share judged human per character and source, the glmer of
the source, each rater's d' and criterion, and the link of the robot drawings' shares to their
trajectory features."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.analyses.forced_choice import FORMULA, ForcedChoiceResult, analyse_forced_choice, link_judged_human
from hlstudy.characters import CHAR_IDS, get_character
from hlstudy.figures.forced_choice import forced_choice_figure
from hlstudy.figures.style import save_figures
from hlstudy.kinematics.features import feature_label
from hlstudy.outputs import OutputFolder
from hlstudy.tables import Table, write_tables

#: The same analysis in R (lme4's glmer; prop.test for the Wilson intervals; psycho's dprime, or by hand).
R_CALLS = (
    "lme4::glmer(answer ~ source + (1 | rater) + (1 | stimulus), data = answers, family = binomial)",
    "exp(cbind(OR = fixef(fit), confint(fit, method = \"Wald\")[-(1:2), ]))",
    "prop.test(judged_human, n, correct = FALSE)$conf.int  # the Wilson interval of each share",
    "d' = qnorm((hits + 0.5) / (n_human + 1)) - qnorm((false_alarms + 0.5) / (n_robot + 1))  # log-linear",
    "per feature: lme4::glmer(answer ~ scale(feature) + (1 | rater) + (1 | stimulus), family = binomial, "
    "data = subset(answers, source == \"robot\")); p.adjust(p, \"BH\")",
)


#: The two sources as the tables name them.
LABELS = {"robot": "Robot drawing", "human": "Human demonstration"}


def analysis_answers(answers: pd.DataFrame) -> pd.DataFrame:
    """The answers with raters named uniquely across cohorts (``cohort/rater`` when there are
    several cohorts, the cohort's own ids when one).

    >>> frame = pd.DataFrame({"cohort": ["a", "b"], "rater": ["P1", "P1"], "rater_key": ["a/P1", "b/P1"]})
    >>> analysis_answers(frame)["rater"].tolist()
    ['a/P1', 'b/P1']
    """
    if "rater_key" in answers.columns and answers["cohort"].nunique() > 1:
        return answers.assign(rater=answers["rater_key"])
    return answers


def _percent(value: float) -> str:
    return f"{100 * value:.1f}"


def shares_table(result: ForcedChoiceResult) -> Table:
    """Per character (registry order): its robot drawing's and its human demonstrations' share
    judged human with Wilson 95 % intervals."""
    shares = result.shares
    wide = {source: shares[shares["source"] == source].set_index("char_id") for source in ("robot", "human")}
    rows, display = [], []
    for char in CHAR_IDS:
        row = {"char_id": char}
        cells = {"Character": f"{get_character(char).glyph} ({char})"}
        for source, part in wide.items():
            if char in part.index:
                r = part.loc[char]
                row.update({f"{source}_n": int(r["n"]), f"{source}_judged_human": int(r["judged_human"]),
                            f"{source}_share": float(r["share"]), f"{source}_ci_low": float(r["ci_low"]),
                            f"{source}_ci_high": float(r["ci_high"])})
                cells[f"{LABELS[source]}: judged human % [95% CI]"] = (
                    f"{_percent(r['share'])} [{_percent(r['ci_low'])}, {_percent(r['ci_high'])}] (n = {int(r['n'])})")
            else:
                cells[f"{LABELS[source]}: judged human % [95% CI]"] = ""
        if len(row) > 1:
            rows.append(row)
            display.append(cells)
    notes = ("Share of answers 'human' per character and source; Wilson score 95% intervals (R: prop.test(x, n, "
             "correct = FALSE)). Robot: the published GMM+GMR trajectory; human: a demonstration drawn the same way.",)
    return Table("forced_choice_shares", "Judged human, per character and source", pd.DataFrame(rows),
                 pd.DataFrame(display), result.simulated, notes)


def model_table(result: ForcedChoiceResult) -> Table:
    """The glmer's fixed effects (log odds, SE, z, p, odds ratio with its Wald interval) and its
    random-effect SDs."""
    fixed = result.model.fixed
    values = fixed.reset_index().assign(odds_ratio=np.exp(fixed["estimate"].to_numpy()),
                                        or_ci_low=np.exp(fixed["ci_low"].to_numpy()),
                                        or_ci_high=np.exp(fixed["ci_high"].to_numpy()))
    display = pd.DataFrame({
        "Term": fixed.index, "Log odds": fixed["estimate"].map("{:.3f}".format), "SE": fixed["se"].map("{:.3f}".format),
        "z": fixed["z"].map("{:.2f}".format), "p": fixed["p"].map("{:.3g}".format),
        "Odds ratio [95% CI]": [f"{np.exp(e):.3f} [{np.exp(lo):.3f}, {np.exp(hi):.3f}]" for e, lo, hi in
                                zip(fixed["estimate"], fixed["ci_low"], fixed["ci_high"], strict=True)]})
    sds = "; ".join(f"{r.grp} SD {r.sdcor:.3f}" for r in result.model.varcorr.itertuples())
    notes = (f"{FORMULA}, binomial, logit link, Laplace (lme4's glmer). sourcerobot: the log odds of a robot drawing "
             f"being judged human against a human demonstration's; odds ratio 1: raters cannot tell them apart. "
             f"Random intercepts: {sds}. {result.model.nobs} answers.",)
    return Table("forced_choice_model", "Human or robot? The source's effect on being judged human", values, display,
                 result.simulated, notes)


def raters_table(result: ForcedChoiceResult) -> Table:
    """Per rater: hits, false alarms, the corrected rates, d' and the criterion."""
    r = result.raters
    display = pd.DataFrame({
        "Rater": r["rater"].astype(str), "Hits / human": [f"{h} / {n}" for h, n in zip(r["hits"], r["n_human"],
                                                                                      strict=True)],
        "False alarms / robot": [f"{f} / {n}" for f, n in zip(r["false_alarms"], r["n_robot"], strict=True)],
        "H": r["hit_rate"].map("{:.3f}".format), "F": r["false_alarm_rate"].map("{:.3f}".format),
        "d'": r["d_prime"].map("{:.3f}".format), "c": r["criterion"].map("{:.3f}".format)})
    notes = ("Signal detection with the human drawings as the signal: a hit is a human drawing judged human, a false "
             "alarm a robot drawing judged human; rates with the log-linear correction (count + 0.5) / (n + 1) "
             "(Hautus 1995); d' = z(H) - z(F), c = -(z(H) + z(F)) / 2 (negative: a bias towards 'human').",)
    return Table("forced_choice_raters", "Sensitivity and criterion per rater", r, display, result.simulated, notes)


def link_table(link: pd.DataFrame, simulated: bool) -> Table:
    """Per feature: the robot drawings' log odds of being judged human per SD and the Spearman rho."""
    display = pd.DataFrame({
        "Feature": [feature_label(n) for n in link["feature"]],
        "Odds ratio per SD [95% CI]": [f"{o:.3f} [{np.exp(lo):.3f}, {np.exp(hi):.3f}]" for o, lo, hi in
                                       zip(link["odds_ratio"], link["ci_low"], link["ci_high"], strict=True)],
        "p": link["p"].map("{:.3g}".format), "p (BH)": link["p_fdr"].map("{:.3g}".format),
        "Spearman rho": link["spearman_rho"].map("{:.2f}".format)})
    notes = ("Per feature of the generated trajectories: answer ~ z(feature) + (1|rater) + (1|stimulus), binomial, on "
             "the answers to robot drawings; z across characters; p (BH): Benjamini-Hochberg across features. "
             "Spearman rho of the feature with each character's share judged human.",)
    return Table("forced_choice_link", "Trajectory features and being judged human", link, display, simulated, notes)


def forced_choice_results(answers: pd.DataFrame, features: pd.DataFrame | None = None
                          ) -> tuple[ForcedChoiceResult, pd.DataFrame | None]:
    """The analysis of the answers (:func:`hlstudy.analyse_forced_choice`) and, given the generated
    trajectories' features (one row per character), their link (:func:`hlstudy.link_judged_human`)."""
    data = analysis_answers(answers)
    result = analyse_forced_choice(data)
    link = None
    if features is not None and (data["source"] == "robot").any():
        link = link_judged_human(data, features)
        link = link.sort_values("p", kind="stable").reset_index(drop=True)
    return result, link


def forced_choice_tables(result: ForcedChoiceResult, link: pd.DataFrame | None) -> list[Table]:
    """The shares, the model, the raters and (given) the link, as tables."""
    tables = [shares_table(result), model_table(result), raters_table(result)]
    if link is not None and len(link):
        tables.append(link_table(link, result.simulated))
    return tables


def forced_choice_payload(result: ForcedChoiceResult, link: pd.DataFrame | None) -> dict:
    """What ``forced_choice.json`` (and ``hlstudy forced-choice --json``) holds."""
    by_source = result.shares.groupby("source")[["judged_human", "n"]].sum()
    payload = result.to_dict()
    payload["judged_human"] = {s: {"judged_human": int(r.judged_human), "n": int(r.n),
                                   "share": float(r.judged_human / r.n)} for s, r in by_source.iterrows()}
    payload["n_raters"] = len(result.raters)
    payload["d_prime_sd"] = float(result.raters["d_prime"].std(ddof=1)) if len(result.raters) > 1 else None
    payload["link"] = ({} if link is None else
                       {r.feature: {"odds_ratio": r.odds_ratio, "p": r.p, "p_fdr": r.p_fdr,
                                    "spearman_rho": r.spearman_rho} for r in link.itertuples()})
    payload["r_calls"] = list(R_CALLS)
    return payload


def write_forced_choice_outputs(result: ForcedChoiceResult, link: pd.DataFrame | None,
                                folder: OutputFolder) -> tuple[list[Path], dict]:
    """The tables, ``forced_choice.json`` and the figure; returns the files and the JSON payload."""
    written = write_tables(forced_choice_tables(result, link), folder)
    payload = forced_choice_payload(result, link)
    written.append(folder.write_json("forced_choice.json", payload))
    written += save_figures([("forced_choice", forced_choice_figure, (result,))], folder)
    return written, payload
