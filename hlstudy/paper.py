"""The paper's published results, and every number of its results section beside the value
reproduced from the data.

``PAPER_RATINGS``, ``PAPER_LIKERT``, ``PAPER_DEMOGRAPHICS``: what the paper prints (Sec. V-C,
V-D; Tables III and IV; the second study's participants).  :func:`paper_comparison` gives one
row per printed number: section, quantity, the paper's value, this analysis's value (at the
paper's printed precision), whether they match, and where the value comes from: ``dataset``
(the public demonstration files, a real reproduction) or ``SIMULATED cohort`` (the ratings
and questionnaires of a simulated cohort: agreement there shows the simulator's
calibration, not a reproduction of the study).
"""

from __future__ import annotations

import pandas as pd

from hlstudy.characters import get_character
from hlstudy.provenance import provenance_of

#: The recording the paper's Fig. 3 shows (B, uppercase): participant 2, repetition 2.
FIG3_PARTICIPANT = 2
FIG3_REPETITION = 2

# The paper's results section (Sec. V-C, V-D; Tables III and IV).
PAPER_RATINGS = {
    "n": 1092, "mean": 71.50, "sd": 22.56, "n_above_50": 887, "share_above_50": 0.812,
    "rater_mean_min": 50.02, "rater_mean_max": 96.15,
    "uppercase_mean": 72.0, "uppercase_sd": 22.4, "lowercase_mean": 71.0, "lowercase_sd": 22.7,
    "character_mean_min": 57.43, "character_mean_max": 83.95,
    "highest": {"O_Lowercase": 83.95, "S_Uppercase": 82.38, "C_Lowercase": 81.76},
    "lowest": {"F_Uppercase": 57.43, "J_Lowercase": 58.95, "K_Lowercase": 61.05},
}
PAPER_LIKERT = {  # column: (label, table, mean, sd)
    "q_position": ("Geometric positioning", "influencing_factors", 3.71, 0.96),
    "q_sequence": ("Trajectory sequence", "influencing_factors", 3.57, 1.03),
    "q_force": ("Applied force", "influencing_factors", 3.52, 1.03),
    "q_speed": ("Speed of motion", "influencing_factors", 2.81, 1.08),
    "q_prefer_humanlike": ("Preference for human-like behaviour", "collaboration", 3.76, 0.62),
    "q_predictability": ("Predictability", "collaboration", 3.52, 1.17),
    "q_willingness": ("Willingness to collaborate", "collaboration", 3.43, 0.87),
    "q_trust": ("Trust", "collaboration", 3.24, 0.94),
}
PAPER_DEMOGRAPHICS = {"n": 21, "male": 14, "female": 7, "age_min": 21, "age_max": 53,
                      "age_mean": 27.24, "age_sd": 8.47}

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
    from hlstudy.data.summary import paper_comparisons

    rows = []
    for (label, frame) in zip(("Table I", "Table II"), paper_comparisons(summaries).values(), strict=True):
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
    from hlstudy.cohorts.describe import describe_ratings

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
    :func:`hlstudy.cohorts.describe.describe_questionnaire`)."""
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


def paper_comparison(summaries: dict, *, ratings: pd.DataFrame | None = None,
                     questionnaire: dict | None = None) -> pd.DataFrame:
    """Every printed number of the paper's results beside the reproduced value.

    Parameters
    ----------
    summaries : dict
        :func:`hlstudy.dataset_summaries` of the demonstration and generated frames.
    ratings : DataFrame, optional
        The ratings (their provenance says whether they are simulated).
    questionnaire : dict, optional
        :func:`hlstudy.cohorts.describe.describe_questionnaire` of the same cohorts.

    Returns
    -------
    DataFrame
        section, quantity, paper, reproduced (both as printed), match, source.

    Examples
    --------
    >>> import hlstudy as hl
    >>> summaries = hl.dataset_summaries(hl.load_demonstrations(), hl.load_generated())
    >>> frame = hl.paper_comparison(summaries, ratings=hl.load_ratings())
    >>> frame.groupby("source", sort=False)["match"].sum().to_dict()
    {'dataset': 36, 'SIMULATED cohort': 2}
    """
    rows = dataset_rows(summaries)
    if ratings is not None and len(ratings):
        rows += rating_rows(ratings)
    if questionnaire:
        rows += questionnaire_rows(questionnaire, provenance_of(ratings).simulated if ratings is not None else False)
    return pd.DataFrame(rows, columns=["section", "quantity", "paper", "reproduced", "match", "source"])
