"""jsPsych (7 and 8) data: ``jsPsych.data.get().csv()`` or ``.json()``.

One row (or JSON object) per trial with ``trial_type``, ``trial_index``,
``time_elapsed``, ``rt``, ``stimulus``, ``response`` and whatever the experiment added
with ``jsPsych.data.addProperties`` (e.g. ``subject``) or a trial's ``data``.  A file holds
one participant (jsPsych's local save) or several results concatenated (JATOS' export:
CSV blocks each with its own header line, or one JSON array per result).

* Slider trials (``html-slider-response``, ``video-slider-response``,
  ``canvas-slider-response``, ``image-slider-response``, ``audio-slider-response``) are
  ratings: ``response`` is the slider value, ``rt`` the response time (ms), the order of
  the participant's slider trials the trial order.  ``slider_min``/``slider_max`` data
  (hlstudy's experiment records them) declare the slider's range, which then wins over
  ``--raw-min``/``--raw-max``.  The character comes from a
  ``character`` data column, else from ``stimulus`` (an HTML string or a JSON list of
  file names), else ``--map``.
* Trials marked as practice (a ``phase``/``task``/``block`` data value such as
  ``practice`` or ``familiarisation``, or a true ``practice`` column) are excluded and
  counted.
* ``survey-likert`` responses (a JSON object keyed by question name, values the 0-based
  index of the chosen option) are questionnaire answers (index 0 = the scale's first
  answer, 1 on a 1-5 scale); other ``survey*`` plugins give answers for question names
  that are codebook items (or mapped).  Every other trial is ignored and counted by type.
* The rater is ``--rater-column``, else a data column named like a rater (``subject``,
  ``participant``, ``PROLIFIC_PID`` ...), else the file's stem (one participant per file).
"""

from __future__ import annotations

import io
import json
import re
from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.characters import CharacterError, parse_character
from hlstudy.cohorts.formats.common import (
    Exclusion,
    Interpretation,
    RawTable,
    ReadOptions,
    declared_ranges,
    empty_answers,
    empty_ratings,
    find_rater_column,
    is_practice,
    ratings_frame,
)
from hlstudy.cohorts.formats.naming import IGNORE, AmbiguousName, character_named_by
from hlstudy.cohorts.formats.tabular import merge
from hlstudy.cohorts.formats.text import (
    SHEET_SUFFIXES,
    ReadLimits,
    column_key,
    csv_errors,
    numbers_or_error,
    read_grid,
    read_text_detected,
    reading_as,
    sniff_delimiter,
)
from hlstudy.cohorts.personal import Finding
from hlstudy.errors import InputFileError

SLIDER_PLUGINS = frozenset({"html-slider-response", "video-slider-response", "canvas-slider-response",
                            "image-slider-response", "audio-slider-response"})
LIKERT_PLUGIN = "survey-likert"
SURVEY_PLUGINS = frozenset({"survey-likert", "survey-text", "survey-multi-choice", "survey-multi-select",
                            "survey-html-form", "survey"})
CHARACTER_COLUMNS = ("character", "char_id", "char", "letter", "glyph")
PRACTICE_COLUMNS = ("phase", "task", "block", "part", "stage", "trial_part", "section")
PRACTICE_FLAGS = ("practice", "is_practice")
TRUE_WORDS = frozenset({"true", "1", "yes"})


def looks_like_header(columns: list[str]) -> bool:
    """jsPsych if the columns include ``trial_type`` and ``trial_index`` or ``time_elapsed``."""
    keys = {column_key(c) for c in columns}
    return "trial_type" in keys and bool({"trial_index", "time_elapsed"} & keys)


def looks_like_json(text: str) -> bool:
    """jsPsych JSON: an array (or arrays) of objects with ``trial_type``."""
    head = text.lstrip()[:20000]
    return head.startswith(("[", "{")) and '"trial_type"' in head


def json_depth(text: str) -> int:
    """The deepest nesting of arrays and objects in JSON text (brackets in strings left out).

    >>> json_depth('[{"a": [1, "]]]"]}]'), json_depth("3")
    (3, 0)
    """
    depth = deepest = 0
    for match in re.finditer(r'"(?:\\.|[^"\\])*"|[\[\]{}]', text):
        token = match.group()
        if token in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif token in "]}":
            depth -= 1
    return deepest


