"""Qualtrics "Export data" files (CSV or TSV, numeric values).

Detected by the ``StartDate`` and ``EndDate`` columns or the ImportId row.

Layout (Qualtrics' *Understanding your dataset*): one row per response; row 1 holds the
export tags (``StartDate``, ..., ``Q12_1``), row 2 the question text (for a slider or
matrix statement: ``<question> - <statement>``), row 3 the ``{"ImportId":"QID12_1"}``
JSON; older exports stop after row 2.  TSV exports are UTF-16.

* The metadata columns (``StartDate`` ... ``UserLanguage``, ``Recipient*``,
  ``Location*``, ``IPAddress``, ``ResponseId``, ``ExternalReference``, ``Q_*`` quality
  fields, ``*_DO`` display orders, page timers) are recognised and never copied.
* Survey previews, tests and spam (``Status`` = Survey Preview / Survey Test / Spam, or
  their numeric codes 1, 2, 8, 9, 12, 17) and unfinished responses (``Finished`` =
  False / 0) are excluded and counted.
* A rating column is a question whose tag, question text or ImportId names a character
  (``A (uppercase)``, ``A_Uppercase``, ...) or is mapped by ``--map``; a questionnaire
  item is mapped by ``--questionnaire-map`` or named like a codebook item.
* The rater is ``--rater-column``, else a question or embedded field named like a rater
  (``participant``, ``Participant ID``, ...), else ``ResponseId``, which is personal: the
  raters then become pseudonyms.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from hlstudy.cohorts.formats.common import (
    Exclusion,
    Interpretation,
    RawTable,
    ReadOptions,
    answer_rows,
    classify_survey_columns,
    find_rater_column,
    survey_ratings,
)
from hlstudy.cohorts.formats.tabular import merge
from hlstudy.cohorts.formats.text import Grid, read_grid
from hlstudy.errors import InputFileError

METADATA = frozenset({
    "StartDate", "EndDate", "Status", "IPAddress", "Progress", "Duration (in seconds)", "Finished",
    "RecordedDate", "ResponseId", "ResponseID", "RecipientLastName", "RecipientFirstName", "RecipientEmail",
    "ExternalReference", "ExternalDataReference", "LocationLatitude", "LocationLongitude", "DistributionChannel",
    "UserLanguage", "ResponseSet", "Name", "EmailAddress",
})
_METADATA_PATTERN = re.compile(r"^(Q_[A-Za-z].*|SC\d+|.*_DO|.*_(First Click|Last Click|Page Submit|Click Count))$")
# Status labels and numeric codes of responses that are not real participants.
NOT_RESPONSES = {
    "survey preview": "Survey Preview", "1": "Survey Preview", "survey test": "Survey Test", "2": "Survey Test",
    "spam": "Spam", "8": "Spam", "survey preview spam": "Survey Preview Spam", "9": "Survey Preview Spam",
    "imported spam": "Imported Spam", "12": "Imported Spam", "offline survey preview": "Offline Survey Preview",
    "17": "Offline Survey Preview",
}
FINISHED_FALSE = frozenset({"false", "0"})


def looks_like(grid: Grid) -> bool:
    """Qualtrics if the header has ``StartDate`` and ``EndDate`` (every export has them), or
    row 3 is ImportId JSON.  A ``ResponseId`` column alone is not enough: tables derived
    from a Qualtrics export often keep it."""
    header = {str(c).strip() for c in grid.cells.iloc[0]}
    if {"StartDate", "EndDate"} <= header:
        return True
    return len(grid.cells) > 2 and str(grid.cells.iat[2, 0]).strip().startswith('{"ImportId"')


def _header_rows(grid: Grid) -> int:
    cells = grid.cells
    if len(cells) > 2 and all(str(v).strip().startswith('{"ImportId"') or not str(v).strip()
                              for v in cells.iloc[2]):
        return 3
    if len(cells) > 1:
        header = [str(c).strip() for c in cells.iloc[0]]
        for name in ("Finished", "Progress", "StartDate", "ResponseId"):
            if name in header:
                value = str(cells.iat[1, header.index(name)]).strip()
                # In a data row these hold True/False, numbers or dates; in the label row, words.
                return 2 if re.fullmatch(r"[A-Za-z ()]+", value) and value.lower() not in ("true", "false") else 1
    return 1


def load(path: Path, options: ReadOptions) -> list[RawTable]:
    """The export as one table, its question texts (row 2) and ImportIds (row 3) set aside."""
    from hlstudy.cohorts.formats.tabular import grid_table

    grid = read_grid(path, options.sheet, options.limits)
    rows = _header_rows(grid)
    table = grid_table(grid, rows)
    table.detail["header_rows"] = rows
    return [table]


def _is_metadata(name: str) -> bool:
    return name in METADATA or bool(_METADATA_PATTERN.match(name))


def interpret(tables: list[RawTable], options: ReadOptions, personal: set[tuple[str, str]]) -> Interpretation:
    """Ratings and questionnaire answers of every real, finished response."""
    return merge([_interpret(t, options, personal) for t in tables])


def _interpret(table: RawTable, options: ReadOptions, personal: set[tuple[str, str]]) -> Interpretation:
    keep = np.ones(len(table.data), dtype=bool)
    excluded: list[Exclusion] = []
    status = table.position("Status")
    if status is not None:
        labels = table.values(status).str.lower().map(NOT_RESPONSES)
        for label, count in labels.dropna().value_counts().sort_index().items():
            excluded.append(Exclusion(int(count), "responses", f"Status {label}"))
        keep &= labels.isna().to_numpy()
    finished = table.position("Finished")
    if finished is not None:
        unfinished = table.values(finished).str.lower().isin(FINISHED_FALSE).to_numpy() & keep
        if unfinished.any():
            excluded.append(Exclusion(int(unfinished.sum()), "responses", "unfinished (Finished = False)"))
        keep &= ~unfinished
    metadata = {i for i, c in enumerate(table.columns) if _is_metadata(c)}
    rater = find_rater_column(table, options, personal, required=False, also_texts=True)
    if rater is None:
        rater = table.position("ResponseId") if table.position("ResponseId") is not None else table.position(
            "ResponseID")
    if rater is None:
        raise InputFileError(table.file, "no ResponseId column and no rater column; pass --rater-column NAME")
    index = np.flatnonzero(keep)
    raters = table.values(rater).iloc[index].to_numpy()
    empty = np.flatnonzero(raters == "")
    if empty.size:
        raise table.error("empty rater id", rater, int(index[empty[0]]))
    columns = classify_survey_columns(table, options, metadata | {rater}, personal)
    if options.role == "ratings" and not columns.ratings:
        raise InputFileError(table.file, "no question names a character; map the rating questions with --map FILE "
                                         "(column,character), e.g. Q12_1,A_Uppercase")
    out = Interpretation(survey_ratings(table, index, raters, columns.ratings),
                         answer_rows(table, index, raters, columns.items), excluded,
                         rater_source=f"column {table.columns[rater]!r}",
                         rater_columns={(table.file.name, table.columns[rater])})
    if columns.ignored:
        out.ignored.append(f"columns not used: {', '.join(repr(c) for c in columns.ignored)}")
    out.ignored.append(f"{len(metadata)} Qualtrics metadata columns (never copied)")  # the same in every file
    return out
