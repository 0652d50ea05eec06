"""What every platform reader shares: raw tables, the tidy output frames, rater columns,
and deciding what each column of a survey-style export is.

A reader works in two passes.  ``load`` turns a file into :class:`RawTable` s (named
columns of text, header rows set aside) so that personal data can be looked for before
anything is interpreted.  ``interpret`` then turns the tables into an
:class:`Interpretation`: ratings (one row per rater and character) and questionnaire
answers (one row per rater and item), each row remembering where in the file it came from.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.characters import CharacterError
from hlstudy.cohorts.formats.naming import IGNORE, AmbiguousName, NameMap, character_named_by
from hlstudy.cohorts.formats.text import ReadLimits, column_key, is_numeric_column, numbers_or_error, stripped_text
from hlstudy.cohorts.personal import Finding
from hlstudy.errors import InputFileError

RATER_ALIASES = ("rater", "rater_id", "raterid", "participant", "participant_id", "participantid",
                 "participant_code", "participant_number", "subject", "subject_id", "subjectid", "respondent",
                 "respondent_id", "pid")
# Crowd-sourcing ids are personal, but they are the participant: a reader may take one as
# the rater column when nothing else names the rater (the ids then become pseudonyms).
WORKER_ID_ALIASES = ("prolific_pid", "prolific_id", "workerid", "worker_id", "mturk_id")
RATING_COLUMNS = ["rater", "char_id", "raw", "trial", "timestamp", "rt_ms", "file", "row", "line", "column"]
ANSWER_COLUMNS = ["rater", "item", "text", "index_based", "file", "row", "line", "column"]
PRACTICE_WORDS = ("practice", "practise", "familiaris", "familiariz", "training", "tutorial", "example", "demo")


@dataclass
class RawTable:
    """One file (or one result in a concatenated file) as named columns of text cells.

    ``data`` has positional columns 0..n-1 matching ``columns``; ``texts[i]`` holds the
    further header texts of column i (a Qualtrics question text and ImportId).  ``rows``
    are data-row numbers (1 = first data row), ``lines`` the file lines they sit on.
    """

    file: Path
    columns: list[str]
    data: pd.DataFrame
    rows: np.ndarray
    lines: np.ndarray
    decimal_comma: bool
    texts: list[list[str]] = field(default_factory=list)
    detail: dict = field(default_factory=dict)

    def position(self, name: str) -> int | None:
        """Position of the column called ``name`` (exactly, else case/space-insensitively)."""
        for i, column in enumerate(self.columns):
            if column == name:
                return i
        keyed = [i for i, column in enumerate(self.columns) if column_key(column) == column_key(name)]
        return keyed[0] if len(keyed) == 1 else None

    def values(self, position: int) -> pd.Series:
        """The cells of one column, stripped."""
        return stripped_text(self.data[position])

    def error(self, message: str, position: int | None = None, index: int | None = None) -> InputFileError:
        """An error naming this file, the data row at ``index`` and the column at ``position``."""
        row = int(self.rows[index]) if index is not None else None
        line = int(self.lines[index]) if index is not None else None
        column = self.columns[position] if position is not None else None
        return InputFileError(self.file, message, row=row, column=column, line=line)


@dataclass(frozen=True)
class Exclusion:
    """Rows a reader left out on purpose: how many, of what, and why."""

    count: int
    what: str
    reason: str

    def describe(self) -> str:
        """``2 responses excluded: Survey Preview``."""
        return f"{self.count} {self.what} excluded: {self.reason}"


@dataclass
class Interpretation:
    """A reader's result: ratings, questionnaire answers, and what it left out."""

    ratings: pd.DataFrame
    answers: pd.DataFrame
    excluded: list[Exclusion] = field(default_factory=list)
    ignored: list[str] = field(default_factory=list)
    counted: dict[str, int] = field(default_factory=dict)  # things left out, by what: "instructions trials"
    rater_source: str = ""
    rater_columns: set[tuple[str, str]] = field(default_factory=set)  # (file, column) read as rater ids
    raters_from_file_names: bool = False
    id_findings: list[Finding] = field(default_factory=list)  # rater ids personal by what the export says of them
    declared_ranges: dict[tuple[float, float], str] = field(default_factory=dict)  # slider (min, max) -> where
    stopped: int = 0  # sessions that stopped before the end (hlstudy's experiment marks session_complete)


