"""The descriptive results of the rating cohorts and their questionnaires as tables and JSON
(``hlstudy ratings describe`` and the report's ``ratings`` step): overall, per case, per
character, Tables III and IV, the participants beside the paper's."""

from __future__ import annotations

import numpy as np
import pandas as pd

from hlstudy.analyses.describe import demographics_summary, describe_ratings
from hlstudy.characters import get_character
from hlstudy.cohorts import StudyRatings
from hlstudy.cohorts.questionnaires import LIKERT_TABLES, TABLE_TITLES, Item
from hlstudy.display import agree
from hlstudy.paper import PAPER_DEMOGRAPHICS, PAPER_LIKERT
from hlstudy.products.paper import paper_rating_rows
from hlstudy.provenance import provenance_of
from hlstudy.tables import Table


def describe_json(ratings: pd.DataFrame, questionnaire: dict | None) -> dict:
    """The ``hlstudy ratings describe --json`` object."""
    d = describe_ratings(ratings).to_dict()
    payload = {k: d[k] for k in ("n", "mean", "sd", "n_above_50", "share_above_50",
                                 "rater_mean_min", "rater_mean_max", "by_case")}
    payload["by_character"] = {c: {k: v[k] for k in ("mean", "sd", "median", "n")}
                               for c, v in d["by_character"].items()}
    payload["questionnaire"] = ({label: {k: v[k] for k in ("mean", "sd", "n")}
                                 for label, v in questionnaire["items"].items()} if questionnaire else {})
    payload["simulated"] = provenance_of(ratings).simulated
    return payload


def items_of(questionnaire: dict, table: str) -> list[str]:
    """The item columns of one Likert table, in the order of ``questionnaire["items"]``."""
    return [v["item"] for v in questionnaire["items"].values() if v["table"] == table]


def _item_contrast(model: dict, item: str) -> tuple[float, float, float]:
    """(log odds vs the reference, SE, p) of one item; NaN for the reference itself."""
    row = model["items"].get(f"item{item}")
    return (np.nan, np.nan, np.nan) if row is None else (row["estimate"], row["se"], row["p"])


def _contrast_cell(contrast: tuple[float, float, float]) -> str:
    """``1.23 (0.45)``; ``reference`` for the reference item; ``not estimable`` where the
    estimate or its SE is not finite (separation: the model's note says which and why).

    >>> _contrast_cell((float("-inf"), float("nan"), float("nan"))), _contrast_cell((0.5, 0.25, 0.04))
    ('not estimable', '0.50 (0.25)')
    """
    estimate, se, _ = contrast
    if np.isnan(estimate) and np.isnan(se):
        return "reference"
    if not (np.isfinite(estimate) and np.isfinite(se)):
        return "not estimable"
    return f"{estimate:.2f} ({se:.2f})"


