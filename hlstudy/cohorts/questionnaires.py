"""Questionnaires: the codebook, the responses of each cohort, and their summaries.

``questionnaires/codebook.toml`` maps each response column to a label, the table it belongs
to (``influencing_factors`` = the paper's Table III, ``collaboration`` = Table IV,
``demographics``), its scale and whether it is reversed::

    [items.q_position]
    label = "Geometric positioning"
    table = "influencing_factors"
    scale = [1, 5]
    reversed = false

Demographic items have ``kind = "numeric"`` or ``kind = "categorical"`` instead of a scale.
``questionnaires/<cohort>/responses.csv``: one row per rater, a ``rater`` column and one
column per codebook item.  A reversed item is scored ``min + max - answer``.
"""

from __future__ import annotations

import io
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.cohorts.formats import RATER_ALIASES, column_key, parse_number, personal_data_columns, sniff_delimiter
from hlstudy.errors import InputFileError

LIKERT_TABLES = ("influencing_factors", "collaboration")
TABLE_TITLES = {
    "influencing_factors": "Mean Likert ratings (1-5) for factors influencing human-likeness",
    "collaboration": "Mean Likert ratings (1-5) for collaboration-related statements",
    "demographics": "Demographics of the raters",
}


@dataclass(frozen=True)
class Item:
    """One codebook entry."""

    column: str
    label: str
    table: str
    scale: tuple[int, int] | None
    reversed: bool = False
    kind: str = "likert"


def read_codebook(path: str | Path) -> dict[str, Item]:
    """The codebook as ``{column: Item}``, in file order.

    >>> list(read_codebook("questionnaires/codebook.toml"))[:2]  # doctest: +SKIP
    ['q_position', 'q_sequence']
    """
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise InputFileError(path, f"cannot read the codebook: {exc}") from None
    items: dict[str, Item] = {}
    for column, entry in doc.get("items", {}).items():
        for key in ("label", "table"):
            if key not in entry:
                raise InputFileError(path, f"item {column!r} has no {key!r}")
        kind = entry.get("kind", "likert")
        scale = entry.get("scale")
        if kind == "likert":
            if not (isinstance(scale, list) and len(scale) == 2 and scale[0] < scale[1]):
                raise InputFileError(path, f"item {column!r}: scale must be [min, max]")
            scale = (int(scale[0]), int(scale[1]))
        elif kind not in ("numeric", "categorical"):
            raise InputFileError(path, f"item {column!r}: kind must be likert, numeric or categorical")
        items[column] = Item(column, str(entry["label"]), str(entry["table"]), scale,
                             bool(entry.get("reversed", False)), kind)
    if not items:
        raise InputFileError(path, "the codebook defines no [items.*]")
    return items


@dataclass(frozen=True)
class Responses:
    """Questionnaire responses of one cohort.

    ``likert``: one row per (rater, Likert item) answered: rater, item, label, table,
    answer (as given), score (reversed items turned round).  ``other``: one row per rater
    with the numeric and categorical items.  ``n_missing``: unanswered Likert cells.
    """

    likert: pd.DataFrame
    other: pd.DataFrame
    n_missing: int


def read_responses(path: str | Path, codebook: dict[str, Item], cohort: str = "",
                   drop_personal: bool = False) -> Responses:
    """Read and check ``responses.csv`` against the codebook (file never modified).

    >>> read_responses("questionnaires/simulated-paper/responses.csv", book).likert.shape  # doctest: +SKIP
    (168, 7)
    """
    path = Path(path)
    text = path.read_bytes().decode("utf-8-sig")
    delimiter = sniff_delimiter(text.splitlines()[0] if text else "")
    raw = pd.read_csv(io.StringIO(text), sep=delimiter, dtype=str, keep_default_na=False)
    raw.columns = [c.strip() for c in raw.columns]
    personal = personal_data_columns(list(raw.columns))
    if personal and not drop_personal:
        raise InputFileError(path, f"columns that look like personal data: {personal}; remove them "
                                   "or pass --drop-personal", column=personal[0])
    raw = raw.drop(columns=personal)
    rater_cols = [c for c in raw.columns if column_key(c) in RATER_ALIASES]
    if len(rater_cols) != 1:
        raise InputFileError(path, f"need exactly one rater column, found {rater_cols}")
    rater_col = rater_cols[0]
    unknown = [c for c in raw.columns if c != rater_col and c not in codebook]
    if unknown:
        raise InputFileError(path, f"column(s) {unknown} are not in the codebook", column=unknown[0])
    if raw[rater_col].duplicated().any():
        row = int(np.flatnonzero(raw[rater_col].duplicated().to_numpy())[0]) + 1
        raise InputFileError(path, "rater appears twice", row=row, column=rater_col)
    decimal_comma = delimiter != ","
    rows, other = [], {"cohort": cohort, "rater": raw[rater_col].str.strip()}
    n_missing = 0
    for column in raw.columns:
        if column == rater_col:
            continue
        item = codebook[column]
        if item.kind == "categorical":
            other[column] = raw[column].str.strip().replace("", np.nan)
            continue
        values = []
        for i, cell in enumerate(raw[column]):
            try:
                values.append(parse_number(cell, decimal_comma))
            except ValueError:
                raise InputFileError(path, f"not a number: {cell!r}", row=i + 1, column=column) from None
        values = np.asarray(values)
        if item.kind == "numeric":
            other[column] = values
            continue
        lo, hi = item.scale
        present = ~np.isnan(values)
        bad = present & ((values < lo) | (values > hi) | (values != np.round(values)))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise InputFileError(path, f"answer {raw[column].iloc[i]!r} is not a whole number on the "
                                       f"{lo}-{hi} scale", row=i + 1, column=column)
        n_missing += int((~present).sum())
        for rater, answer in zip(raw[rater_col].str.strip()[present], values[present], strict=True):
            rows.append((cohort, rater, column, item.label, item.table, answer,
                         lo + hi - answer if item.reversed else answer))
    likert = pd.DataFrame(rows, columns=["cohort", "rater", "item", "label", "table", "answer", "score"])
    return Responses(likert=likert, other=pd.DataFrame(other), n_missing=n_missing)


def item_summary(likert: pd.DataFrame, codebook: dict[str, Item]) -> pd.DataFrame:
    """Mean, SD (ddof 1), n and median per Likert item, in codebook order.

    >>> item_summary(resp.likert, book).loc["q_position", "mean"]  # doctest: +SKIP
    3.71...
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


def load_questionnaires(questionnaire_root: str | Path, cohorts: list[str],
                        codebook: dict[str, Item]) -> pd.DataFrame:
    """The Likert answers of every named cohort that has ``<root>/<cohort>/responses.csv``
    (cohorts without a questionnaire contribute nothing)."""
    frames = [read_responses(Path(questionnaire_root) / c / "responses.csv", codebook, cohort=c).likert
              for c in cohorts if (Path(questionnaire_root) / c / "responses.csv").is_file()]
    if not frames:
        return pd.DataFrame(columns=["cohort", "rater", "item", "label", "table", "answer", "score"])
    return pd.concat(frames, ignore_index=True)
