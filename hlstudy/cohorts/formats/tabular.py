"""The plain layouts: long (one row per rating) and wide (one row per rater).

* **long**: a rater column, a character column (``A_Uppercase``, ``A_upper``,
  ``A (uppercase)``, a stimulus file name, or a glyph together with a ``case`` column), a
  value column, optionally trial order, timestamp and response time (``rt_ms``, in
  milliseconds); an hlstudy cohort
  file (``rater,char_id,raw,score,...``) is long, its ``raw`` the value;
* **wide**: a rater column and one column per character (any spelling the registry
  accepts, or mapped with ``--map``); bare letters only together with a ``case`` column
  (one row per rater and case).  Columns named like codebook items are questionnaire
  answers; text columns that name nothing are ignored; number columns that name nothing
  are an error.

Column names are matched case-insensitively against the aliases below; anything ambiguous
(two columns that could be the rater, a bare glyph without a case) is an error naming
the file, row and column - never a guess.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.characters import CharacterError, parse_character
from hlstudy.cohorts.formats.common import (
    Exclusion,
    Interpretation,
    RawTable,
    ReadOptions,
    answer_rows,
    classify_survey_columns,
    empty_answers,
    find_rater_column,
    ratings_frame,
)
from hlstudy.cohorts.formats.naming import IGNORE, AmbiguousName, character_named_by
from hlstudy.cohorts.formats.text import Grid, column_key, numbers_or_error, read_grid
from hlstudy.errors import InputFileError

CHARACTER_ALIASES = ("character", "char", "char_id", "letter", "stimulus", "item", "glyph")
CASE_ALIASES = ("case", "letter_case", "lettercase")
VALUE_ALIASES = ("value", "raw", "raw_value", "rating", "score", "slider", "response")
TRIAL_ALIASES = ("trial", "trial_order", "order", "trial_index", "position")
TIMESTAMP_ALIASES = ("timestamp", "time", "datetime", "date_time")
RT_ALIASES = ("rt_ms", "response_time_ms")  # milliseconds; other units are not guessed
# Written by hlstudy: the ``data`` column marks a simulated cohort's rows.
SIMULATED_MARK_COLUMN = "data"


def grid_table(grid: Grid, header_rows: int = 1) -> RawTable:
    """A grid's first row as column names, the rest (after ``header_rows``) as data."""
    cells = grid.cells
    if len(cells) <= header_rows - 1:
        raise InputFileError(grid.path, "the file has no header row")
    header = [str(c).strip() for c in cells.iloc[0]]
    texts = [[str(cells.iat[r, i]).strip() for r in range(1, header_rows)] for i in range(len(header))]
    data = cells.iloc[header_rows:].reset_index(drop=True)
    data.columns = range(data.shape[1])
    lines = grid.lines[header_rows:]
    return RawTable(grid.path, header, data, np.arange(1, len(data) + 1), lines, grid.decimal_comma, texts,
                    {"kind": grid.kind, "encoding": grid.encoding, "encoding_note": grid.encoding_note})


def load(path: Path, options: ReadOptions) -> list[RawTable]:
    """A long or wide file as one table."""
    return [grid_table(read_grid(path, options.sheet, options.limits))]


def _find(table: RawTable, aliases: tuple[str, ...], what: str, required: bool, skip: set[int],
          explicit: str | None = None) -> int | None:
    if explicit:
        position = table.position(explicit)
        if position is None:
            raise InputFileError(table.file, f"no column {explicit!r}; columns: {table.columns}")
        return position
    found = [i for i, c in enumerate(table.columns) if column_key(c) in aliases and i not in skip]
    if len(found) > 1 and what == "value":
        keys = {column_key(table.columns[i]) for i in found}
        if keys == {"raw", "score"}:  # an hlstudy cohort file: the score derives from raw
            return next(i for i in found if column_key(table.columns[i]) == "raw")
    if len(found) > 1:
        names = [table.columns[i] for i in found]
        raise InputFileError(table.file, f"ambiguous {what} column: {names} all could be it; rename all but one",
                             column=names[1])
    if not found and required:
        raise InputFileError(table.file, f"no {what} column (expected one of {list(aliases)}); "
                                         f"found {table.columns}")
    return found[0] if found else None


def is_long(table: RawTable, options: ReadOptions) -> bool:
    """Long if it has a character column and a value column."""
    keys = {column_key(c) for c in table.columns}
    return bool(keys & set(CHARACTER_ALIASES)) and (bool(keys & set(VALUE_ALIASES)) or bool(options.value_column))