@dataclass(frozen=True)
class ReadOptions:
    """What the user told ``cohort add`` about an export (all optional): its ``format``
    (``auto``: detected), map files naming what the export calls each character and each
    questionnaire item (a path, or a map already read), the ``sheet`` of an xlsx file, the
    rater and value columns.  ``role`` and ``codebook`` are set by the intake.

    >>> ReadOptions(format="qualtrics", sheet="data").format
    'qualtrics'
    """

    role: str = "ratings"  # "ratings" or "questionnaire"
    character_map: NameMap | str | Path | None = None
    questionnaire_map: NameMap | str | Path | None = None
    codebook: dict | None = None
    rater_column: str | None = None
    value_column: str | None = None
    sheet: str | None = None
    format: str = "auto"
    limits: ReadLimits = ReadLimits()


def empty_ratings() -> pd.DataFrame:
    """A ratings frame with no rows (the columns of :data:`RATING_COLUMNS`)."""
    return pd.DataFrame({c: pd.Series(dtype=object) for c in RATING_COLUMNS})


def empty_answers() -> pd.DataFrame:
    """An answers frame with no rows (the columns of :data:`ANSWER_COLUMNS`)."""
    return pd.DataFrame({c: pd.Series(dtype=object) for c in ANSWER_COLUMNS})


def ratings_frame(table: RawTable, index: np.ndarray, rater: pd.Series | np.ndarray, char_id: list[str],
                  raw: np.ndarray, column: str | list[str], trial: np.ndarray | None = None,
                  timestamp: pd.Series | None = None, rt_ms: np.ndarray | None = None) -> pd.DataFrame:
    """Ratings taken from the data rows ``index`` of ``table``."""
    n = len(index)
    return pd.DataFrame({
        "rater": np.asarray(rater, dtype=object),
        "char_id": list(char_id),
        "raw": np.asarray(raw, dtype=float),
        "trial": np.asarray(trial, dtype=float) if trial is not None else np.full(n, np.nan),
        "timestamp": np.asarray(timestamp, dtype=object) if timestamp is not None else np.full(n, None),
        "rt_ms": np.asarray(rt_ms, dtype=float) if rt_ms is not None else np.full(n, np.nan),
        "file": str(table.file),
        "row": table.rows[index],
        "line": table.lines[index],
        "column": column if isinstance(column, str) else list(column),
    })


def find_rater_column(table: RawTable, options: ReadOptions, personal: set[tuple[str, str]],
                      required: bool = True, also_texts: bool = False) -> int | None:
    """The rater column: ``--rater-column``, else the one column named like a rater
    (``participant``, ``subject``, ...; with ``also_texts`` the question text counts too),
    else a crowd-sourcing id column (``PROLIFIC_PID``, ``workerId``)."""
    if options.rater_column:
        position = table.position(options.rater_column)
        if position is None:
            raise InputFileError(table.file, f"no column {options.rater_column!r} (from --rater-column); "
                                             f"columns: {table.columns}")
        return position
    for aliases in (RATER_ALIASES, WORKER_ID_ALIASES):
        found = [i for i, c in enumerate(table.columns)
                 if column_key(c) in aliases
                 or (also_texts and any(column_key(t) in aliases for t in _texts(table, i)[1:]))]
        if len(found) > 1:
            names = [table.columns[i] for i in found]
            raise InputFileError(table.file, f"ambiguous rater column: {names} all could be it; "
                                             "pass --rater-column NAME", column=names[1])
        if found:
            return found[0]
    if required:
        raise InputFileError(table.file, f"no rater column (expected one of {list(RATER_ALIASES)}, or "
                                         f"--rater-column NAME); found {table.columns}")
    return None


def _texts(table: RawTable, position: int) -> list[str]:
    extra = table.texts[position] if position < len(table.texts) else []
    return [table.columns[position], *[t for t in extra if t]]


@dataclass
class SurveyColumns:
    """What each column of a one-row-per-response export is."""

    ratings: dict[int, str] = field(default_factory=dict)   # position -> char_id
    items: dict[int, str] = field(default_factory=dict)     # position -> codebook item
    ignored: list[str] = field(default_factory=list)        # column names left out


def _item_by_name(texts: list[str], codebook: dict | None) -> str | None:
    if not codebook:
        return None
    keys = {column_key(t) for t in texts}
    found = [item for item in codebook if column_key(item) in keys]
    return found[0] if len(found) == 1 else None


