"""What a paper reports after the fit, for the report's model step: the reported model's type III
F tests, the two cases' marginal means and their contrast, R², all six ICC forms, the
diagnostics figure, an APA-style results paragraph built from those numbers, and the R call
that reproduces each model (so that a reviewer can check it).

The reported model is the one the random-structure rule chose
(:mod:`hlstudy.analyses.random_structure`), the rating model of the headline tables: one model.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from hlstudy.analyses.apa import results_paragraph
from hlstudy.analyses.random_structure import RandomStructure
from hlstudy.analyses.rating_model import ModelResult
from hlstudy.models.design import ModelError
from hlstudy.models.inference.anova import anova
from hlstudy.models.inference.emmeans import emmeans
from hlstudy.models.inference.r2 import r2
from hlstudy.models.reliability import icc
from hlstudy.outputs import OutputFolder
from hlstudy.tables import Table, interval, write_tables


def r_calls(structure: RandomStructure, missing_cells: bool) -> list[str]:
    """The R code of every model the step fits, on a data frame ``ratings`` with the columns the
    formulas name (``rater`` unique across cohorts, ``character``) and ``wide`` (characters x
    raters) for the ICC; the sensitivity models have the reported model's terms.

    >>> import hlstudy as hl
    >>> from hlstudy.analyses.random_structure import choose_random_structure
    >>> r_calls(choose_random_structure(hl.load_ratings()), False)[0]
    'm0 = lmerTest::lmer(score ~ case + (1 | rater) + (1 | character), data = ratings, REML = TRUE); summary(m0)'
    """
    small, large = structure.intercepts.formula, structure.maximal.formula
    reported = "m1" if structure.chosen == "maximal" else "m0"
    rhs = structure.reported.formula.split("~", 1)[1].strip()
    return [f"m0 = lmerTest::lmer({small}, data = ratings, REML = TRUE); summary(m0)",
            f"m1 = lmerTest::lmer({large}, data = ratings, REML = TRUE); anova(m0, m1)",
            f"anova({reported}, type = 3); emmeans::emmeans({reported}, pairwise ~ case, lmer.df = \"satterthwaite\"); "
            f"performance::r2_nakagawa({reported})",
            f"lmerTest::lmer(qlogis((score / 100 * (nrow(ratings) - 1) + 0.5) / nrow(ratings)) ~ {rhs}, "
            "data = ratings, REML = TRUE)",
            # glmmTMB 1.1's default start puts both cutpoints at 0, where the likelihood is NaN
            f"glmmTMB::glmmTMB(score / 100 ~ {rhs}, family = glmmTMB::ordbeta(), data = ratings, "
            "start = list(psi = c(-1, 1)))",
            f"psych::ICC(wide, lmer = {'TRUE' if missing_cells else 'FALSE'})"]


@dataclass(frozen=True)
class ResultsSection:
    """The step's files, the results paragraph, the R calls and their JSON."""

    written: list[Path]
    paragraph: str
    calls: list[str]
    payload: dict


