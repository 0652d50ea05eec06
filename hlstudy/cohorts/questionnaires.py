"""Questionnaires: the codebook, the responses of each cohort, and their summaries.

``questionnaires/codebook.toml`` maps each response column to a label, the table it belongs
to (``influencing_factors`` = the paper's Table III, ``collaboration`` = Table IV,
``demographics``), its scale and whether it is reversed::

    [items.q_position]
    label = "Geometric positioning"
    table = "influencing_factors"
    scale = [1, 5]
    reversed = false
    prompt = "The geometric positioning of the strokes influenced my judgement."

``prompt`` (the statement shown to a rater; default: the label) and ``anchors`` (the answer
labels from min to max; default: ``[defaults] anchors``) are what ``hlstudy experiment
build`` puts on the questionnaire pages.  Demographic items have ``kind = "numeric"`` or
``kind = "categorical"`` instead of a scale.
A cohort's answers live in its folder, ``ratings/<cohort>/questionnaire.csv`` (one row per
rater, a ``rater`` column and one column per codebook item answered), written by
``hlstudy cohort add`` from whatever export the answers came in (:func:`answers_to_responses`).
A reversed item is scored ``min + max - answer``.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.cohorts.formats.text import numbers_or_error
from hlstudy.display import agree
from hlstudy.errors import InputFileError
from hlstudy.escaping import from_spreadsheet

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
    prompt: str = ""
    anchors: tuple[str, ...] = ()
    options: tuple[str, ...] = ()  # a categorical item's answers, for the experiment's form
    range: tuple[float, float] | None = None  # a numeric item's accepted answers, for the form
    html: bool = False  # the prompt is HTML the lab wrote (else it is shown as text)
    preamble: str = ""  # the question above the item's table's page ([tables.<table>] preamble)

    @property
    def statement(self) -> str:
        """What a rater is asked: the prompt, else the label.

        >>> Item("q", "Trust", "collaboration", (1, 5)).statement
        'Trust'
        """
        return self.prompt or self.label


#: Every key an item may have, with what its value must be (the codebook's schema).
ITEM_KEYS = {"label": "a non-empty text", "table": "a non-empty text", "kind": "likert, numeric or categorical",
             "scale": "[min, max], two whole numbers with min < max", "reversed": "true or false",
             "prompt": "a text", "anchors": "a list of texts, one per answer", "options": "a list of texts",
             "range": "[min, max], two finite numbers with min < max", "html": "true or false"}
KINDS = ("likert", "numeric", "categorical")


def _codebook_error(path: Path, key: str, value: object) -> InputFileError:
    shown = repr(value) if len(repr(value)) <= 60 else repr(value)[:57] + "..."
    expected = ITEM_KEYS.get(key.rsplit(".", 1)[-1], "a table of [items.NAME] tables")
    return InputFileError(path, f"{key} must be {expected}, got {shown} (a {type(value).__name__})")


def _text(path: Path, key: str, value: object, required: bool = True) -> str:
    if not isinstance(value, str) or (required and not value.strip()):
        raise _codebook_error(path, key, value)
    return value


def _flag(path: Path, key: str, value: object) -> bool:
    if not isinstance(value, bool):  # "false" in quotes is a text, and a text is true: refuse it
        raise _codebook_error(path, key, value)
    return value


def _pair(path: Path, key: str, value: object, whole: bool) -> tuple[float, float]:
    kinds = int if whole else int | float
    if not (isinstance(value, list) and len(value) == 2 and all(isinstance(v, kinds) and not isinstance(v, bool)
                                                                  and math.isfinite(v) for v in value)
            and value[0] < value[1]):
        raise _codebook_error(path, key, value)
    return value[0], value[1]


def _preambles(path: Path, tables: object) -> dict[str, str]:
    """``[tables.<table>] preamble = "..."``: the question shown above a table's items."""
    if not isinstance(tables, dict):
        raise _codebook_error(path, "tables", tables)
    found = {}
    for table, entry in tables.items():
        if not isinstance(entry, dict) or set(entry) - {"preamble"}:
            raise InputFileError(path, f"[tables.{table}] may only hold preamble = \"...\"")
        found[table] = _text(path, f"tables.{table}.preamble", entry.get("preamble", ""), required=False)
    return found