def _questionnaire_tables(questionnaire: dict, who: str, simulated: bool) -> list[Table]:
    tables = []
    for table, number in zip(LIKERT_TABLES, ("III", "IV"), strict=True):
        items = {label: v for label, v in questionnaire["items"].items() if v["table"] == table}
        if not items:
            continue
        paper_by_label = {lab: (m, s) for lab, t, m, s in PAPER_LIKERT.values() if t == table}
        values = pd.DataFrame([
            {"item": label, "mean": v["mean"], "sd": v["sd"], "n": v["n"], "median": v["median"],
             "paper_mean": paper_by_label.get(label, (np.nan,))[0],
             "paper_sd": paper_by_label.get(label, (np.nan, np.nan))[1]}
            for label, v in items.items()])
        display = pd.DataFrame({
            "Item": values["item"],
            "Mean +- SD": [f"{m:.2f} +- {s:.2f}" for m, s in zip(values["mean"], values["sd"], strict=True)],
            "n": values["n"], "Median": values["median"].map("{:.1f}".format),
            "Paper": ["--" if np.isnan(m) else f"{m:.2f} +- {s:.2f}"
                      for m, s in zip(values["paper_mean"], values["paper_sd"], strict=True)],
        })
        notes: tuple[str, ...] = ()
        model = questionnaire.get("item_models", {}).get(number)
        if model is not None:
            contrasts = [_item_contrast(model, item) for item in items_of(questionnaire, table)]
            values["clmm_log_odds"] = [c[0] for c in contrasts]
            values["clmm_se"] = [c[1] for c in contrasts]
            values["clmm_p"] = [c[2] for c in contrasts]
            display[f"vs {model['reference_label']} (log odds)"] = [_contrast_cell(c) for c in contrasts]
            display["p (clmm)"] = ["--" if not np.isfinite(c[2]) else f"{c[2]:.3g}" for c in contrasts]
            notes = (f"Model-based contrasts (cumulative link mixed model, as ordinal::clmm): {model['model']} "
                     f"({model['approximation']}), the log odds of a "
                     f"higher answer than the reference item {model['reference_label']} (SE), Wald p; rater SD "
                     f"{model['sd_rater']:.2f}, n = {model['n']} answers of {model['n_raters']} raters.",
                     "In R: ordinal::clmm(factor(answer, ordered = TRUE) ~ item + (1 | rater), data = answers, "
                     f"link = \"logit\", nAGQ = {model.get('nagq', 1)}), item's first level the reference.",
                     *model["notes"])
        tables.append(Table(f"questionnaire_table_{number}", f"{TABLE_TITLES[table]} (Table {number}; {who}).",
                            values, display, simulated, notes))
    tests = []
    if "friedman" in questionnaire:
        f = questionnaire["friedman"]
        tests.append(("Friedman (influencing factors)", f"chi2({f['df']}) = {f['chi2']:.2f}",
                      f["p"], f"n = {f['n']}, Kendall W = {f['kendall_w']:.3f}"))
        for pair in f["pairwise"]:
            tests.append((f"Wilcoxon {pair['a']} vs {pair['b']}", f"W = {pair['W']:.1f}",
                          pair["p_holm"], f"uncorrected p = {pair['p']:.4f} (Holm-corrected p shown)"))
    if "cronbach_alpha" in questionnaire:
        a = questionnaire["cronbach_alpha"]
        tests.append(("Cronbach's alpha (collaboration)", f"alpha = {a['alpha']:.3f}", np.nan,
                      f"95% CI [{a['ci95'][0]:.2f}, {a['ci95'][1]:.2f}], n = {a['n']}"))
    if tests:
        values = pd.DataFrame(tests, columns=["test", "statistic", "p", "detail"])
        display = values.assign(p=["--" if np.isnan(p) else f"{p:.4f}" for p in values["p"]])
        tables.append(Table("questionnaire_tests", f"Questionnaire tests ({who}).", values,
                            display.rename(columns=str.capitalize), simulated))
    return tables


def describe_tables(ratings: pd.DataFrame, questionnaire: dict | None) -> list[Table]:
    """The descriptive tables: overall vs. paper, per character, Tables III/IV and the
    questionnaire tests (marked SIMULATED when the ratings' provenance says so).

    >>> import hlstudy as hl
    >>> [t.name for t in describe_tables(hl.load_ratings(), None)]
    ['ratings_overall', 'ratings_by_character']
    """
    provenance = provenance_of(ratings)
    simulated, who = provenance.simulated, ", ".join(provenance.cohorts)
    d = describe_ratings(ratings)
    rows = paper_rating_rows(d)
    overall_values = pd.DataFrame(rows, columns=["statistic", "value", "paper", "decimals"]).drop(columns="decimals")
    overall_display = pd.DataFrame({
        "Statistic": [r[0] for r in rows],
        "This analysis": [f"{r[1]:.{r[3]}f}" for r in rows],
        "Paper": [f"{r[2]:.{r[3]}f}" for r in rows],
    })
    top = ", ".join(f"{h.glyph} ({h.mean:.2f})" for h in d.extremes("highest").itertuples())
    low = ", ".join(f"{h.glyph} ({h.mean:.2f})" for h in d.extremes("lowest").itertuples())
    tables = [Table("ratings_overall", f"Human-likeness scores (0-100), cohorts: {who}.",
                    overall_values, overall_display, simulated,
                    (f"Highest: {top}. Lowest: {low}. Paper: o (83.95), S (82.38), c (81.76); "
                     "F (57.43), j (58.95), k (61.05).",))]
    chars = d.by_character
    chars_display = pd.DataFrame({
        "Character": chars["glyph"], "Case": [get_character(c).case for c in chars.index],
        "Mean": chars["mean"].map("{:.2f}".format), "SD": chars["sd"].map("{:.2f}".format),
        "Median": chars["median"].map("{:.2f}".format), "IQR": chars["iqr"].map("{:.2f}".format),
        "n": chars["n"].astype(int),
    })
    tables.append(Table("ratings_by_character", f"Human-likeness per character, registry order ({who}).",
                        chars, chars_display, simulated))
    if questionnaire:
        tables += _questionnaire_tables(questionnaire, who, simulated)
    return tables