def refuse_forced_choice(table: RawTable) -> None:
    """A table of human-or-robot answers (``source`` and ``answer`` columns of ``human``/``robot``)
    is not a rating export: an error that names the command which reads it.

    >>> from hlstudy.cohorts.formats.common import RawTable
    >>> t = RawTable(Path("a.csv"), ["rater", "source", "answer"], pd.DataFrame({0: ["P1"], 1: ["robot"],
    ...              2: ["human"]}), np.array([1]), np.array([2]), False)
    >>> refuse_forced_choice(t)
    Traceback (most recent call last):
    ...
    hlstudy.errors.InputFileError: a.csv: this is a forced-choice export (source and answer: human or robot), ...
    """
    columns = [table.position(name) for name in ("source", "answer")]
    if None in columns:
        return
    words = {"human", "robot"}
    if all(set(table.values(c).str.lower()) - {""} <= words for c in columns) and len(table.data):
        raise InputFileError(table.file, "this is a forced-choice export (source and answer: human or robot), not "
                                         "ratings: add it with `hlstudy cohort add DATA --task forced-choice --name "
                                         "NEW-COHORT`")


def interpret(tables: list[RawTable], options: ReadOptions, personal: set[tuple[str, str]],
              layout: str | None = None) -> Interpretation:
    """Read long or wide tables (``layout`` None: decided per table from its columns)."""
    pieces = []
    for table in tables:
        refuse_forced_choice(table)
        chosen = layout or ("long" if is_long(table, options) else "wide")
        pieces.append(_interpret_long(table, options, personal) if chosen == "long"
                      else _interpret_wide(table, options, personal))
    return merge(pieces)


def merge(pieces: list[Interpretation]) -> Interpretation:
    """One interpretation from several files' (or results') interpretations: exclusions
    and counts summed, repeated notes said once."""
    out = Interpretation(pd.concat([p.ratings for p in pieces], ignore_index=True),
                         pd.concat([p.answers for p in pieces], ignore_index=True))
    excluded: dict[tuple[str, str], int] = {}
    for p in pieces:
        for e in p.excluded:
            excluded[(e.what, e.reason)] = excluded.get((e.what, e.reason), 0) + e.count
        for what, count in p.counted.items():
            out.counted[what] = out.counted.get(what, 0) + count
        out.ignored += [i for i in p.ignored if i not in out.ignored]
        out.rater_columns |= p.rater_columns
        out.raters_from_file_names |= p.raters_from_file_names
        out.id_findings += p.id_findings
        for pair, where in p.declared_ranges.items():
            out.declared_ranges.setdefault(pair, where)
        out.stopped += p.stopped
    out.excluded = [Exclusion(n, what, reason) for (what, reason), n in excluded.items()]
    sources = list(dict.fromkeys(p.rater_source for p in pieces if p.rater_source))
    out.rater_source = "; ".join(sources)
    return out


def _rater_values(table: RawTable, position: int) -> pd.Series:
    return table.values(position)


