"""The paper's printed numbers beside the values reproduced from the data.

:func:`tables_vs_paper`: Tables I and II against the public files, one row per printed
value (metric, statistic, value, paper, difference, match at the printed precision).
:func:`results_vs_paper`: every printed number of the paper's results (the tables, Sec. V-C's
ratings, Tables III and IV), one row each: section, quantity, the paper's value, this
analysis's value (both as printed), whether they match, and where the value comes from:
``dataset`` (the public demonstration files, a real reproduction) or ``SIMULATED cohort``
(a simulated cohort's ratings and questionnaires: agreement there shows the simulator's
calibration, not a reproduction of the study).  The numbers themselves: :mod:`hlstudy.paper`.
"""

from __future__ import annotations

import pandas as pd

from hlstudy.analyses.dataset_summary import STATS
from hlstudy.analyses.describe import describe_ratings
from hlstudy.characters import get_character
from hlstudy.paper import (
    PAPER_LIKERT,
    PAPER_RATINGS,
    PAPER_TABLE_1,
    PAPER_TABLE_1_TEXT,
    PAPER_TABLE_2,
    PRINTED_DECIMALS,
)
from hlstudy.provenance import provenance_of


def _printed_decimals(metric: str, stat: str) -> int:
    if metric in PRINTED_DECIMALS:
        return PRINTED_DECIMALS[metric][STATS.index(stat)]
    return 2 if metric.startswith("workspace") else (1 if metric == "per_character_mean" else 0)


def comparison_frame(summary: dict, paper: dict, extra_paper: dict | None = None) -> pd.DataFrame:
    """Paper vs. these files: metric, statistic, value, paper, difference, match.

    ``match`` is True when the value rounded to the paper's printed decimals equals the
    printed value.
    """
    rows = []
    for metric, stats in paper.items():
        for stat, printed in stats.items():
            value = summary[metric][stat]
            rows.append((metric, stat, value, printed, _printed_decimals(metric, stat)))
    for key, printed in (extra_paper or {}).items():
        if key.startswith("workspace_"):
            axis, end = key.split("_")[1:]
            value = summary["workspace_mm"][axis][0 if end == "min" else 1]
            rows.append(("workspace_mm", f"{axis}_{end}", value, printed, 2))
        else:
            rows.append((key, "value", summary[key], printed, _printed_decimals(key, "")))
    frame = pd.DataFrame(rows, columns=["metric", "statistic", "value", "paper", "decimals"])
    frame["difference"] = frame["value"] - frame["paper"]
    frame["match"] = [
        round(v, d) == round(p, d) for v, p, d in zip(frame["value"], frame["paper"],
                                                      frame["decimals"], strict=True)
    ]
    return frame




def tables_vs_paper(summaries: dict) -> dict[str, pd.DataFrame]:
    """Tables I and II beside the values the paper prints: :func:`comparison_frame` of each.

    >>> import hlstudy as hl
    >>> frames = hl.tables_vs_paper(hl.dataset_summaries(hl.load_demonstrations(), hl.load_generated()))
    >>> {name: f"{int(f['match'].sum())} of {len(f)}" for name, f in frames.items()}
    {'table1': '23 of 23', 'table2': '13 of 18'}
    """
    return {"table1": comparison_frame(summaries["table1"], PAPER_TABLE_1, PAPER_TABLE_1_TEXT),
            "table2": comparison_frame(summaries["table2"], PAPER_TABLE_2)}


DATASET = "dataset"
SIMULATED = "SIMULATED cohort"
COHORT = "rating cohort"


def _row(section: str, quantity: str, paper: float | str, value: float | str, decimals: int | None,
         source: str) -> dict:
    if decimals is None:
        printed, reproduced = str(paper), str(value)
    else:
        printed, reproduced = f"{paper:.{decimals}f}", f"{value:.{decimals}f}"
    return {"section": section, "quantity": quantity, "paper": printed, "reproduced": reproduced,
            "match": printed == reproduced, "source": source}


def dataset_rows(summaries: dict) -> list[dict]:
    """Tables I and II (and the text's dataset numbers) against the public files."""
    rows = []
    for (label, frame) in zip(("Table I", "Table II"), tables_vs_paper(summaries).values(), strict=True):
        for r in frame.itertuples():
            quantity = f"{r.metric} {r.statistic}".replace(" value", "")
            rows.append(_row(label, quantity, r.paper, r.value, int(r.decimals), DATASET))
    return rows