def _json_chunks(path: Path, text: str, limits: ReadLimits) -> list[list[dict]]:
    depth = json_depth(text)
    if depth > limits.max_json_depth:
        raise InputFileError(path, f"JSON nested {depth} levels deep, over the limit of {limits.max_json_depth} "
                                   "(jsPsych data nest 3 or 4)")

    def number(digits: str) -> float | int:
        if len(digits) > limits.max_number_digits:
            raise InputFileError(path, f"a number of {len(digits)} characters, over the limit of "
                                       f"{limits.max_number_digits}")
        return float(digits) if any(c in digits for c in ".eE") else int(digits)

    decoder = json.JSONDecoder(parse_int=number, parse_float=number)
    chunks: list[list[dict]] = []
    position, end = 0, len(text)
    while True:
        while position < end and text[position] in " \t\r\n,":
            position += 1
        if position >= end:
            break
        try:
            value, position = decoder.raw_decode(text, position)
        except json.JSONDecodeError as exc:
            raise InputFileError(path, f"not valid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}") from None
        if isinstance(value, list) and value and all(isinstance(v, list) for v in value):
            chunks += value  # an array of results
        elif isinstance(value, list):
            chunks.append(value)
        elif isinstance(value, dict):
            if chunks and chunks[-1] and isinstance(chunks[-1][-1], dict) and value.get("trial_index") != 0:
                chunks[-1].append(value)  # JSON lines: one trial per line
            else:
                chunks.append([value])
        else:
            raise InputFileError(path, "a jsPsych JSON file holds arrays of trial objects")
    for chunk in chunks:
        if not all(isinstance(t, dict) for t in chunk):
            raise InputFileError(path, "a jsPsych JSON file holds arrays of trial objects")
    return [c for c in chunks if c]


def _cell(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, (dict, list)):
        return json.dumps(value, separators=(",", ":"), ensure_ascii=False)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return str(value)


def _table(path: Path, frame: pd.DataFrame, rows: np.ndarray, lines: np.ndarray, chunk: int,
           decimal_comma: bool = False, encoding: str = "utf-8", encoding_note: str = "") -> RawTable:
    columns = [str(c) for c in frame.columns]
    data = frame.astype(str)
    data.columns = range(data.shape[1])
    return RawTable(path, columns, data.reset_index(drop=True), rows, lines, decimal_comma, [[] for _ in columns],
                    {"chunk": chunk, "encoding": encoding, "encoding_note": encoding_note})


def load(path: Path, options: ReadOptions) -> list[RawTable]:
    """One table per result in the file (one for a single participant); a sheet of an
    ``.xlsx`` (jsPsych data opened and saved in Excel) is one result."""
    if path.suffix.lower() in SHEET_SUFFIXES:
        from hlstudy.cohorts.formats.tabular import grid_table

        table = grid_table(read_grid(path, options.sheet, options.limits))
        table.detail["chunk"] = 0
        return [table]
    text, encoding, note = read_text_detected(path, options.limits)
    if not text.strip():
        raise InputFileError(path, "the file is empty")
    if path.suffix.lower() == ".json" or looks_like_json(text):
        chunks = _json_chunks(path, text, options.limits)
        tables = []
        record = 0
        for k, chunk in enumerate(chunks):
            keys = list(dict.fromkeys(key for trial in chunk for key in trial))
            frame = pd.DataFrame([[_cell(t.get(key)) for key in keys] for t in chunk], columns=keys)
            # In JSON a "row" is the trial object's position in the whole file (1-based).
            rows = np.arange(record + 1, record + len(chunk) + 1)
            tables.append(_table(path, frame, rows, rows + 1, k))
            record += len(chunk)
        return tables
    lines = text.split("\n")
    header = lines[0]
    delimiter = sniff_delimiter(header)
    options.limits.check_columns(path, header.count(delimiter) + 1)
    starts = [i for i, line in enumerate(lines) if line == header]
    tables = []
    for k, start in enumerate(starts):
        stop = starts[k + 1] if k + 1 < len(starts) else len(lines)
        block = "\n".join(lines[start:stop])
        try:
            frame = pd.read_csv(io.StringIO(block), sep=delimiter, dtype=str, keep_default_na=False)
        except (pd.errors.ParserError, csv_errors()) as exc:
            raise InputFileError(path, f"not a readable jsPsych CSV (result {k + 1}, from line {start + 1}; "
                                       f"{reading_as(encoding, delimiter)}): {exc}") from None
        # Data rows of this block sit on the lines after its header (quoted newlines aside).
        spans = frame.apply(lambda col: col.str.count("\n")).sum(axis=1).to_numpy() + 1
        file_lines = start + 2 + np.concatenate([[0], np.cumsum(spans[:-1])]).astype(int)
        tables.append(_table(path, frame, np.arange(1, len(frame) + 1), file_lines, k, delimiter != ",", encoding,
                             note))
    return tables