def classify_survey_columns(table: RawTable, options: ReadOptions, skip: set[int],
                            personal: set[tuple[str, str]]) -> SurveyColumns:
    """Decide, column by column, whether it is a rating (a character), a questionnaire item
    or neither; columns that hold numbers but are neither are an error that lists them.

    The order: ``--questionnaire-map``, ``--map``, a codebook item's name, a character
    named by the column's name or question text; ``ignore`` in a map leaves a column out.
    """
    out = SurveyColumns()
    unmapped: list[str] = []
    for position, name in enumerate(table.columns):
        if position in skip:
            continue
        if (table.file.name, name) in personal:
            continue  # never interpreted; the caller decides whether it may be dropped
        texts = _texts(table, position)
        maps = [(options.questionnaire_map, out.items)]
        if options.role == "ratings":
            maps.append((options.character_map, out.ratings))
        target, into = None, None
        for mapping, destination in maps:
            target = mapping.lookup(texts) if mapping is not None else None
            if target:
                into = destination
                break
        if target == IGNORE:
            out.ignored.append(name)
            continue
        if target:
            into[position] = target
            continue
        item = _item_by_name(texts, options.codebook)
        if item:
            out.items[position] = item
            continue
        if options.role == "ratings":
            char = None
            for text in texts:
                try:
                    char = character_named_by(text)
                except (AmbiguousName, CharacterError) as exc:
                    raise InputFileError(table.file, f"{exc}; say which with --map FILE (column,character)",
                                         column=name) from None
                if char:
                    break
            if char:
                out.ratings[position] = char
                continue
        if is_numeric_column(table.data[position], table.decimal_comma):
            unmapped.append(name)
        else:
            out.ignored.append(name)
    if unmapped:
        raise unmapped_error(table.file, unmapped, options)
    return out


def unmapped_error(file: Path, names: list[str], options: ReadOptions) -> InputFileError:
    """The error for numeric columns that name no character and no codebook item."""
    items = ", ".join(options.codebook or {}) or "(no codebook)"
    shown = ", ".join(repr(n) for n in names[:12]) + (f", ... ({len(names)} in all)" if len(names) > 12 else "")
    if options.role == "ratings":
        hint = ("map them with --map FILE (a CSV: column,character; write ignore to leave one out) or, for "
                f"questionnaire items, --questionnaire-map FILE (column,item; the codebook's items: {items})")
    else:
        hint = f"map them with --questionnaire-map FILE (column,item; the codebook's items: {items}; or ignore)"
    return InputFileError(file, f"columns with numbers that name no character and no questionnaire item: "
                                f"{shown}; {hint}", column=names[0])


def declared_ranges(table: RawTable, index: np.ndarray, low: int, high: int, what: str
                    ) -> dict[tuple[float, float], str]:
    """The slider ranges that the rating rows ``index`` record in columns ``low``/``high``
    (``{(min, max): "file row N (what)"}``; blank cells declare nothing).

    A cell that is not a number, or a row with one end only, is an error naming file, row and
    column.
    """
    found: dict[tuple[float, float], str] = {}
    rows, lines = table.rows[index], table.lines[index]
    lows, highs = (numbers_or_error(table.file, table.values(p).iloc[index], table.columns[p], table.decimal_comma,
                                    rows, lines) for p in (low, high))
    for k, (a, b) in enumerate(zip(lows, highs, strict=True)):
        if np.isnan(a) and np.isnan(b):
            continue
        if np.isnan(a) or np.isnan(b):
            raise table.error("the slider range this row records has only one end", low if np.isnan(a) else high,
                              int(index[k]))
        found.setdefault((float(a), float(b)), f"{table.file.name} row {int(rows[k])}: {what}")
    return found


def is_practice(value: str) -> bool:
    """True for labels such as ``practice``, ``familiarisation``, ``training``.

    >>> is_practice("Familiarisation"), is_practice("main")
    (True, False)
    """
    text = str(value).strip().lower()
    return any(text.startswith(word) for word in PRACTICE_WORDS)


def answer_rows(table: RawTable, index: np.ndarray, rater: pd.Series, items: dict[int, str]) -> pd.DataFrame:
    """One answer row per (response, item column) with the cell's text."""
    frames = []
    for position, item in items.items():
        frames.append(pd.DataFrame({
            "rater": np.asarray(rater, dtype=object), "item": item,
            "text": table.values(position).to_numpy()[index], "index_based": False,
            "file": str(table.file), "row": table.rows[index], "line": table.lines[index],
            "column": table.columns[position],
        }))
    return pd.concat(frames, ignore_index=True) if frames else empty_answers()


def survey_ratings(table: RawTable, index: np.ndarray, rater: pd.Series, columns: dict[int, str],
                   timestamp: pd.Series | None = None) -> pd.DataFrame:
    """One rating row per (response, rating column); numbers parsed with file/row/column errors."""
    from hlstudy.cohorts.formats.text import numbers_or_error

    frames = []
    for position, char_id in columns.items():
        raw = numbers_or_error(table.file, table.values(position).iloc[index], table.columns[position],
                               table.decimal_comma, table.rows[index], table.lines[index])
        frames.append(ratings_frame(table, index, rater, [char_id] * len(index), raw, table.columns[position],
                                    timestamp=timestamp))
    return pd.concat(frames, ignore_index=True) if frames else empty_ratings()
