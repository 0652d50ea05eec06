"""Reading rating files as researchers export them, into one long frame.

Accepted layouts (detected from the header):

* **long**: one row per rating: a rater column, a character column (``A_Uppercase``,
  ``A_upper``, ``A (uppercase)``, or a glyph together with a ``case`` column), a value
  column, and optionally a trial-order and a timestamp column;
* **wide**: one row per rater, one column per character (column names in any spelling the
  registry accepts; bare letters only with a ``case`` column, one row per rater and case).

Delimiters ``,`` ``;`` or tab; decimal commas (European spreadsheet exports); a UTF-8 byte
order mark.  Column names are matched case-insensitively against the aliases below.
Anything ambiguous (a bare glyph without a case, two columns that could be the rater) is an
error naming the file, row and column - never a guess.  Columns that look like personal data
(name, e-mail, phone, address) are refused unless the caller drops them.
"""

from __future__ import annotations

import io
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.characters import CharacterError, char_id_categorical, parse_character
from hlstudy.errors import InputFileError

RATER_ALIASES = ("rater", "rater_id", "raterid", "participant", "participant_id", "subject",
                 "subject_id", "respondent", "pid")
CHARACTER_ALIASES = ("character", "char", "char_id", "letter", "stimulus", "item", "glyph")
CASE_ALIASES = ("case", "letter_case", "lettercase")
VALUE_ALIASES = ("value", "raw", "raw_value", "rating", "score", "slider", "response")
TRIAL_ALIASES = ("trial", "trial_order", "order", "trial_index", "position")
TIMESTAMP_ALIASES = ("timestamp", "time", "datetime", "date_time")
PERSONAL_PATTERN = re.compile(
    r"^(full_?name|first_?name|last_?name|surname|given_?name|name|e_?mail|email_?address|"
    r"mail|phone|phone_?number|telephone|mobile|tel|address|street|postcode|zip|zip_?code)$"
)
_NUMBER = re.compile(r"^[+-]?(\d+([.,]\d*)?|[.,]\d+)([eE][+-]?\d+)?$")


def column_key(column: str) -> str:
    """A column name folded for matching: lower case, spaces and dashes as underscores.

    >>> column_key(" Participant ID")
    'participant_id'
    """
    return re.sub(r"[\s\-]+", "_", str(column).strip().lower())


@dataclass(frozen=True)
class RatingsFile:
    """A rating file read into long form.

    ``ratings`` columns: rater (str), char_id (ordered categorical), raw (float, NaN for an
    empty cell), source_row (1-based data row), source_column, and trial / timestamp when
    the file has them.  ``layout`` is ``"long"`` or ``"wide"``.
    """

    path: Path
    layout: str
    delimiter: str
    decimal_comma: bool
    ratings: pd.DataFrame
    dropped_columns: tuple[str, ...] = ()


def sniff_delimiter(header: str) -> str:
    """The delimiter of a header line: tab, ``;`` or ``,`` (whichever splits it most).

    >>> sniff_delimiter("rater;character;value")
    ';'
    """
    counts = {d: header.count(d) for d in ("\t", ";", ",")}
    best = max(counts, key=lambda d: counts[d])
    return best if counts[best] else ","


def personal_data_columns(columns: list[str]) -> list[str]:
    """Columns whose names look like personal data (name, e-mail, phone, address).

    >>> personal_data_columns(["rater", "E-mail", "value", "Full Name"])
    ['E-mail', 'Full Name']
    """
    return [c for c in columns if PERSONAL_PATTERN.match(column_key(c))]


def _find_column(path: Path, columns: list[str], aliases: tuple[str, ...], what: str,
                 required: bool) -> str | None:
    found = [c for c in columns if column_key(c) in aliases]
    if len(found) > 1:
        raise InputFileError(path, f"ambiguous {what} column: {found} all could be it; "
                                   "rename all but one", column=found[1])
    if not found and required:
        raise InputFileError(path, f"no {what} column (expected one of {list(aliases)}); "
                                   f"found {columns}")
    return found[0] if found else None


def parse_number(text: str, decimal_comma: bool) -> float:
    """A cell as a float; empty -> NaN; ``"0,75"`` with ``decimal_comma``.  ValueError else.

    >>> parse_number("0,75", decimal_comma=True)
    0.75
    """
    text = str(text).strip()
    if text == "" or text.lower() in ("nan", "na", "n/a"):
        return float("nan")
    if not _NUMBER.match(text):
        raise ValueError(text)
    if "," in text:
        if not decimal_comma:
            raise ValueError(text)
        text = text.replace(",", ".")
    return float(text)


def _numbers(path: Path, values: pd.Series, column: str, decimal_comma: bool) -> np.ndarray:
    out = np.empty(len(values))
    for i, text in enumerate(values.to_numpy()):
        try:
            out[i] = parse_number(text, decimal_comma)
        except ValueError:
            raise InputFileError(path, f"not a number: {text!r}", row=i + 1, column=column) from None
    return out