def interpret(tables: list[RawTable], options: ReadOptions, personal: set[tuple[str, str]]) -> Interpretation:
    """Slider trials as ratings, survey trials as answers, everything else counted."""
    several = len({(t.file, t.detail.get("chunk")) for t in tables}) > len({t.file for t in tables})
    return merge([_interpret(t, options, personal, several) for t in tables])


def result_rater(table: RawTable, options: ReadOptions, personal: set[tuple[str, str]],
                 several_results: bool) -> tuple[str, str, set[tuple[str, str]], bool]:
    """The participant of one result: (id, where it came from, the (file, column) read as ids,
    whether the id is the file's stem)."""
    position = find_rater_column(table, options, personal, required=False)
    if position is None:
        if several_results:
            raise InputFileError(table.file, "this file holds several results (a JATOS export) but no participant "
                                             "column; add one with jsPsych.data.addProperties({subject: ...}) or "
                                             "pass --rater-column NAME")
        return table.file.stem, "file names", set(), True
    values = sorted(set(table.values(position)) - {""})
    if not values:
        raise InputFileError(table.file, "the participant column is empty", column=table.columns[position])
    if len(values) > 1:
        raise InputFileError(table.file, f"one result holds several participants in {table.columns[position]!r} "
                                         f"({len(values)} ids)", column=table.columns[position])
    return values[0], f"column {table.columns[position]!r}", {(table.file.name, table.columns[position])}, False


#: Where the package's own experiment took an id from that a lab chose itself (not a platform's).
LAB_ID_SOURCES = frozenset({"url:participant", "random", "jatos", ""})


def platform_ids(table: RawTable, rater_columns: set[tuple[str, str]]) -> list[Finding]:
    """A finding when ``participant_source`` (written by hlstudy's experiment) says the id came
    from a recruitment platform's URL parameter (``url:PROLIFIC_PID``, ``url:SONA_ID``, ``url:id``):
    such ids identify a person on that platform, numeric or not."""
    position = table.position("participant_source")
    if position is None or not rater_columns:
        return []
    sources = table.values(position).str.strip()
    platform = ~sources.isin(LAB_ID_SOURCES)
    if not platform.any():
        return []
    column = sorted(rater_columns)[0][1]
    first = int(np.flatnonzero(platform.to_numpy())[0])
    kind = f"platform id (participant_source {sources.iloc[first]})"
    return [Finding(table.file.name, column, kind, "content", int(table.rows[first]), int(platform.sum()))]


def _practice_rows(table: RawTable) -> np.ndarray:
    practice = np.zeros(len(table.data), dtype=bool)
    for name in PRACTICE_COLUMNS:
        position = table.position(name)
        if position is not None:
            practice |= table.values(position).map(is_practice).to_numpy()
    for name in PRACTICE_FLAGS:
        position = table.position(name)
        if position is not None:
            practice |= table.values(position).str.lower().isin(TRUE_WORDS).to_numpy()
    return practice


def _character(table: RawTable, options: ReadOptions, index: int, char_column: int | None,
               stimulus: int | None) -> str:
    texts = []
    if char_column is not None and table.values(char_column).iloc[index]:
        texts.append(table.values(char_column).iloc[index])
        where = char_column
    elif stimulus is not None:
        texts.append(table.values(stimulus).iloc[index])
        where = stimulus
    else:
        raise table.error("a slider trial without a stimulus or character column", None, index)
    target = options.character_map.lookup(texts) if options.character_map else None
    if target:
        return target
    try:
        if char_column is not None and where == char_column:
            return parse_character(texts[0])
        found = character_named_by(texts[0])
    except (CharacterError, AmbiguousName) as exc:
        raise table.error(f"{exc}; map it with --map FILE (stimulus,character)", where, index) from None
    if found is None:
        shown = texts[0] if len(texts[0]) <= 80 else texts[0][:77] + "..."
        raise table.error(f"the stimulus {shown!r} names no character; map it with --map FILE "
                          "(stimulus,character) or record the character with the trial's data", where, index)
    return found


