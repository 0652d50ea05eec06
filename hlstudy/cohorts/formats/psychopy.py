"""PsychoPy Builder data files (the trial-by-trial CSV; also ``.xlsx``).

One file per participant and session; one row per trial of each loop; the columns are
the conditions file's (e.g. ``stimulus`` = ``movies/RL_A_Uppercase.mp4``), the loop
counters (``trials.thisN``, ``trials.thisTrialN``, ...), each component's data
(a Slider's rating in ``<name>.response``, its time in ``<name>.rt``, in seconds), and
the session's ``participant``, ``session``, ``date``, ``expName``, ``psychopyVersion``,
``frameRate``.

* The value is the one ``*.response`` column with numbers on the rating rows (or
  ``--value-column``); the character is the one condition column whose values all name
  characters (or are mapped by ``--map``), a column called ``character`` winning.
* Rows of a loop named like practice (``practice``, ``familiarisation``, ``training``)
  are excluded and counted; rows without a stimulus (instructions, other routines) are
  not ratings.
* The rater is ``--rater-column``, else ``participant``, else the file's stem.
* The trial order is the order of the rating rows; the response time is ``<slider>.rt``
  in milliseconds.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from hlstudy.characters import CharacterError
from hlstudy.cohorts.formats.common import (
    Exclusion,
    Interpretation,
    RawTable,
    ReadOptions,
    empty_answers,
    find_rater_column,
    is_practice,
    ratings_frame,
)
from hlstudy.cohorts.formats.naming import IGNORE, AmbiguousName, character_named_by
from hlstudy.cohorts.formats.tabular import grid_table, merge
from hlstudy.cohorts.formats.text import Grid, column_key, is_numeric_column, numbers_or_error, read_grid
from hlstudy.errors import InputFileError

STANDARD_COLUMNS = frozenset({"participant", "session", "date", "expname", "psychopyversion", "framerate",
                              "expstart", "notes", "thisrow.t"})
_COMPONENT = re.compile(r"\.(response|rt|started|stopped|history|keys|corr|duration|x|y|leftbutton|midbutton|"
                        r"rightbutton|time|clicked_name|markerpos|status|this(n|trialn|repn|index)|ran|order)$",
                        re.IGNORECASE)


def looks_like(grid: Grid) -> bool:
    """PsychoPy if the header has ``psychopyVersion``, or ``expName`` and ``frameRate``,
    or a ``*.response`` column together with a loop counter ``*.thisN``."""
    keys = {column_key(c) for c in grid.cells.iloc[0]}
    if "psychopyversion" in keys or {"expname", "framerate"} <= keys:
        return True
    return any(k.endswith(".response") for k in keys) and any(k.endswith(".thisn") for k in keys)


def load(path: Path, options: ReadOptions) -> list[RawTable]:
    """One file as one table."""
    return [grid_table(read_grid(path, options.sheet, options.limits))]


def interpret(tables: list[RawTable], options: ReadOptions, personal: set[tuple[str, str]]) -> Interpretation:
    """Slider ratings of every non-practice trial that shows a character."""
    return merge([_interpret(t, options, personal) for t in tables])


def _loop_rows(table: RawTable) -> dict[str, np.ndarray]:
    loops = {}
    for i, column in enumerate(table.columns):
        if column.lower().endswith(".thisn"):
            loops[column[: -len(".thisN")]] = (table.values(i) != "").to_numpy()
    return loops


def _condition_columns(table: RawTable, personal: set[tuple[str, str]]) -> list[int]:
    return [i for i, c in enumerate(table.columns)
            if column_key(c) not in STANDARD_COLUMNS and not _COMPONENT.search(c)
            and (table.file.name, c) not in personal]


def _names_characters(table: RawTable, position: int, rows: np.ndarray, options: ReadOptions) -> list[str] | None:
    values = table.values(position).to_numpy()[rows]
    found = []
    for value in values:
        if not value:
            return None
        target = options.character_map.lookup([value]) if options.character_map else None
        if target is None:
            try:
                target = character_named_by(value)
            except (AmbiguousName, CharacterError):
                return None
        if target is None:
            return None
        found.append(target)
    return found


def _interpret(table: RawTable, options: ReadOptions, personal: set[tuple[str, str]]) -> Interpretation:
    rater_position = find_rater_column(table, options, personal, required=False)
    if rater_position is not None and (set(table.values(rater_position)) - {""}):
        ids = sorted(set(table.values(rater_position)) - {""})
        if len(ids) > 1:
            raise InputFileError(table.file, f"several participants in one file ({len(ids)} ids in "
                                             f"{table.columns[rater_position]!r}); PsychoPy writes one file "
                                             "per participant", column=table.columns[rater_position])
        rater, source = ids[0], f"column {table.columns[rater_position]!r}"
        rater_columns, from_stem = {(table.file.name, table.columns[rater_position])}, False
    else:
        rater, source, rater_columns, from_stem = table.file.stem, "file names", set(), True
    loops = _loop_rows(table)
    practice = np.zeros(len(table.data), dtype=bool)
    for loop, rows in loops.items():
        if is_practice(loop):
            practice |= rows
    conditions = _condition_columns(table, personal)
    candidates = []
    for position in conditions:
        rows = np.flatnonzero((table.values(position) != "").to_numpy() & ~practice)
        if rows.size and _names_characters(table, position, rows, options) is not None:
            candidates.append(position)
    named = [p for p in candidates if column_key(table.columns[p]) in ("character", "char_id")]
    if named:
        candidates = named
    if not candidates:
        raise InputFileError(table.file, "no condition column names characters (e.g. a stimulus column with "
                                         "movies/RL_A_Uppercase.mp4); map its values with --map FILE "
                                         f"(stimulus,character); columns: {[table.columns[i] for i in conditions]}")
    if len(candidates) > 1:
        names = [table.columns[i] for i in candidates]
        raise InputFileError(table.file, f"several columns name characters: {names}; keep one, or name one "
                                         "'character'", column=names[1])
    char_column = candidates[0]
    shown = (table.values(char_column) != "").to_numpy()
    rows = np.flatnonzero(shown & ~practice)
    char_ids = _names_characters(table, char_column, rows, options) or []
    value = _value_column(table, options, rows)
    keep = np.array([c != IGNORE for c in char_ids], dtype=bool)
    rows, char_ids = rows[keep], [c for c in char_ids if c != IGNORE]
    raw = numbers_or_error(table.file, table.values(value).iloc[rows], table.columns[value], table.decimal_comma,
                           table.rows[rows], table.lines[rows])
    rt_position = table.position(table.columns[value][: -len("response")] + "rt")
    rt_ms = None
    if rt_position is not None:
        rt_ms = 1000.0 * numbers_or_error(table.file, table.values(rt_position).iloc[rows],
                                          table.columns[rt_position], table.decimal_comma, table.rows[rows],
                                          table.lines[rows])
    ratings = ratings_frame(table, rows, np.full(len(rows), rater, dtype=object), char_ids, raw,
                            table.columns[value], np.arange(1, len(rows) + 1, dtype=float), None, rt_ms)
    out = Interpretation(ratings, empty_answers(), rater_source=source, rater_columns=rater_columns,
                         raters_from_file_names=from_stem, declared_ranges=_ticks(table, value, rows))
    excluded = int((shown & practice).sum())
    if excluded:
        out.excluded.append(Exclusion(excluded, "trials", "practice loop"))
    other = int((~shown).sum())
    if other:
        out.counted["rows without a stimulus (other routines)"] = other
    return out


def _ticks(table: RawTable, value: int, rows: np.ndarray) -> dict[tuple[float, float], str]:
    """The slider range a ``<slider>.ticks`` (or ``ticks``) column records, e.g. ``(0, 100)``
    or ``[1, 2, 3, 4, 5]``: its first and last tick."""
    prefix = table.columns[value][: -len("response")]
    position = table.position(prefix + "ticks")
    position = table.position("ticks") if position is None else position
    if position is None:
        return {}
    found: dict[tuple[float, float], str] = {}
    for k, text in enumerate(table.values(position).iloc[rows]):
        if not text:
            continue
        numbers = re.findall(r"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?", text)
        if len(numbers) < 2:
            raise table.error(f"the slider's ticks {text!r} are not a list of numbers", position, int(rows[k]))
        pair = (float(numbers[0]), float(numbers[-1]))
        found.setdefault(pair, f"{table.file.name} row {int(table.rows[rows[k]])}: {table.columns[position]}")
    return found


def _value_column(table: RawTable, options: ReadOptions, rows: np.ndarray) -> int:
    if options.value_column:
        position = table.position(options.value_column)
        if position is None:
            raise InputFileError(table.file, f"no column {options.value_column!r} (from --value-column)")
        return position
    sliders = [i for i, c in enumerate(table.columns) if c.lower().endswith(".response")
               and is_numeric_column(table.data[i].iloc[rows], table.decimal_comma)]
    if not sliders:
        raise InputFileError(table.file, "no *.response column with numbers on the rating trials (a Slider's "
                                         "data); pass --value-column NAME")
    if len(sliders) > 1:
        names = [table.columns[i] for i in sliders]
        raise InputFileError(table.file, f"several slider columns: {names}; pass --value-column NAME",
                             column=names[1])
    return sliders[0]