def _interpret_long(table: RawTable, options: ReadOptions, personal: set[tuple[str, str]]) -> Interpretation:
    rater = find_rater_column(table, options, personal)
    skip = {rater} | {i for i, c in enumerate(table.columns) if (table.file.name, c) in personal}
    value = _find(table, VALUE_ALIASES, "value", True, skip, options.value_column)
    char = _find(table, CHARACTER_ALIASES, "character", True, skip | {value})
    case = _find(table, CASE_ALIASES, "case", False, skip | {value, char})
    trial = _find(table, TRIAL_ALIASES, "trial order", False, skip | {value, char})
    stamp = _find(table, TIMESTAMP_ALIASES, "timestamp", False, skip | {value, char})
    rt = _find(table, RT_ALIASES, "response time", False, skip | {value, char})
    spellings = table.values(char)
    cases = table.values(case) if case is not None else pd.Series([""] * len(spellings))
    # Resolve each distinct (spelling, case) once: a long file repeats 52 names many times.
    pairs = pd.MultiIndex.from_arrays([spellings, cases])
    # pandas 2.3.0 cannot factorize an empty MultiIndex (a header-only file): nothing to resolve.
    codes, distinct = pd.factorize(pairs) if len(pairs) else (np.array([], dtype=np.intp), [])
    resolved = []
    for k, (spelling, case_value) in enumerate(distinct):
        target = options.character_map.lookup([spelling]) if options.character_map else None
        try:
            if target is None and case is not None:
                target = parse_character(spelling, case_value)
            elif target is None:
                target = character_named_by(spelling)
                if target is None:
                    raise CharacterError(f"cannot read character {spelling!r}; write it as A_Uppercase, A_upper, "
                                         "'A (uppercase)', a glyph with a case column, or map it with --map")
        except (CharacterError, AmbiguousName) as exc:
            raise table.error(str(exc), char, int(np.flatnonzero(codes == k)[0])) from None
        resolved.append(target)
    char_ids = [resolved[k] for k in codes]
    keep = np.array([c != IGNORE for c in char_ids], dtype=bool)
    index = np.flatnonzero(keep)
    raw = numbers_or_error(table.file, table.values(value).iloc[index], table.columns[value], table.decimal_comma,
                           table.rows[index], table.lines[index])
    trial_values = (numbers_or_error(table.file, table.values(trial).iloc[index], table.columns[trial],
                                     table.decimal_comma, table.rows[index], table.lines[index])
                    if trial is not None else None)
    rt_values = (numbers_or_error(table.file, table.values(rt).iloc[index], table.columns[rt],
                                  table.decimal_comma, table.rows[index], table.lines[index])
                 if rt is not None else None)
    ratings = ratings_frame(table, index, _rater_values(table, rater).iloc[index].to_numpy(),
                            [char_ids[i] for i in index], raw, table.columns[value], trial_values,
                            table.values(stamp).iloc[index].to_numpy() if stamp is not None else None, rt_values)
    out = Interpretation(ratings, empty_answers(), rater_source=f"column {table.columns[rater]!r}",
                         rater_columns={(table.file.name, table.columns[rater])})
    if (~keep).any():
        out.counted["rows whose character the map says to ignore"] = int((~keep).sum())
    used = {rater, value, char, case, trial, stamp, rt}
    mark = table.position(SIMULATED_MARK_COLUMN)
    other = [c for i, c in enumerate(table.columns)
             if i not in used and i != mark and (table.file.name, c) not in personal]
    if other:
        out.ignored.append(f"columns not used: {', '.join(repr(c) for c in other)}")
    return out


def _interpret_wide(table: RawTable, options: ReadOptions, personal: set[tuple[str, str]]) -> Interpretation:
    rater = find_rater_column(table, options, personal)
    case = _find(table, CASE_ALIASES, "case", False, {rater})
    skip = {rater} | ({case} if case is not None else set())
    raters = _rater_values(table, rater)
    if case is not None:
        return _interpret_wide_with_case(table, options, personal, rater, case, skip)
    columns = classify_survey_columns(table, options, skip, personal)
    if options.role == "ratings" and not columns.ratings:
        raise InputFileError(table.file, "no value column and no character columns: neither a long "
                                         "(rater, character, value) nor a wide (rater, A_Uppercase, ...) file")
    index = np.arange(len(table.data))
    from hlstudy.cohorts.formats.common import survey_ratings

    out = Interpretation(survey_ratings(table, index, raters, columns.ratings),
                         answer_rows(table, index, raters, columns.items),
                         rater_source=f"column {table.columns[rater]!r}",
                         rater_columns={(table.file.name, table.columns[rater])})
    if columns.ignored:
        out.ignored.append(f"columns not used: {', '.join(repr(c) for c in columns.ignored)}")
    return out


def _interpret_wide_with_case(table: RawTable, options: ReadOptions, personal: set[tuple[str, str]],
                              rater: int, case: int, skip: set[int]) -> Interpretation:
    raters = _rater_values(table, rater)
    cases = table.values(case)
    pieces = []
    for position, column in enumerate(table.columns):
        if position in skip or (table.file.name, column) in personal:
            continue
        raw = numbers_or_error(table.file, table.values(position), column, table.decimal_comma, table.rows,
                               table.lines)
        char_ids = []
        for i, case_value in enumerate(cases):
            try:
                char_ids.append(parse_character(column, case_value))
            except CharacterError as exc:
                raise table.error(str(exc), case, i) from None
        pieces.append(ratings_frame(table, np.arange(len(table.data)), raters.to_numpy(), char_ids, raw, column))
    ratings = pd.concat(pieces, ignore_index=True)
    return Interpretation(ratings, empty_answers(), rater_source=f"column {table.columns[rater]!r}",
                          rater_columns={(table.file.name, table.columns[rater])})


def has_simulated_mark(tables: list[RawTable]) -> bool:
    """True if any table carries hlstudy's ``data = SIMULATED`` column."""
    from hlstudy.provenance import SIMULATED_MARK

    for table in tables:
        position = table.position(SIMULATED_MARK_COLUMN)
        if position is not None and (table.values(position) == SIMULATED_MARK).any():
            return True
    return False