def _interpret(table: RawTable, options: ReadOptions, personal: set[tuple[str, str]],
               several_results: bool) -> Interpretation:
    trial_type = table.position("trial_type")
    if trial_type is None:
        raise InputFileError(table.file, "no trial_type column: not jsPsych data")
    phase = table.position("phase")
    if phase is not None and (table.values(phase).str.lower() == "choice").any():
        raise InputFileError(table.file, "this is the data of a forced-choice experiment (phase 'choice': human or "
                                         "robot?), not of ratings: add it with `hlstudy cohort add DATA --task "
                                         "forced-choice --name NEW-COHORT`")
    rater, source, rater_columns, from_stem = result_rater(table, options, personal, several_results)
    types = table.values(trial_type)
    practice = _practice_rows(table)
    sliders = types.isin(SLIDER_PLUGINS).to_numpy()
    out = Interpretation(empty_ratings(), empty_answers(), rater_source=source, rater_columns=rater_columns,
                         raters_from_file_names=from_stem, id_findings=platform_ids(table, rater_columns))
    if (sliders & practice).any():
        out.excluded.append(Exclusion(int((sliders & practice).sum()), "slider trials", "practice / familiarisation"))
    rating_index = np.flatnonzero(sliders & ~practice)
    if options.role == "ratings" and rating_index.size:
        out.ratings = _ratings(table, options, rating_index, rater)
        low, high = table.position("slider_min"), table.position("slider_max")
        if low is not None and high is not None:
            out.declared_ranges = declared_ranges(table, rating_index, low, high, "slider_min/slider_max")
    survey = types.isin(SURVEY_PLUGINS).to_numpy() & ~practice
    answers, ignored_questions = survey_answers(table, options, np.flatnonzero(survey), rater)
    out.answers = answers
    other = types[~sliders & ~survey]
    for name, count in other.value_counts().sort_index().items():
        out.counted[f"{name or '(no type)'} trials"] = int(count)
    if ignored_questions:
        out.ignored.append(f"survey questions not used: {', '.join(repr(q) for q in sorted(ignored_questions))}")
    complete = table.position("session_complete")
    if complete is not None and not table.values(complete).str.strip().str.lower().isin(TRUE_WORDS).any():
        out.stopped = 1  # hlstudy's experiment saved this session as it went, and it never reached the end
    return out


def _ratings(table: RawTable, options: ReadOptions, index: np.ndarray, rater: str) -> pd.DataFrame:
    char_column = next((p for p in (table.position(c) for c in CHARACTER_COLUMNS) if p is not None), None)
    stimulus = table.position("stimulus")
    char_ids = [_character(table, options, int(i), char_column, stimulus) for i in index]
    keep = np.array([c != IGNORE for c in char_ids])
    index = index[keep]
    char_ids = [c for c in char_ids if c != IGNORE]
    response = table.position("response")
    if response is None:
        raise InputFileError(table.file, "no response column: the slider values are missing")
    raw = numbers_or_error(table.file, table.values(response).iloc[index], "response", table.decimal_comma,
                           table.rows[index], table.lines[index])
    rt = table.position("rt")
    rt_ms = (numbers_or_error(table.file, table.values(rt).iloc[index], "rt", table.decimal_comma, table.rows[index],
                              table.lines[index]) if rt is not None else None)
    order = table.position("trial_index")
    positions = (numbers_or_error(table.file, table.values(order).iloc[index], "trial_index", table.decimal_comma,
                                  table.rows[index], table.lines[index]) if order is not None
                 else np.arange(len(index), dtype=float))
    trial = pd.Series(positions).rank(method="first").to_numpy()
    return ratings_frame(table, index, np.full(len(index), rater, dtype=object), char_ids, raw, "response",
                         trial, None, rt_ms)


def survey_answers(table: RawTable, options: ReadOptions, index: np.ndarray,
                   rater: str) -> tuple[pd.DataFrame, set[str]]:
    """The questionnaire answers of the survey trials at ``index``, and the questions not used."""
    rows, ignored = [], set()
    response = table.position("response")
    types = table.values(table.position("trial_type"))
    codebook = options.codebook or {}
    by_key = {column_key(item): item for item in codebook}
    for i in index:
        text = table.values(response).iloc[i] if response is not None else ""
        if not text:
            continue
        try:
            answers = json.loads(text)
        except json.JSONDecodeError:
            raise table.error(f"a survey response that is not a JSON object: {text[:60]!r}", response, int(i)) from None
        if not isinstance(answers, dict):
            continue
        likert = types.iloc[i] == LIKERT_PLUGIN
        for question, value in answers.items():
            target = options.questionnaire_map.lookup([question]) if options.questionnaire_map else None
            if target == IGNORE:
                continue
            item = target or by_key.get(column_key(question))
            if item is None:
                if likert and options.role in ("ratings", "questionnaire") and codebook:
                    raise table.error(
                        f"survey-likert question {question!r} is not a codebook item; the codebook's items: "
                        f"{', '.join(codebook)} (map it with --questionnaire-map FILE, question,item, or ignore)",
                        response, int(i))
                ignored.add(question)
                continue
            rows.append({"rater": rater, "item": item, "text": _cell(value), "index_based": likert,
                         "file": str(table.file), "row": int(table.rows[i]), "line": int(table.lines[i]),
                         "column": f"response.{question}"})
    return (pd.DataFrame(rows) if rows else empty_answers()), ignored