def read_codebook(path: str | Path) -> dict[str, Item]:
    """The codebook as ``{column: Item}``, in file order, checked against its schema
    (:data:`ITEM_KEYS`: types, finite scales and ranges, booleans as booleans); an error names
    the key (``items.q_trust.reversed``).

    >>> from hlstudy.paths import ProjectPaths
    >>> list(read_codebook(ProjectPaths.discover().codebook))[:2]
    ['q_position', 'q_sequence']
    """
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InputFileError(path, f"cannot read the codebook: {exc}") from None
    unknown = sorted(set(doc) - {"defaults", "items", "tables"})
    if unknown:
        raise InputFileError(path, f"unknown top-level key {unknown[0]!r}: the codebook has [defaults], [tables.*] "
                                   "and [items.*]")
    preambles = _preambles(path, doc.get("tables", {}))
    defaults = doc.get("defaults", {})
    if not isinstance(defaults, dict) or set(defaults) - {"anchors"}:
        raise InputFileError(path, "[defaults] may only hold anchors = [...]")
    default_anchors = defaults.get("anchors", [])
    entries = doc.get("items", {})
    if not isinstance(entries, dict):
        raise _codebook_error(path, "items", entries)
    items: dict[str, Item] = {}
    for column, entry in entries.items():
        where = f"items.{column}"
        if not isinstance(entry, dict):
            raise InputFileError(path, f"{where} must be a table ([{where}] with label, table, ...), got {entry!r}")
        extra = sorted(set(entry) - set(ITEM_KEYS))
        if extra:
            raise InputFileError(path, f"{where}.{extra[0]}: unknown key; an item has {', '.join(ITEM_KEYS)}")
        for key in ("label", "table"):
            if key not in entry:
                raise InputFileError(path, f"item {column!r} has no {key!r}")
        label, table = _text(path, f"{where}.label", entry["label"]), _text(path, f"{where}.table", entry["table"])
        kind = entry.get("kind", "likert")
        if kind not in KINDS:
            raise _codebook_error(path, f"{where}.kind", kind)
        reversed_, html = (_flag(path, f"{where}.{k}", entry.get(k, False)) for k in ("reversed", "html"))
        prompt = _text(path, f"{where}.prompt", entry.get("prompt", ""), required=False)
        scale, anchors = None, ()
        if kind == "likert":
            if "scale" not in entry:
                raise InputFileError(path, f"item {column!r}: scale must be [min, max]")
            low, high = _pair(path, f"{where}.scale", entry["scale"], whole=True)
            scale = (int(low), int(high))
            anchors = entry.get("anchors", default_anchors)
            if anchors and (not isinstance(anchors, list) or len(anchors) != scale[1] - scale[0] + 1
                            or not all(isinstance(a, str) and a.strip() for a in anchors)):
                raise InputFileError(path, f"item {column!r}: anchors must be {scale[1] - scale[0] + 1} texts, one "
                                           f"per answer {scale[0]}..{scale[1]}")
        options = entry.get("options", []) if kind == "categorical" else []
        if not (isinstance(options, list) and all(isinstance(o, str) and o.strip() for o in options)):
            raise InputFileError(path, f"item {column!r}: options must be a list of texts")
        bounds = _pair(path, f"{where}.range", entry["range"], whole=False) if kind == "numeric" and \
            entry.get("range") is not None else None
        items[column] = Item(column, label, table, scale, reversed_, kind, prompt,
                             tuple(anchors) if kind == "likert" else (), tuple(options),
                             (float(bounds[0]), float(bounds[1])) if bounds else None, html,
                             preambles.get(table, ""))
    orphans = sorted(set(preambles) - {i.table for i in items.values()})
    if orphans:
        raise InputFileError(path, f"tables.{orphans[0]}: no item has table = {orphans[0]!r}")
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