def paper_rating_rows(d) -> list[tuple[str, float, float, int]]:
    """(statistic, this analysis, paper, printed decimals) for every number of the paper's
    Sec. V-C, from a :func:`hlstudy.describe_ratings` result.

    >>> import hlstudy as hl
    >>> [row[:3] for row in paper_rating_rows(hl.describe_ratings(hl.load_ratings()))[:2]]
    [('Ratings (n)', 1092, 1092), ('Mean score', 72.03793956043957, 71.5)]
    """
    paper = PAPER_RATINGS
    cases = d.by_case
    return [
        ("Ratings (n)", d.n, paper["n"], 0),
        ("Mean score", d.mean, paper["mean"], 2),
        ("SD", d.sd, paper["sd"], 2),
        ("Ratings above 50 (n)", d.n_above_50, paper["n_above_50"], 0),
        ("Ratings above 50 (%)", 100 * d.share_above_50, 100 * paper["share_above_50"], 1),
        ("Lowest rater mean", d.rater_mean_min, paper["rater_mean_min"], 2),
        ("Highest rater mean", d.rater_mean_max, paper["rater_mean_max"], 2),
        ("Uppercase mean", float(cases.loc["Uppercase", "mean"]), paper["uppercase_mean"], 1),
        ("Uppercase SD", float(cases.loc["Uppercase", "sd"]), paper["uppercase_sd"], 1),
        ("Lowercase mean", float(cases.loc["Lowercase", "mean"]), paper["lowercase_mean"], 1),
        ("Lowercase SD", float(cases.loc["Lowercase", "sd"]), paper["lowercase_sd"], 1),
        ("Lowest character mean", float(d.by_character["mean"].min()), paper["character_mean_min"], 2),
        ("Highest character mean", float(d.by_character["mean"].max()), paper["character_mean_max"], 2),
    ]


def rating_rows(ratings: pd.DataFrame) -> list[dict]:
    """Sec. V-C: the human-likeness scores, including the three highest and lowest characters."""
    source = SIMULATED if provenance_of(ratings).simulated else COHORT
    d = describe_ratings(ratings)
    rows = [_row("V-C ratings", name, paper, value, decimals, source)
            for name, value, paper, decimals in paper_rating_rows(d)]
    for which in ("highest", "lowest"):
        paper = ", ".join(get_character(c).glyph for c in PAPER_RATINGS[which])
        mine = ", ".join(d.extremes(which)["glyph"])
        rows.append(_row("V-C ratings", f"three {which}-rated characters", paper, mine, None, source))
    return rows


def questionnaire_rows(questionnaire: dict, simulated: bool) -> list[dict]:
    """Tables III and IV: mean and SD of each Likert item (``questionnaire``:
    :func:`hlstudy.analyses.describe.describe_questionnaire`)."""
    source = SIMULATED if simulated else COHORT
    rows = []
    for label, table, mean, sd in PAPER_LIKERT.values():
        item = questionnaire.get("items", {}).get(label)
        if item is None:
            continue
        section = "Table III" if table == "influencing_factors" else "Table IV"
        rows.append(_row(section, f"{label} mean", mean, item["mean"], 2, source))
        rows.append(_row(section, f"{label} SD", sd, item["sd"], 2, source))
    return rows


def results_vs_paper(summaries: dict, *, ratings: pd.DataFrame | None = None,
                     questionnaire: dict | None = None) -> pd.DataFrame:
    """Every printed number of the paper's results beside the reproduced value.

    Parameters
    ----------
    summaries : dict
        :func:`hlstudy.dataset_summaries` of the demonstration and generated frames.
    ratings : DataFrame, optional
        The ratings (their provenance says whether they are simulated).
    questionnaire : dict, optional
        :func:`hlstudy.analyses.describe.describe_questionnaire` of the same cohorts.

    Returns
    -------
    DataFrame
        section, quantity, paper, reproduced (both as printed), match, source.

    Examples
    --------
    >>> import hlstudy as hl
    >>> summaries = hl.dataset_summaries(hl.load_demonstrations(), hl.load_generated())
    >>> frame = hl.results_vs_paper(summaries, ratings=hl.load_ratings())
    >>> frame.groupby("source", sort=False)["match"].sum().to_dict()
    {'dataset': 36, 'SIMULATED cohort': 2}
    """
    rows = dataset_rows(summaries)
    if ratings is not None and len(ratings):
        rows += rating_rows(ratings)
    if questionnaire:
        rows += questionnaire_rows(questionnaire, provenance_of(ratings).simulated if ratings is not None else False)
    return pd.DataFrame(rows, columns=["section", "quantity", "paper", "reproduced", "match", "source"])
