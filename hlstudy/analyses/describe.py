"""Descriptive results of the rating cohorts and questionnaires (the paper's Sec. V-C, V-D).

Pure functions of tidy frames (:func:`hlstudy.load_ratings`, :func:`hlstudy.load_questionnaires`)
that return small result objects, frames or dicts; tables and reports are written
elsewhere (:mod:`hlstudy.products.ratings`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from hlstudy.analyses.likert import likert_model, likert_summary, reference_item
from hlstudy.characters import CASES, CHAR_IDS, get_character
from hlstudy.cohorts.questionnaires import Item
from hlstudy.cohorts.study import StudyRatings
from hlstudy.models.clmm import CumulativeLinkMixedFit
from hlstudy.provenance import Provenance, provenance_of
from hlstudy.results import Result
from hlstudy.scale import NEUTRAL_SCORE


@dataclass(frozen=True, repr=False)
class RatingsDescription(Result):
    """What :func:`describe_ratings` found.

    Attributes
    ----------
    n, mean, sd, median : float
        Over all ratings (SD with ddof 1); ``n`` an int.
    n_above_50, share_above_50 : int, float
        Ratings strictly above the neutral 50, as in the paper.
    by_rater : DataFrame
        Index the rater: ``mean``, ``sd``, ``n``.
    by_case : DataFrame
        Index ``Uppercase``, ``Lowercase``: ``mean``, ``sd``, ``n``.
    by_character : DataFrame
        Index the character (registry order): ``glyph``, ``mean``, ``sd``, ``median``,
        ``iqr`` (75th - 25th percentile), ``n``.
    provenance : Provenance
        The ratings' (SIMULATED stays marked).
    """

    n: int
    mean: float
    sd: float
    median: float
    n_above_50: int
    share_above_50: float
    by_rater: pd.DataFrame
    by_case: pd.DataFrame
    by_character: pd.DataFrame
    provenance: Provenance = field(default_factory=Provenance)

    @property
    def n_raters(self) -> int:
        """Raters with at least one rating."""
        return int(len(self.by_rater))

    @property
    def rater_mean_min(self) -> float:
        """The lowest rater mean."""
        return float(self.by_rater["mean"].min())

    @property
    def rater_mean_max(self) -> float:
        """The highest rater mean."""
        return float(self.by_rater["mean"].max())

    def extremes(self, which: str = "highest", count: int = 3) -> pd.DataFrame:
        """The ``count`` characters with the highest (or lowest) mean: char_id, glyph, mean."""
        means = self.by_character["mean"].sort_values(kind="stable")
        chosen = means.index[::-1][:count] if which == "highest" else means.index[:count]
        return pd.DataFrame({"char_id": list(chosen), "glyph": self.by_character.loc[chosen, "glyph"].tolist(),
                             "mean": [float(means[c]) for c in chosen]})

    def to_dict(self) -> dict:
        """Every statistic as plain Python values (the ``hlstudy ratings describe --json`` layout)."""
        def rows(frame: pd.DataFrame, keys: tuple[str, ...]) -> dict:
            return {str(name): {k: (int(r[k]) if k == "n" else float(r[k])) for k in keys}
                    for name, r in frame.iterrows()}

        return {
            "n": self.n, "mean": self.mean, "sd": self.sd, "median": self.median,
            "n_above_50": self.n_above_50, "share_above_50": self.share_above_50, "n_raters": self.n_raters,
            "rater_mean_min": self.rater_mean_min, "rater_mean_max": self.rater_mean_max,
            "by_case": rows(self.by_case, ("mean", "sd", "n")),
            "by_character": rows(self.by_character, ("mean", "sd", "median", "iqr", "n")),
            "highest": self.extremes("highest").to_dict(orient="records"),
            "lowest": self.extremes("lowest").to_dict(orient="records"),
        }


def _character_order(values: pd.Series) -> list[str]:
    present = set(values)
    registry = [c for c in CHAR_IDS if c in present]
    return registry + sorted(present - set(registry))


def _glyph(char_id: str) -> str:
    return get_character(char_id).glyph if char_id in CHAR_IDS else char_id


def describe_ratings(data: pd.DataFrame, *, score: str = "score", rater: str = "rater_key",
                     character: str = "char_id", case: str = "case") -> RatingsDescription:
    """Overall, per-rater, per-case and per-character statistics of 0-100 scores.

    Parameters
    ----------
    data : DataFrame
        One row per rating.
    score, rater, character, case : str
        Its columns (``case`` may be absent: ``by_case`` is then empty).

    Returns
    -------
    RatingsDescription
        Scalars (``mean``, ``sd``, ``share_above_50``, ...) and frames (``by_rater``,
        ``by_case``, ``by_character``); ``to_dict()`` for JSON.

    Notes
    -----
    "Above 50" is strictly greater than the neutral midpoint, as in the paper (Sec. V-C).
    SD with ddof = 1; IQR from linear-interpolation percentiles (numpy's default).

    Examples
    --------
    >>> import hlstudy as hl
    >>> d = hl.describe_ratings(hl.load_ratings())
    >>> d.n, round(d.mean, 2), round(d.sd, 2), d.n_above_50
    (1092, 72.04, 22.5, 897)
    >>> toy = pd.DataFrame({"who": ["a", "a", "b", "b"], "char": ["A_Uppercase", "A_Lowercase"] * 2,
    ...                     "case": ["Uppercase", "Lowercase"] * 2, "score": [40., 60., 80., 100.]})
    >>> d = describe_ratings(toy, rater="who", character="char")
    >>> d.n_above_50, d.rater_mean_max, d.by_case["mean"].tolist()
    (3, 90.0, [60.0, 80.0])
    """
    for column in (score, rater, character):
        if column not in data.columns:
            raise ValueError(f"no column {column!r} in the ratings (columns: {list(data.columns)})")
    scores = data[score]
    by_rater = data.groupby(rater)[score]
    rater_frame = pd.DataFrame({"mean": by_rater.mean(), "sd": by_rater.std(ddof=1), "n": by_rater.size()})
    case_rows = {}
    if case in data.columns:
        for level in CASES:
            g = scores[data[case] == level]
            case_rows[level] = {"mean": float(g.mean()), "sd": float(g.std(ddof=1)), "n": int(g.size)}
    case_frame = pd.DataFrame.from_dict(case_rows, orient="index", columns=["mean", "sd", "n"])
    case_frame.index.name = case
    ids = data[character].astype(str)
    grouped = scores.groupby(ids)
    char_rows = {}
    for char_id in _character_order(ids):
        g = grouped.get_group(char_id)
        q1, q3 = np.percentile(g, [25, 75])
        char_rows[char_id] = {"glyph": _glyph(char_id), "mean": float(g.mean()), "sd": float(g.std(ddof=1)),
                              "median": float(g.median()), "iqr": float(q3 - q1), "n": int(g.size)}
    char_frame = pd.DataFrame.from_dict(char_rows, orient="index",
                                        columns=["glyph", "mean", "sd", "median", "iqr", "n"])
    char_frame.index.name = "char_id"
    return RatingsDescription(
        n=int(scores.size), mean=float(scores.mean()), sd=float(scores.std(ddof=1)), median=float(scores.median()),
        n_above_50=int((scores > NEUTRAL_SCORE).sum()), share_above_50=float((scores > NEUTRAL_SCORE).mean()),
        by_rater=rater_frame, by_case=case_frame, by_character=char_frame, provenance=provenance_of(data))


def codebook_of(likert: pd.DataFrame) -> dict[str, Item]:
    """The codebook a Likert frame implies (items in order of appearance, their label and table).

    >>> codebook_of(pd.DataFrame({"item": ["q1"], "label": ["Trust"], "table": ["collaboration"]}))["q1"].label
    'Trust'
    """
    first = likert.drop_duplicates("item")
    return {str(r.item): Item(str(r.item), str(r.label), str(r.table), None) for r in first.itertuples()}


#: The Likert tables the cumulative link models are fitted to, by the paper's table numbers.
MODEL_TABLES = {"III": "influencing_factors", "IV": "collaboration", "all": None}


def questionnaire_model(likert: pd.DataFrame, table: str = "all", codebook: dict[str, Item] | None = None, *,
                        nagq: int = 1) -> CumulativeLinkMixedFit:
    """``answer ~ item + (1 | rater)`` (:func:`hlstudy.likert_model`) for one set of items:
    ``table`` ``III`` (influencing factors), ``IV`` (collaboration) or ``all``.  The reference
    item is the set's first in codebook order; raters of different cohorts are different
    raters.

    >>> import hlstudy as hl
    >>> reference_item(questionnaire_model(hl.load_questionnaires(), "IV"))
    'q_prefer_humanlike'
    """
    codebook = codebook if codebook is not None else codebook_of(likert)
    order = [c for c, it in codebook.items() if it.kind == "likert"]
    rows = likert if MODEL_TABLES[table] is None else likert[likert["table"] == MODEL_TABLES[table]]
    rows = rows.assign(rater_key=rows["cohort"].astype(str) + "/" + rows["rater"].astype(str)
                       if "cohort" in rows else rows["rater"].astype(str))
    present = set(rows["item"])
    return likert_model(rows, answer="score", item="item", rater="rater_key",
                        items=[i for i in order if i in present], nagq=nagq)


def questionnaire_models(likert: pd.DataFrame, codebook: dict[str, Item] | None = None, *,
                         nagq: int = 1) -> dict[str, CumulativeLinkMixedFit]:
    """:func:`questionnaire_model` for Table III's items, Table IV's and all eight, keyed
    ``III``, ``IV``, ``all`` (a set with fewer than two items is left out).

    >>> import hlstudy as hl
    >>> models = questionnaire_models(hl.load_questionnaires())
    >>> sorted(models), reference_item(models["IV"])
    (['III', 'IV', 'all'], 'q_prefer_humanlike')
    """
    codebook = codebook if codebook is not None else codebook_of(likert)
    return {name: questionnaire_model(likert, name, codebook, nagq=nagq) for name, table in MODEL_TABLES.items()
            if (likert if table is None else likert[likert["table"] == table])["item"].nunique() >= 2}


def describe_questionnaire(likert: pd.DataFrame, codebook: dict[str, Item] | None = None, *,
                           models: bool = False) -> dict:
    """Questionnaire results as the paper reports them (Tables III and IV).

    Parameters
    ----------
    likert : DataFrame
        One row per (rater, item): ``cohort``, ``rater``, ``item``, ``label``, ``table``,
        ``score`` (:func:`hlstudy.load_questionnaires`).
    codebook : dict, optional
        The items' order and tables (default: as they appear in ``likert``).

    Returns
    -------
    dict
        ``items`` (per label: mean, SD, n, median, table); ``friedman`` (the influencing
        factors: chi2, df, p, Kendall's W, Holm-corrected pairwise Wilcoxon tests);
        ``cronbach_alpha`` (the collaboration items, with pingouin's 95 % CI); with
        ``models``, ``item_models``: the cumulative link mixed models of
        :func:`questionnaire_models` (``III``, ``IV``, ``all``) as plain numbers.

    Examples
    --------
    >>> import hlstudy as hl
    >>> q = hl.describe_questionnaire(hl.load_questionnaires())
    >>> round(q["items"]["Trust"]["mean"], 2), q["friedman"]["n"], q["friedman"]["df"]
    (3.29, 21, 3)
    """
    codebook = codebook if codebook is not None else codebook_of(likert)
    summary = item_summary(likert, codebook)
    out = {"items": {row.label: {"mean": float(row.mean), "sd": float(row.sd), "n": int(row.n),
                                 "median": float(row.median), "table": row.table, "item": row.Index}
                     for row in summary.itertuples()}}
    tables = set(summary["table"])
    if "influencing_factors" in tables:
        out["friedman"] = friedman_factors(likert, codebook)
    if "collaboration" in tables:
        out["cronbach_alpha"] = cronbach_alpha(likert, codebook)
    if models:
        out["item_models"] = {name: {**likert_summary(model), "reference_label": codebook[reference_item(model)].label}
                              for name, model in questionnaire_models(likert, codebook).items()}
    return out


def item_summary(likert: pd.DataFrame, codebook: dict[str, Item]) -> pd.DataFrame:
    """Mean, SD (ddof 1), n and median per Likert item, in codebook order.

    >>> import hlstudy as hl
    >>> from hlstudy.cohorts.questionnaires import read_codebook
    >>> from hlstudy.paths import ProjectPaths
    >>> book = read_codebook(ProjectPaths.discover().codebook)
    >>> item_summary(hl.load_questionnaires(), book)["mean"].round(2).head(2).tolist()
    [3.71, 3.57]
    """
    order = [c for c, it in codebook.items() if it.kind == "likert"]
    grouped = likert.groupby("item")["score"]
    out = pd.DataFrame({"mean": grouped.mean(), "sd": grouped.std(ddof=1), "n": grouped.size(),
                        "median": grouped.median()}).reindex([c for c in order if c in grouped.groups])
    out.insert(0, "label", [codebook[c].label for c in out.index])
    out.insert(1, "table", [codebook[c].table for c in out.index])
    out.index.name = "item"
    return out


def _complete_wide(likert: pd.DataFrame, items: list[str]) -> pd.DataFrame:
    key = likert["cohort"].astype(str) + "/" + likert["rater"].astype(str)
    wide = likert.assign(rater_key=key).pivot(index="rater_key", columns="item", values="score")
    return wide.reindex(columns=items).dropna()


def friedman_factors(likert: pd.DataFrame, codebook: dict[str, Item],
                     table: str = "influencing_factors") -> dict:
    """Friedman test across the items of ``table`` plus Holm-corrected pairwise Wilcoxon tests.

    Raters with any of these items unanswered are left out (counted in ``n``).  Uses
    pingouin (``friedman``, ``pairwise_tests(parametric=False, padjust="holm")``), which
    follow R's ``friedman.test`` and ``pairwise.wilcox.test(paired=TRUE, p.adjust="holm")``.
    """
    import pingouin as pg

    items = [c for c, it in codebook.items() if it.table == table and it.kind == "likert"]
    wide = _complete_wide(likert, items)
    long = wide.reset_index().melt(id_vars="rater_key", var_name="item", value_name="score")
    fried = pg.friedman(data=long, dv="score", within="item", subject="rater_key")
    pairs = pg.pairwise_tests(data=long, dv="score", within="item", subject="rater_key",
                              parametric=False, padjust="holm")
    label = {c: codebook[c].label for c in items}
    return {
        "n": int(len(wide)),
        "chi2": float(fried["Q"].iloc[0]),
        "df": int(fried["ddof1"].iloc[0]),
        "p": float(fried["p_unc"].iloc[0]),
        "kendall_w": float(fried["W"].iloc[0]),
        "pairwise": [
            {"a": label[r["A"]], "b": label[r["B"]], "W": float(r["W_val"]),
             "p": float(r["p_unc"]), "p_holm": float(r["p_corr"])}
            for _, r in pairs.iterrows()
        ],
    }


def cronbach_alpha(likert: pd.DataFrame, codebook: dict[str, Item],
                   table: str = "collaboration") -> dict:
    """Cronbach's alpha of the items of ``table`` (complete cases) with pingouin's 95 % CI."""
    import pingouin as pg

    items = [c for c, it in codebook.items() if it.table == table and it.kind == "likert"]
    wide = _complete_wide(likert, items)
    alpha, ci = pg.cronbach_alpha(data=wide)
    return {"alpha": float(alpha), "ci95": [float(ci[0]), float(ci[1])], "n": int(len(wide)),
            "items": [codebook[c].label for c in items]}


def demographics_summary(other: pd.DataFrame, codebook: dict[str, Item]) -> dict:
    """The demographic items of one cohort: numeric ones as n, min, max, mean, SD (ddof 1);
    categorical ones as counts per answer (lower-cased).  Items nobody answered are absent.

    >>> book = {"age": Item("age", "Age", "demographics", None, kind="numeric"),
    ...         "gender": Item("gender", "Gender", "demographics", None, kind="categorical")}
    >>> d = demographics_summary(pd.DataFrame({"age": [21.0, 25.0], "gender": ["Male", "female"]}), book)
    >>> d["age"]["mean"], d["gender"]["counts"]
    (23.0, {'female': 1, 'male': 1})
    """
    out: dict[str, dict] = {}
    for column, item in codebook.items():
        if item.table != "demographics" or column not in other.columns:
            continue
        values = other[column].dropna()
        if values.empty:
            continue
        if item.kind == "numeric":
            numbers = values.astype(float)
            out[column] = {"label": item.label, "kind": "numeric", "n": int(numbers.size),
                           "min": float(numbers.min()), "max": float(numbers.max()), "mean": float(numbers.mean()),
                           "sd": float(numbers.std(ddof=1)) if numbers.size > 1 else float("nan")}
        else:
            counts = values.astype(str).str.strip().str.lower().value_counts()
            out[column] = {"label": item.label, "kind": "categorical", "n": int(values.size),
                           "counts": {str(k): int(v) for k, v in sorted(counts.items())}}
    return out


def questionnaire_summary(study: StudyRatings, *, models: bool = False) -> dict | None:
    """:func:`describe_questionnaire` of a study's Likert answers (None when it has none);
    ``models`` adds the cumulative link mixed models of the items.

    >>> from hlstudy.cohorts import load_study
    >>> from hlstudy.paths import ProjectPaths
    >>> questionnaire_summary(load_study(ProjectPaths.discover()))["items"]["Trust"]["n"]
    21
    """
    return describe_questionnaire(study.likert, study.codebook, models=models) if len(study.likert) else None