def answers_to_responses(answers: pd.DataFrame, codebook: dict[str, Item], *, invalid: str = "refuse") -> pd.DataFrame:
    """Raw answers (one row per rater and item, as any export reader gives them) as the
    canonical questionnaire: one row per rater, one column per codebook item answered.

    Likert answers must be whole numbers on the item's scale (a jsPsych ``survey-likert``
    option index ``i`` is the answer ``scale_min + i``); numeric items must be numbers;
    categorical answers are kept as text.  A numeric answer outside the item's ``range`` or a
    categorical one that is none of its ``options`` (case aside) is an error, or with
    ``invalid="missing"`` left empty and counted in ``attrs["invalid_answers"]``.  An answer
    given twice is an error.  Every error names the file, row and column of the export.

    >>> book = {"q_trust": Item("q_trust", "Trust", "collaboration", (1, 5))}
    >>> raw = pd.DataFrame({"rater": ["R1"], "item": ["q_trust"], "text": ["2"], "index_based": [True],
    ...                     "file": ["x.csv"], "row": [1], "line": [2], "column": ["response"]})
    >>> answers_to_responses(raw, book)["q_trust"].tolist()
    [3]
    """
    from hlstudy.cohorts.formats.text import parse_number

    duplicated = answers.duplicated(["rater", "item"], keep=False)
    if duplicated.any():
        first = answers[duplicated].iloc[0]
        rows = ", ".join(str(r) for r in answers.loc[duplicated & (answers["rater"] == first["rater"])
                                                     & (answers["item"] == first["item"]), "row"])
        raise InputFileError(first["file"], f"rater {first['rater']!r} answered {first['item']} more than once "
                                            f"(rows {rows})", row=int(first["row"]), column=str(first["column"]))
    raters = list(dict.fromkeys(answers["rater"]))
    columns: dict[str, list] = {}
    left_out = 0

    def refuse_or_count(r, message: str, where: dict) -> None:
        nonlocal left_out
        if invalid != "missing":
            raise InputFileError(r.file, message + " (--invalid-answers missing keeps it as missing)", **where)
        left_out += 1
    for column, item in codebook.items():
        mine = answers[answers["item"] == column]
        if mine.empty:
            continue
        values: dict[str, object] = {}
        for r in mine.itertuples(index=False):
            where = {"row": int(r.row), "column": str(r.column), "line": int(r.line)}
            text = str(r.text).strip()
            if item.kind == "categorical":
                allowed = {o.casefold() for o in item.options}
                if text and allowed and text.casefold() not in allowed:
                    refuse_or_count(r, f"answer {text[:40]!r} to {column} is none of the codebook's options "
                                       f"{list(item.options)}", where)
                    text = ""
                values[r.rater] = text or None
                continue
            try:
                number = parse_number(text, decimal_comma=True)
            except ValueError:
                raise InputFileError(r.file, f"not a number: {text!r}", **where) from None
            if item.kind == "numeric" and item.range is not None and not np.isnan(number) and \
                    not item.range[0] <= number <= item.range[1]:
                refuse_or_count(r, f"answer {text!r} to {column} is outside the codebook's range "
                                   f"{item.range[0]:g}-{item.range[1]:g}", where)
                number = np.nan
            if item.kind == "numeric" or np.isnan(number):
                values[r.rater] = None if np.isnan(number) else number
                continue
            lo, hi = item.scale
            answer = lo + number if r.index_based else number
            if answer != round(answer) or not lo <= answer <= hi:
                shown = f"option index {text}" if r.index_based else repr(text)
                raise InputFileError(r.file, f"answer {shown} is not a whole number on the {lo}-{hi} scale of "
                                             f"{column}", **where)
            values[r.rater] = int(answer)
        columns[column] = [values.get(rater) for rater in raters]
    frame = pd.DataFrame({"rater": raters, **columns})
    for column, item in codebook.items():
        if column in frame and item.kind == "likert":
            frame[column] = frame[column].astype("Int64")
    frame.attrs["invalid_answers"] = left_out
    return frame


def read_responses(path: str | Path, codebook: dict[str, Item], cohort: str = "") -> Responses:
    """Read a cohort's canonical ``questionnaire.csv`` (a ``rater`` column and codebook items).

    >>> from hlstudy.paths import ProjectPaths
    >>> paths = ProjectPaths.discover()
    >>> book = read_codebook(paths.codebook)
    >>> read_responses(paths.ratings / "simulated-paper" / "questionnaire.csv", book).likert.shape
    (168, 7)
    """
    path = Path(path)
    try:
        raw = pd.read_csv(path, dtype=str, keep_default_na=False)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise InputFileError(path, f"cannot read: {exc}") from None
    raw = raw.apply(from_spreadsheet)  # written spreadsheet-safe by cohort add
    if list(raw.columns[:1]) != ["rater"]:
        raise InputFileError(path, "the first column must be 'rater' (a canonical questionnaire file)")
    unknown = [c for c in raw.columns[1:] if c not in codebook]
    if unknown:
        raise InputFileError(path, f"{agree(len(unknown), 'column')} {unknown} "
                                   f"{agree(len(unknown), 'is', 'are')} not in the codebook; its items: "
                                   f"{', '.join(codebook)}", column=unknown[0])
    if raw["rater"].duplicated().any():
        row = int(np.flatnonzero(raw["rater"].duplicated().to_numpy())[0]) + 1
        raise InputFileError(path, "rater appears twice", row=row, column="rater")
    rows, other = [], {"cohort": cohort, "rater": raw["rater"].str.strip()}
    n_missing = 0
    for column in raw.columns[1:]:
        item = codebook[column]
        if item.kind == "categorical":
            other[column] = raw[column].str.strip().replace("", np.nan)
            continue
        values = numbers_or_error(path, raw[column], column, decimal_comma=False)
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
        for rater, answer in zip(raw["rater"].str.strip()[present], values[present], strict=True):
            rows.append((cohort, rater, column, item.label, item.table, answer,
                         lo + hi - answer if item.reversed else answer))
    likert = pd.DataFrame(rows, columns=["cohort", "rater", "item", "label", "table", "answer", "score"])
    return Responses(likert=likert, other=pd.DataFrame(other), n_missing=n_missing)
