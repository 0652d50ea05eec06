"""Google Forms responses, downloaded as CSV (Responses > Download responses (.csv)).

Layout: one row per response; the first column is ``Timestamp`` (in the form owner's
language: ``Horodateur``, ``Zeitstempel``, ``Marca temporal``, ...), then ``Email
Address`` when the form collects it (personal: refused unless ``--drop-personal``), then
one column per question titled by the question's text; a linear scale gives integers
(e.g. 0-10: pass ``--raw-min 0 --raw-max 10``), a grid question gives one column per row,
titled ``Question [Row]``.

A rating column is a question whose title names a character (``A (uppercase)``,
``How human-like was A_Uppercase?``, ``Rate each character [a_lower]``) or is mapped by
``--map``; questionnaire items are mapped by ``--questionnaire-map`` or titled like a
codebook item.  The rater is ``--rater-column`` or a question titled like a rater
(``Participant ID``); without one, responses are numbered ``R001``, ``R002``, ... in
the order of the file (a separate questionnaire file cannot then be linked).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.cohorts.formats.common import (
    Interpretation,
    RawTable,
    ReadOptions,
    answer_rows,
    classify_survey_columns,
    find_rater_column,
    survey_ratings,
)
from hlstudy.cohorts.formats.tabular import grid_table, merge
from hlstudy.cohorts.formats.text import Grid, read_grid
from hlstudy.cohorts.personal import pseudonyms
from hlstudy.errors import InputFileError

TIMESTAMP_TITLES = frozenset({
    "timestamp", "horodateur", "zeitstempel", "marca temporal", "informazioni cronologiche",
    "carimbo de data/hora", "tijdstempel", "sygnatura czasowa", "tidsstämpel", "tidsstempel",
})
SCORE_TITLES = frozenset({"score", "total score", "punktzahl", "note", "puntuación"})


def looks_like(grid: Grid) -> bool:
    """Google Forms if the first header cell is the form's ``Timestamp`` column."""
    return str(grid.cells.iat[0, 0]).strip().lower() in TIMESTAMP_TITLES


def load(path: Path, options: ReadOptions) -> list[RawTable]:
    """The responses as one table."""
    return [grid_table(read_grid(path, options.sheet, options.limits))]


def interpret(tables: list[RawTable], options: ReadOptions, personal: set[tuple[str, str]]) -> Interpretation:
    """Ratings (and questionnaire answers) of every response."""
    return merge([_interpret(t, options, personal) for t in tables])


def _interpret(table: RawTable, options: ReadOptions, personal: set[tuple[str, str]]) -> Interpretation:
    stamp = 0
    skip = {stamp} | {i for i, c in enumerate(table.columns) if c.strip().lower() in SCORE_TITLES}
    rater = find_rater_column(table, options, personal, required=False)
    index = np.arange(len(table.data))
    if rater is None:
        numbered = pseudonyms(str(i) for i in index)
        raters = np.array([numbered[str(i)] for i in index], dtype=object)
        source, rater_columns = "response order (R001, R002, ...)", set()
    else:
        skip.add(rater)
        raters = table.values(rater).to_numpy()
        empty = np.flatnonzero(raters == "")
        if empty.size:
            raise table.error("empty rater id", rater, int(empty[0]))
        source, rater_columns = f"column {table.columns[rater]!r}", {(table.file.name, table.columns[rater])}
    columns = classify_survey_columns(table, options, skip, personal)
    if options.role == "ratings" and not columns.ratings:
        raise InputFileError(table.file, "no question title names a character; map the rating questions with "
                                         "--map FILE (column,character)")
    timestamps = pd.Series(table.values(stamp).to_numpy())
    out = Interpretation(survey_ratings(table, index, raters, columns.ratings, timestamps),
                         answer_rows(table, index, raters, columns.items), rater_source=source,
                         rater_columns=rater_columns)
    if columns.ignored:
        out.ignored.append(f"columns not used: {', '.join(repr(c) for c in columns.ignored)}")
    return out