def write_results_section(ratings: pd.DataFrame, result: ModelResult, structure: RandomStructure,
                          folder: OutputFolder) -> ResultsSection:
    """Compute and write the reported model's (``result``'s score model, the one ``structure``
    chose) F tests, marginal means, R², the ICC forms, the diagnostics figure and
    ``model_results.json`` (paragraph, R calls, the numbers)."""
    from hlstudy.figures.diagnostics import diagnostics_figure  # matplotlib only where a figure is drawn
    from hlstudy.figures.style import save_figure

    fit = result.model
    if fit.formula != structure.reported.formula:
        raise ModelError(f"the results section reports {fit.formula!r}, the structure chose "
                         f"{structure.reported.formula!r}: one model per report")
    simulated = fit.provenance.simulated
    cohorts = ", ".join(fit.provenance.cohorts) or "ratings"
    f_test_result = anova(fit)
    f_tests = f_test_result.table
    means = emmeans(fit, "case", pairwise=True)
    shares = r2(fit)
    forms = icc(ratings, targets="char_id", raters="rater_key", ratings="score")
    case_term = next(t for t in fit.fixed.index if t.startswith("case"))
    fixed = fit.fixed.loc[case_term]
    by_form = {row.Type: {"value": row.ICC, "low": row.CI95[0], "high": row.CI95[1]} for row in forms.itertuples()}
    paragraph = results_paragraph(
        formula=fit.formula, structure=f"Reported: the {structure.chosen} model, because {structure.reason}.",
        fixed=fixed.to_dict(), f_test=f_tests.loc["case"].to_dict(), means=means.means.to_dict(orient="records"),
        contrast=means.contrasts.iloc[0].to_dict(), r2=shares, icc=by_form, simulated=simulated,
        singular=", ".join(fit.zero_variances()) if fit.singular else "")
    missing = bool((forms["method"] == "lmer").any())
    method = "lmer=TRUE: REML components, cells missing" if missing else "two-way ANOVA, complete data"
    calls = r_calls(structure, missing)
    conditional = "not defined (singular fit)" if shares.note else f"{shares['conditional']:.4f}"
    notes = (f"Model: {fit.formula} (the {structure.chosen} model); REML; Satterthwaite df (lmerTest). R2 marginal "
             f"{shares['marginal']:.4f}, conditional {conditional} (Nakagawa & Schielzeth 2013; Johnson 2014).",)
    tables = [
        Table("model_f_tests", f"Type III F tests of the reported rating model ({cohorts}).", f_tests,
              pd.DataFrame({"Term": f_tests.index, "F": f_tests["F"].map("{:.3f}".format),
                            "num df": f_tests["num_df"].map("{:d}".format),
                            "den df": f_tests["den_df"].map("{:.1f}".format),
                            "p": f_tests["p"].map("{:.3g}".format)}).reset_index(drop=True), simulated, notes),
        Table("model_marginal_means", f"Estimated marginal means of the two cases and their difference ({cohorts}).",
              pd.concat([means.means.set_index("case"), means.contrasts.set_index("contrast")], axis=0)
              .rename_axis("case_or_contrast"),
              pd.DataFrame({
                  "Case / contrast": [*means.means["case"], *means.contrasts["contrast"]],
                  "Estimate": [f"{v:.2f}" for v in [*means.means["emmean"], *means.contrasts["estimate"]]],
                  "SE": [f"{v:.2f}" for v in [*means.means["se"], *means.contrasts["se"]]],
                  "df": [f"{v:.1f}" for v in [*means.means["df"], *means.contrasts["df"]]],
                  "95% CI / p": [*(interval(lo, hi) for lo, hi in zip(means.means["ci_low"], means.means["ci_high"],
                                                                       strict=True)),
                                 *(f"p = {p:.3g}" for p in means.contrasts["p"])]}),
              simulated, notes + ("emmeans' equal weights; the contrast's p Tukey-adjusted (one pair: unadjusted).",)),
        Table("model_icc", f"Intraclass correlations of the ratings, Shrout & Fleiss's six forms ({cohorts}).",
              forms.assign(ci95_low=[c[0] for c in forms["CI95"]], ci95_high=[c[1] for c in forms["CI95"]])
              .drop(columns="CI95").set_index("Type"),
              pd.DataFrame({"Form": forms["Type"], "Description": forms["Description"],
                            "ICC": forms["ICC"].map("{:.3f}".format), "F": forms["F"].map("{:.2f}".format),
                            "df": [f"{a}, {b}" for a, b in zip(forms["df1"], forms["df2"], strict=True)],
                            "p": forms["pval"].map("{:.3g}".format),
                            "95% CI": [interval(c[0], c[1], 3) for c in forms["CI95"]]}),
              simulated, (f"psych::ICC's values ({method}); ICC2 is McGraw & Wong's ICC(A,1).",)),
    ]
    written = write_tables(tables, folder)
    written += save_figure(diagnostics_figure(fit, simulated=simulated), folder, "model_diagnostics")
    payload = {"simulated": simulated, "model": fit.formula, "chosen": structure.chosen, "paragraph": paragraph,
               "r_calls": calls, "r2": shares.to_dict(), "f_tests": f_test_result.to_dict()["terms"],
               "marginal_means": means.to_dict()}
    written.append(folder.write_json("model_results.json", payload))
    return ResultsSection(written, paragraph, calls, payload)
