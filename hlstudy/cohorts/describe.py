"""Descriptive results of the rating cohorts and questionnaires (the paper's Sec. V-C, V-D).

All functions take tidy frames (see :mod:`hlstudy.cohorts.folders` and
:mod:`hlstudy.cohorts.questionnaires`) and return plain dicts or frames; writing is done by
:func:`describe_tables` + :func:`hlstudy.tables.write_table`.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from hlstudy.characters import CHAR_IDS, get_character
from hlstudy.cohorts.questionnaires import (
    LIKERT_TABLES,
    TABLE_TITLES,
    Item,
    cronbach_alpha,
    friedman_factors,
    item_summary,
)
from hlstudy.cohorts.simulate import PAPER_LIKERT, PAPER_RATINGS
from hlstudy.tables import Table

NEUTRAL = 50.0


def describe_ratings(ratings: pd.DataFrame) -> dict:
    """Overall, per-rater, per-case and per-character statistics of 0-100 scores.

    ``ratings`` needs columns rater_key (or rater), char_id, case, score.  "Above 50" is
    strictly greater than the neutral midpoint, as in the paper.  SD with ddof = 1.

    >>> df = pd.DataFrame({"rater": ["a", "a", "b", "b"], "char_id": ["A_Uppercase", "A_Lowercase"] * 2,
    ...                    "case": ["Uppercase", "Lowercase"] * 2, "score": [40., 60., 80., 100.]})
    >>> describe_ratings(df)["n_above_50"], describe_ratings(df)["rater_mean_max"]
    (3, 90.0)
    """
    rater = "rater_key" if "rater_key" in ratings.columns else "rater"
    score = ratings["score"]
    by_rater = ratings.groupby(rater)["score"].mean()
    by_case = {
        case: {"mean": float(g.mean()), "sd": float(g.std(ddof=1)), "n": int(g.size)}
        for case in ("Uppercase", "Lowercase")
        for g in [score[ratings["case"] == case]]
    }
    grouped = ratings.groupby(ratings["char_id"].astype(str))["score"]
    by_character = {}
    for char_id in CHAR_IDS:
        if char_id not in grouped.groups:
            continue
        g = grouped.get_group(char_id)
        q1, q3 = np.percentile(g, [25, 75])
        by_character[char_id] = {"mean": float(g.mean()), "sd": float(g.std(ddof=1)),
                                 "median": float(g.median()), "iqr": float(q3 - q1), "n": int(g.size)}
    means = pd.Series({c: v["mean"] for c, v in by_character.items()}).sort_values(kind="stable")
    return {
        "n": int(score.size), "mean": float(score.mean()), "sd": float(score.std(ddof=1)),
        "median": float(score.median()),
        "n_above_50": int((score > NEUTRAL).sum()), "share_above_50": float((score > NEUTRAL).mean()),
        "n_raters": int(by_rater.size),
        "rater_mean_min": float(by_rater.min()), "rater_mean_max": float(by_rater.max()),
        "by_case": by_case, "by_character": by_character,
        "highest": [{"char_id": c, "glyph": get_character(c).glyph, "mean": float(means[c])}
                    for c in means.index[::-1][:3]],
        "lowest": [{"char_id": c, "glyph": get_character(c).glyph, "mean": float(means[c])}
                   for c in means.index[:3]],
    }


def describe_questionnaire(likert: pd.DataFrame, codebook: dict[str, Item]) -> dict:
    """Per-item mean, SD, n, median; Friedman + Holm-Wilcoxon on the influencing factors;
    Cronbach's alpha of the collaboration items."""
    summary = item_summary(likert, codebook)
    out = {"items": {row.label: {"mean": float(row.mean), "sd": float(row.sd), "n": int(row.n),
                                 "median": float(row.median), "table": row.table}
                     for row in summary.itertuples()}}
    tables = set(summary["table"])
    if "influencing_factors" in tables:
        out["friedman"] = friedman_factors(likert, codebook)
    if "collaboration" in tables:
        out["cronbach_alpha"] = cronbach_alpha(likert, codebook)
    return out


def describe_json(ratings: pd.DataFrame, questionnaire: dict | None, simulated: bool) -> dict:
    """The ``hlstudy ratings describe --json`` object."""
    d = describe_ratings(ratings)
    payload = {k: d[k] for k in ("n", "mean", "sd", "n_above_50", "share_above_50",
                                 "rater_mean_min", "rater_mean_max", "by_case")}
    payload["by_character"] = {c: {k: v[k] for k in ("mean", "sd", "median", "n")}
                               for c, v in d["by_character"].items()}
    payload["questionnaire"] = ({label: {k: v[k] for k in ("mean", "sd", "n")}
                                 for label, v in questionnaire["items"].items()}
                                if questionnaire else {})
    payload["simulated"] = bool(simulated)
    return payload


def _glyph(char_id: str) -> str:
    return get_character(char_id).glyph