def read_ratings_file(path: str | Path, drop_personal: bool = False) -> RatingsFile:
    """Read a long or wide rating export (see the module docstring) without changing it.

    >>> rf = read_ratings_file("ratings/simulated-paper/ratings.csv")  # doctest: +SKIP
    >>> rf.layout, len(rf.ratings)  # doctest: +SKIP
    ('long', 1092)
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputFileError(path, f"not UTF-8 text ({exc}); export the file as UTF-8") from None
    if not text.strip():
        raise InputFileError(path, "the file is empty")
    delimiter = sniff_delimiter(text.splitlines()[0])
    # A decimal comma can only be told apart from a field separator when the separator is
    # not a comma.
    decimal_comma = delimiter != ","
    try:
        raw = pd.read_csv(io.StringIO(text), sep=delimiter, dtype=str, keep_default_na=False,
                          skipinitialspace=True)
    except pd.errors.ParserError as exc:
        raise InputFileError(path, f"not a readable {delimiter!r}-separated file: {exc}") from None
    raw.columns = [str(c).strip() for c in raw.columns]
    columns = list(raw.columns)

    personal = personal_data_columns(columns)
    if personal and not drop_personal:
        raise InputFileError(
            path, f"columns that look like personal data: {personal}. The study promises "
            "confidentiality: remove them, or pass --drop-personal to leave them out of the copy",
            column=personal[0])
    raw = raw.drop(columns=personal)
    columns = list(raw.columns)

    rater_col = _find_column(path, columns, RATER_ALIASES, "rater", required=True)
    value_col = _find_column(path, columns, VALUE_ALIASES, "value", required=False)
    case_col = _find_column(path, columns, CASE_ALIASES, "case", required=False)
    if value_col is not None:
        frame = _read_long(path, raw, rater_col, value_col, case_col, decimal_comma)
        layout = "long"
    else:
        frame = _read_wide(path, raw, rater_col, case_col, decimal_comma)
        layout = "wide"
    empty_rater = frame["rater"].str.len() == 0
    if empty_rater.any():
        row = int(frame.loc[empty_rater, "source_row"].iloc[0])
        raise InputFileError(path, "empty rater id", row=row, column=rater_col)
    _refuse_duplicates(path, frame)
    return RatingsFile(path, layout, delimiter, decimal_comma, frame, tuple(personal))


def _character(path: Path, spelling: str, case: str | None, row: int, column: str) -> str:
    try:
        return parse_character(spelling, case)
    except CharacterError as exc:
        raise InputFileError(path, str(exc), row=row, column=column) from None


def _read_long(path: Path, raw: pd.DataFrame, rater_col: str, value_col: str,
               case_col: str | None, decimal_comma: bool) -> pd.DataFrame:
    columns = list(raw.columns)
    char_col = _find_column(path, columns, CHARACTER_ALIASES, "character", required=True)
    trial_col = _find_column(path, columns, TRIAL_ALIASES, "trial order", required=False)
    stamp_col = _find_column(path, columns, TIMESTAMP_ALIASES, "timestamp", required=False)
    cases = raw[case_col].tolist() if case_col else [None] * len(raw)
    char_ids = [
        _character(path, spelling, case, i + 1, char_col)
        for i, (spelling, case) in enumerate(zip(raw[char_col], cases, strict=True))
    ]
    frame = pd.DataFrame({
        "rater": raw[rater_col].str.strip(),
        "char_id": char_id_categorical(char_ids),
        "raw": _numbers(path, raw[value_col], value_col, decimal_comma),
        "source_row": np.arange(1, len(raw) + 1),
        "source_column": value_col,
    })
    if trial_col:
        frame["trial"] = _numbers(path, raw[trial_col], trial_col, decimal_comma)
    if stamp_col:
        frame["timestamp"] = raw[stamp_col].str.strip()
    return frame


def _read_wide(path: Path, raw: pd.DataFrame, rater_col: str, case_col: str | None,
               decimal_comma: bool) -> pd.DataFrame:
    other = [c for c in raw.columns if c not in (rater_col, case_col)]
    if not other:
        raise InputFileError(path, "no value column and no character columns: neither a long "
                                   "(rater, character, value) nor a wide (rater, A_Uppercase, ...) file")
    pieces = []
    for column in other:
        values = _numbers(path, raw[column], column, decimal_comma)
        if case_col is None:
            char_ids = [_character(path, column, None, 0, column)] * len(raw)
        else:
            char_ids = [_character(path, column, case, i + 1, case_col)
                        for i, case in enumerate(raw[case_col])]
        pieces.append(pd.DataFrame({
            "rater": raw[rater_col].str.strip(),
            "char_id": char_ids,
            "raw": values,
            "source_row": np.arange(1, len(raw) + 1),
            "source_column": column,
        }))
    frame = pd.concat(pieces, ignore_index=True)
    frame["char_id"] = char_id_categorical(frame["char_id"])
    return frame.sort_values(["source_row", "char_id"], kind="stable").reset_index(drop=True)


def _refuse_duplicates(path: Path, frame: pd.DataFrame) -> None:
    duplicated = frame.duplicated(["rater", "char_id"], keep=False)
    if duplicated.any():
        first = frame[duplicated].sort_values("source_row").iloc[0]
        same = frame[duplicated & (frame["rater"] == first["rater"])
                     & (frame["char_id"] == first["char_id"])]
        rows = ", ".join(str(r) for r in same["source_row"])
        raise InputFileError(
            path, f"duplicate rating: rater {first['rater']!r} rated {first['char_id']} more "
            f"than once (rows {rows}); {int(duplicated.sum())} duplicated cells in all",
            row=int(first["source_row"]), column=str(first["source_column"]))
