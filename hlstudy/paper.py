"""Every number of the paper's results section beside the value reproduced from the data.

One row per printed number: section, quantity, the paper's value, this analysis's value
(at the paper's printed precision), whether they match, and where the value comes from:
``dataset`` (the public demonstration files, a real reproduction) or ``SIMULATED cohort``
(the ratings and questionnaires of a simulated cohort: agreement there shows the
simulator's calibration, not a reproduction of the study).
"""

from __future__ import annotations

import pandas as pd

from hlstudy.characters import get_character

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
    from hlstudy.data.summary import PAPER_TABLE_1, PAPER_TABLE_1_TEXT, PAPER_TABLE_2, comparison_frame

    rows = []
    for label, summary, paper, extra in (("Table I", summaries["table1"], PAPER_TABLE_1, PAPER_TABLE_1_TEXT),
                                         ("Table II", summaries["table2"], PAPER_TABLE_2, None)):
        frame = comparison_frame(summary, paper, extra)
        for r in frame.itertuples():
            quantity = f"{r.metric} {r.statistic}".replace(" value", "")
            rows.append(_row(label, quantity, r.paper, r.value, int(r.decimals), DATASET))
    return rows


def rating_rows(ratings: pd.DataFrame, simulated: bool) -> list[dict]:
    """Sec. V-C: the human-likeness scores, including the three highest and lowest characters."""
    from hlstudy.cohorts.describe import describe_ratings, paper_rating_rows
    from hlstudy.cohorts.simulate import PAPER_RATINGS

    source = SIMULATED if simulated else COHORT
    d = describe_ratings(ratings)
    rows = [_row("V-C ratings", name, paper, value, decimals, source)
            for name, value, paper, decimals in paper_rating_rows(d)]
    for which in ("highest", "lowest"):
        paper = ", ".join(get_character(c).glyph for c in PAPER_RATINGS[which])
        mine = ", ".join(h["glyph"] for h in d[which])
        rows.append(_row("V-C ratings", f"three {which}-rated characters", paper, mine, None, source))
    return rows


def questionnaire_rows(questionnaire: dict, simulated: bool) -> list[dict]:
    """Tables III and IV: mean and SD of each Likert item."""
    from hlstudy.cohorts.simulate import PAPER_LIKERT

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


def paper_comparison(summaries: dict, ratings: pd.DataFrame | None, questionnaire: dict | None,
                     simulated: bool) -> pd.DataFrame:
    """All rows: dataset tables, ratings and questionnaires (those the data supports).

    >>> frame = paper_comparison(dataset_summaries(human, generated), study.ratings, None, True)  # doctest: +SKIP
    >>> frame.groupby("source")["match"].mean()  # doctest: +SKIP
    """
    rows = dataset_rows(summaries)
    if ratings is not None and len(ratings):
        rows += rating_rows(ratings, simulated)
    if questionnaire:
        rows += questionnaire_rows(questionnaire, simulated)
    return pd.DataFrame(rows, columns=["section", "quantity", "paper", "reproduced", "match", "source"])