def _demographic_items(codebook: dict[str, Item]) -> list[str]:
    return [c for c, it in codebook.items() if it.table == "demographics"]


def _cohort_demographics(study: StudyRatings, cohort: str) -> tuple[dict, int]:
    mine = study.demographics[study.demographics["cohort"] == cohort] if len(study.demographics) else None
    summary = demographics_summary(mine, study.codebook) if mine is not None and len(mine) else {}
    return summary, int(len(mine)) if mine is not None else 0


def _demographic_text(summary: dict | None) -> str:
    if summary is None:
        return "absent"
    if summary["kind"] == "numeric":
        sd = "--" if np.isnan(summary["sd"]) else f"{summary['sd']:.2f}"
        return (f"{summary['min']:g}-{summary['max']:g}; M = {summary['mean']:.2f}, SD = {sd} "
                f"(n = {summary['n']})")
    return ", ".join(f"{count} {value}" for value, count in summary["counts"].items())


def participants_rows(study: StudyRatings) -> list[dict]:
    """One display row per cohort used (raters, questionnaires, each demographic item),
    and the paper's second study beside them.

    Numeric items as ``min-max; M = .., SD = ..``, categorical ones as counts; an item no
    rater of the cohort answered is ``absent``.
    """
    items = _demographic_items(study.codebook)
    rows = []
    raters = study.ratings.groupby("cohort")["rater"].nunique()
    for cohort in study.cohorts:
        summary, answered = _cohort_demographics(study, cohort)
        row = {"cohort": cohort, "raters": int(raters.get(cohort, 0)), "questionnaires": answered}
        for item in items:
            row[study.codebook[item].label] = _demographic_text(summary.get(item))
        rows.append(row)
    paper = PAPER_DEMOGRAPHICS
    row = {"cohort": "paper (second study)", "raters": paper["n"], "questionnaires": paper["n"]}
    for item in items:
        label = study.codebook[item].label
        if item == "age":
            row[label] = (f"{paper['age_min']}-{paper['age_max']}; M = {paper['age_mean']:.2f}, "
                          f"SD = {paper['age_sd']:.2f} (n = {paper['n']})")
        elif item == "gender":
            row[label] = f"{paper['female']} female, {paper['male']} male"
        else:
            row[label] = "--"
    rows.append(row)
    return rows


def participants_table(study: StudyRatings) -> Table:
    """The participants table (``participants.*``): per cohort and the paper's values.

    The CSV holds the unrounded numbers (n, min, max, mean, SD per numeric item; a count
    per answer of each categorical item).
    """
    values = []
    raters = study.ratings.groupby("cohort")["rater"].nunique()
    for cohort in study.cohorts:
        summary, answered = _cohort_demographics(study, cohort)
        row: dict[str, object] = {"cohort": cohort, "raters": int(raters.get(cohort, 0)), "questionnaires": answered}
        for item, s in summary.items():
            if s["kind"] == "numeric":
                row.update({f"{item}_{k}": s[k] for k in ("n", "min", "max", "mean", "sd")})
            else:
                row.update({f"{item}_{value}": count for value, count in s["counts"].items()})
        values.append(row)
    display = pd.DataFrame(participants_rows(study))
    display.columns = [c.capitalize() if c in ("cohort", "raters", "questionnaires") else c for c in display.columns]
    return Table("participants", f"Participants of the rating cohorts ({', '.join(study.cohorts)}) and of the "
                                 "paper's second study.", pd.DataFrame(values), display, study.simulated,
                 ("Paper: 21 raters; 14 male, 7 female; aged 21-53 (M = 27.24, SD = 8.47).",))


def questionnaire_note(study: StudyRatings) -> list[str]:
    """What the reader must know when some or all cohorts have no questionnaire."""
    if study.without_questionnaire and len(study.likert):
        return [f"no questionnaire in {agree(len(study.without_questionnaire), 'cohort')} "
                f"{', '.join(study.without_questionnaire)}: Tables III-IV use the "
                "other cohorts' answers"]
    if not len(study.likert):
        return [f"no questionnaire in {', '.join(study.cohorts)}: questionnaire tables, tests and Likert figure "
                "skipped"]
    return []