def paper_rating_rows(d: dict) -> list[tuple[str, float, float, int]]:
    """(statistic, this analysis, paper, printed decimals) for every number of the paper's
    Sec. V-C, from a :func:`describe_ratings` result.

    >>> paper_rating_rows(describe_ratings(study.ratings))[1][0]  # doctest: +SKIP
    'Mean score'
    """
    paper = PAPER_RATINGS
    return [
        ("Ratings (n)", d["n"], paper["n"], 0),
        ("Mean score", d["mean"], paper["mean"], 2),
        ("SD", d["sd"], paper["sd"], 2),
        ("Ratings above 50 (n)", d["n_above_50"], paper["n_above_50"], 0),
        ("Ratings above 50 (%)", 100 * d["share_above_50"], 100 * paper["share_above_50"], 1),
        ("Lowest rater mean", d["rater_mean_min"], paper["rater_mean_min"], 2),
        ("Highest rater mean", d["rater_mean_max"], paper["rater_mean_max"], 2),
        ("Uppercase mean", d["by_case"]["Uppercase"]["mean"], paper["uppercase_mean"], 1),
        ("Uppercase SD", d["by_case"]["Uppercase"]["sd"], paper["uppercase_sd"], 1),
        ("Lowercase mean", d["by_case"]["Lowercase"]["mean"], paper["lowercase_mean"], 1),
        ("Lowercase SD", d["by_case"]["Lowercase"]["sd"], paper["lowercase_sd"], 1),
        ("Lowest character mean", min(v["mean"] for v in d["by_character"].values()),
         paper["character_mean_min"], 2),
        ("Highest character mean", max(v["mean"] for v in d["by_character"].values()),
         paper["character_mean_max"], 2),
    ]


def describe_tables(ratings: pd.DataFrame, questionnaire: dict | None, simulated: bool,
                    cohorts: list[str]) -> list[Table]:
    """The descriptive tables: overall vs. paper, per case, per character, Tables III/IV,
    and the questionnaire tests."""
    d = describe_ratings(ratings)
    who = ", ".join(cohorts)
    rows = paper_rating_rows(d)
    overall_values = pd.DataFrame(rows, columns=["statistic", "value", "paper", "decimals"]).drop(columns="decimals")
    overall_display = pd.DataFrame({
        "Statistic": [r[0] for r in rows],
        "This analysis": [f"{r[1]:.{r[3]}f}" for r in rows],
        "Paper": [f"{r[2]:.{r[3]}f}" for r in rows],
    })
    top = ", ".join(f"{h['glyph']} ({h['mean']:.2f})" for h in d["highest"])
    low = ", ".join(f"{h['glyph']} ({h['mean']:.2f})" for h in d["lowest"])
    tables = [Table("ratings_overall", f"Human-likeness scores (0-100), cohorts: {who}.",
                    overall_values, overall_display, simulated,
                    (f"Highest: {top}. Lowest: {low}. Paper: o (83.95), S (82.38), c (81.76); "
                     "F (57.43), j (58.95), k (61.05).",))]

    chars = pd.DataFrame.from_dict(d["by_character"], orient="index")
    chars.index.name = "char_id"
    chars.insert(0, "glyph", [_glyph(c) for c in chars.index])
    chars_display = pd.DataFrame({
        "Character": chars["glyph"], "Case": [get_character(c).case for c in chars.index],
        "Mean": chars["mean"].map("{:.2f}".format), "SD": chars["sd"].map("{:.2f}".format),
        "Median": chars["median"].map("{:.2f}".format), "IQR": chars["iqr"].map("{:.2f}".format),
        "n": chars["n"].astype(int),
    })
    tables.append(Table("ratings_by_character", f"Human-likeness per character, registry order ({who}).",
                        chars, chars_display, simulated))

    if questionnaire:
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
            tables.append(Table(f"questionnaire_table_{number}", f"{TABLE_TITLES[table]} (Table {number}; {who}).",
                                values, display, simulated))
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


def _demographic_items(codebook: dict[str, Item]) -> list[str]:
    return [c for c, it in codebook.items() if it.table == "demographics"]


def participants_rows(study) -> list[dict]:
    """One display row per cohort used (raters, questionnaires, each demographic item),
    and the paper's second study beside them.

    Numeric items as ``min-max; M = .., SD = ..``, categorical ones as counts; an item no
    rater of the cohort answered is ``absent``.
    """
    from hlstudy.cohorts.questionnaires import demographics_summary
    from hlstudy.cohorts.simulate import PAPER_DEMOGRAPHICS

    items = _demographic_items(study.codebook)
    rows = []
    raters = study.ratings.groupby("cohort")["rater"].nunique()
    for cohort in study.cohorts:
        mine = study.demographics[study.demographics["cohort"] == cohort] if len(study.demographics) else None
        summary = demographics_summary(mine, study.codebook) if mine is not None and len(mine) else {}
        row = {"cohort": cohort, "raters": int(raters.get(cohort, 0)),
               "questionnaires": int(len(mine)) if mine is not None else 0}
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


def _demographic_text(summary: dict | None) -> str:
    if summary is None:
        return "absent"
    if summary["kind"] == "numeric":
        sd = "--" if np.isnan(summary["sd"]) else f"{summary['sd']:.2f}"
        return (f"{summary['min']:g}-{summary['max']:g}; M = {summary['mean']:.2f}, SD = {sd} "
                f"(n = {summary['n']})")
    return ", ".join(f"{count} {value}" for value, count in summary["counts"].items())


def participants_table(study) -> Table:
    """The participants table (``participants.*``): per cohort and the paper's values.

    The CSV holds the unrounded numbers (n, min, max, mean, SD per numeric item; a count
    per answer of each categorical item).
    """
    from hlstudy.cohorts.questionnaires import demographics_summary

    values = []
    raters = study.ratings.groupby("cohort")["rater"].nunique()
    for cohort in study.cohorts:
        mine = study.demographics[study.demographics["cohort"] == cohort] if len(study.demographics) else None
        summary = demographics_summary(mine, study.codebook) if mine is not None and len(mine) else {}
        row: dict[str, object] = {"cohort": cohort, "raters": int(raters.get(cohort, 0)),
                                  "questionnaires": int(len(mine)) if mine is not None else 0}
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
