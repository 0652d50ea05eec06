"""Reading a forced-choice export ("Was this written by a human or by a robot?"): the data of
``hlstudy experiment build --task forced-choice`` (jsPsych CSV or JSON, one file per participant
or a JATOS export), or a long table with one row per answer.

* **The package's experiment**: the trials with ``phase`` ``choice`` are the answers (``answer``:
  ``human`` or ``robot``; ``stimulus_id``, ``character``, ``source``, ``trial_order``, ``rt``), a
  trial with ``phase`` ``confidence`` right after one holds its confidence (``response``, on the
  range ``confidence_min``/``confidence_max`` the data record); practice trials are counted and
  left out; the survey trials are the questionnaire's answers, read as for a rating export.
* **A long table**: ``rater`` (or a column named like one), ``stimulus`` (one drawing's id),
  ``source`` (``human``/``robot``: who drew it), ``answer`` (``human``/``robot``: what the rater
  said), optionally ``char_id`` (else the stimulus id must name the character), ``confidence``
  (its range from ``--raw-min``/``--raw-max``), ``trial``, ``rt_ms``.

Every value is checked where it is read: an error names the file, the row and the column.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

import hlstudy.cohorts.formats.jspsych as jspsych
import hlstudy.cohorts.formats.tabular as tabular
from hlstudy.characters import CharacterError, parse_character
from hlstudy.cohorts.formats.common import (
    Exclusion,
    RawTable,
    ReadOptions,
    empty_answers,
    find_rater_column,
    is_practice,
)
from hlstudy.cohorts.formats.naming import AmbiguousName, character_named_by
from hlstudy.cohorts.formats.read import SourceFile, identity_findings, scan_tables, source_files
from hlstudy.cohorts.formats.text import numbers_or_error, read_text, stripped_text
from hlstudy.cohorts.personal import Finding
from hlstudy.display import agree
from hlstudy.errors import InputFileError
from hlstudy.hashing import sha256_file

#: The two answers (and sources), as the data spell them.
ANSWERS = ("human", "robot")
#: One row per answer, and where it came from.
ANSWER_COLUMNS = ["rater", "stimulus", "char_id", "source", "answer", "confidence_raw", "trial", "rt_ms", "file",
                  "row", "line", "column"]
STIMULUS_ALIASES = ("stimulus", "stimulus_id", "drawing", "item")
SOURCE_ALIASES = ("source", "drawn_by", "origin", "truth")
ANSWER_ALIASES = ("answer", "choice", "judgement", "judgment", "response")
CONFIDENCE_ALIASES = ("confidence", "certainty", "sure")
CHARACTER_ALIASES = ("char_id", "character", "char", "letter", "glyph")


@dataclass(frozen=True)
class ChoiceExport:
    """A forced-choice export read into tidy frames (nothing written yet).

    ``choices``: :data:`ANSWER_COLUMNS`; ``answers``: questionnaire answers (as a rating
    export's); ``declared_range``: the confidence slider's (min, max) as the data record it.
    """

    format: str
    description: str
    source: Path
    files: tuple[SourceFile, ...]
    choices: pd.DataFrame
    answers: pd.DataFrame
    rater_source: str
    findings: tuple[Finding, ...]
    rater_findings: tuple[Finding, ...]
    excluded: tuple[Exclusion, ...] = ()
    ignored: tuple[str, ...] = ()
    declared_range: tuple[float, float] | None = None
    simulated_mark: bool = False
    stopped_sessions: int = 0
    ignored_files: tuple[str, ...] = field(default_factory=tuple)

    @property
    def personal_raters(self) -> bool:
        """True if the rater ids are personal."""
        return bool(self.rater_findings)


def _word(values: pd.Series) -> pd.Series:
    return stripped_text(values).str.lower()


def _checked_words(table: RawTable, position: int, index: np.ndarray, what: str) -> list[str]:
    words = _word(table.data[position]).iloc[index]
    bad = ~words.isin(ANSWERS)
    if bad.any():
        k = int(np.flatnonzero(bad.to_numpy())[0])
        raise table.error(f"{what} {table.values(position).iloc[index[k]]!r} is neither 'human' nor 'robot'",
                          position, int(index[k]))
    return list(words)


def _character_of(table: RawTable, char_column: int | None, stimulus_column: int, i: int) -> str:
    try:
        if char_column is not None and table.values(char_column).iloc[i]:
            return parse_character(table.values(char_column).iloc[i])
        found = character_named_by(table.values(stimulus_column).iloc[i])
    except (CharacterError, AmbiguousName) as exc:
        raise table.error(str(exc), char_column if char_column is not None else stimulus_column, i) from None
    if found is None:
        raise table.error(f"the stimulus {table.values(stimulus_column).iloc[i]!r} names no character; add a "
                          "char_id column", stimulus_column, i)
    return found


def _frame(table: RawTable, index: np.ndarray, rater: pd.Series | np.ndarray, stimulus: list[str],
           char_id: list[str], source: list[str], answer: list[str], confidence: np.ndarray, trial: np.ndarray,
           rt_ms: np.ndarray, column: str) -> pd.DataFrame:
    return pd.DataFrame({"rater": np.asarray(rater, dtype=object), "stimulus": stimulus, "char_id": char_id,
                         "source": source, "answer": answer, "confidence_raw": confidence, "trial": trial,
                         "rt_ms": rt_ms, "file": str(table.file), "row": table.rows[index].astype(int),
                         "line": table.lines[index].astype(int), "column": column})


def _numbers(table: RawTable, position: int | None, index: np.ndarray) -> np.ndarray:
    if position is None:
        return np.full(len(index), np.nan)
    return numbers_or_error(table.file, table.values(position).iloc[index], table.columns[position],
                            table.decimal_comma, table.rows[index], table.lines[index])


@dataclass
class _Read:
    choices: list[pd.DataFrame] = field(default_factory=list)
    answers: list[pd.DataFrame] = field(default_factory=list)
    rater_columns: set[tuple[str, str]] = field(default_factory=set)
    id_findings: list[Finding] = field(default_factory=list)
    ranges: dict[tuple[float, float], str] = field(default_factory=dict)
    practice: int = 0
    stopped: int = 0
    rater_source: str = ""
    from_stems: bool = False
    ignored: set[str] = field(default_factory=set)


def _read_jspsych(table: RawTable, options: ReadOptions, personal: set[tuple[str, str]], several: bool,
                  into: _Read) -> None:
    if table.position("trial_type") is None:
        raise InputFileError(table.file, "no trial_type column: not jsPsych data")
    rater, into.rater_source, columns, into.from_stems = jspsych.result_rater(table, options, personal, several)
    into.rater_columns |= columns
    into.id_findings += jspsych.platform_ids(table, columns)
    phase_at = table.position("phase")
    phases = _word(table.data[phase_at]) if phase_at is not None else pd.Series([""] * len(table.data))
    chosen = np.flatnonzero((phases == "choice").to_numpy())
    practice = phases.map(is_practice).to_numpy()
    into.practice += int(practice.sum())
    if not chosen.size:
        raise InputFileError(table.file, "no forced-choice trials (phase 'choice'): the data of `hlstudy experiment "
                                         "build --task forced-choice` have one per drawing; a rating export is added "
                                         "without --task")
    needed = {name: table.position(name) for name in ("stimulus_id", "source", "answer")}
    missing = [name for name, at in needed.items() if at is None]
    if missing:
        raise InputFileError(table.file, f"forced-choice trials without the column {', '.join(missing)} (written by "
                                         "the package's experiment)")
    stimulus_at, source_at, answer_at = needed["stimulus_id"], needed["source"], needed["answer"]
    stimuli = list(table.values(stimulus_at).iloc[chosen])
    char_at = table.position("character")
    char_ids = [_character_of(table, char_at, stimulus_at, int(i)) for i in chosen]
    sources = _checked_words(table, source_at, chosen, "source")
    answers = _checked_words(table, answer_at, chosen, "answer")
    # The confidence trial follows its choice trial: matched by stimulus id, the first after it.
    confidence = np.full(chosen.size, np.nan)
    confident = np.flatnonzero((phases == "confidence").to_numpy())
    if confident.size:
        response_at = table.position("response")
        values = _numbers(table, response_at, confident)
        ids = list(table.values(stimulus_at).iloc[confident])
        low, high = table.position("confidence_min"), table.position("confidence_max")
        if low is not None and high is not None:
            for lo, hi, i in zip(_numbers(table, low, confident), _numbers(table, high, confident), confident,
                                 strict=True):
                into.ranges.setdefault((float(lo), float(hi)), f"{table.file.name} row {int(table.rows[i])}: "
                                                               "confidence_min/confidence_max")
        before = np.searchsorted(chosen, confident) - 1  # the choice trial each one follows
        for k, position in enumerate(before):
            if position >= 0 and stimuli[position] == ids[k]:
                confidence[position] = values[k]
    order_at = table.position("trial_order")
    trial = _numbers(table, order_at, chosen) if order_at is not None else np.arange(1, chosen.size + 1, dtype=float)
    into.choices.append(_frame(table, chosen, np.full(chosen.size, rater, dtype=object), stimuli, char_ids, sources,
                               answers, confidence, trial, _numbers(table, table.position("rt"), chosen), "answer"))
    types = table.values(table.position("trial_type"))
    survey = types.isin(jspsych.SURVEY_PLUGINS).to_numpy() & ~practice
    answered, ignored = jspsych.survey_answers(table, options, np.flatnonzero(survey), rater)
    into.answers.append(answered)
    into.ignored |= ignored
    complete = table.position("session_complete")
    if complete is not None and not table.values(complete).str.strip().str.lower().isin(jspsych.TRUE_WORDS).any():
        into.stopped += 1


def _find(table: RawTable, aliases: tuple[str, ...], what: str, required: bool) -> int | None:
    found = [p for p in (table.position(a) for a in aliases) if p is not None]
    if not found and required:
        raise InputFileError(table.file, f"no {what} column (one of {', '.join(aliases)}); columns: {table.columns}")
    return found[0] if found else None


def _read_long(table: RawTable, options: ReadOptions, personal: set[tuple[str, str]], into: _Read) -> None:
    rater_at = find_rater_column(table, options, personal)
    into.rater_columns.add((table.file.name, table.columns[rater_at]))
    into.rater_source = f"column {table.columns[rater_at]!r}"
    stimulus_at = _find(table, STIMULUS_ALIASES, "stimulus", True)
    source_at = _find(table, SOURCE_ALIASES, "source (who drew it: human or robot)", True)
    answer_at = _find(table, ANSWER_ALIASES, "answer (human or robot)", True)
    char_at = _find(table, CHARACTER_ALIASES, "character", False)
    index = np.flatnonzero((table.values(rater_at) != "").to_numpy() | (table.values(answer_at) != "").to_numpy())
    raters = table.values(rater_at).iloc[index]
    if (raters == "").any():
        raise table.error("empty rater id", rater_at, int(index[int(np.flatnonzero((raters == "").to_numpy())[0])]))
    into.choices.append(_frame(
        table, index, raters.to_numpy(), list(table.values(stimulus_at).iloc[index]),
        [_character_of(table, char_at, stimulus_at, int(i)) for i in index],
        _checked_words(table, source_at, index, "source"), _checked_words(table, answer_at, index, "answer"),
        _numbers(table, _find(table, CONFIDENCE_ALIASES, "confidence", False), index),
        _numbers(table, _find(table, ("trial", "trial_order", "order"), "trial", False), index),
        _numbers(table, table.position("rt_ms"), index), table.columns[answer_at]))


def looks_like_jspsych(path: Path, options: ReadOptions) -> bool:
    """True for jsPsych data (JSON, or a CSV whose header has ``trial_type``)."""
    if path.suffix.lower() == ".xlsx":
        return False
    text = read_text(path, options.limits)
    header = text.split("\n", 1)[0]
    return jspsych.looks_like_json(text) or jspsych.looks_like_header([c.strip().strip('"') for c in
                                                                       header.replace(";", ",").split(",")])


def read_choice_export(source: str | Path, options: ReadOptions | None = None) -> ChoiceExport:
    """Read a forced-choice export (see the module docstring); nothing is written, the source is
    never modified, personal data are found (not acted on).

    >>> import tempfile
    >>> source = Path(tempfile.mkdtemp()) / "answers.csv"
    >>> _ = source.write_text("rater,stimulus,source,answer\\nP1,robot-A_Uppercase,robot,human\\n"
    ...                       "P1,human-A_Uppercase,human,human\\n")
    >>> export = read_choice_export(source)
    >>> export.format, export.choices[["char_id", "source", "answer"]].values.tolist()
    ('long', [['A_Uppercase', 'robot', 'human'], ['A_Uppercase', 'human', 'human']])
    """
    options = options or ReadOptions()
    files, skipped = source_files(source)
    kinds = {path: looks_like_jspsych(path, options) for path in files}
    if len(set(kinds.values())) > 1:
        raise InputFileError(source, "the folder mixes jsPsych data and plain tables; one cohort is one export")
    own = next(iter(kinds.values()))
    tables = [t for path in files for t in (jspsych.load(path, options) if own else tabular.load(path, options))]
    findings = scan_tables(tables)
    personal = {(f.file, f.column) for f in findings}
    read = _Read()
    several = len({(t.file, t.detail.get("chunk")) for t in tables}) > len({t.file for t in tables})
    for table in tables:
        if own:
            _read_jspsych(table, options, personal, several, read)
        else:
            _read_long(table, options, personal, read)
    choices = pd.concat(read.choices, ignore_index=True)
    choices["rater"] = stripped_text(choices["rater"].astype(str))
    answers = pd.concat(read.answers, ignore_index=True) if read.answers else empty_answers()
    findings, rater_findings = identity_findings(source, files, list(choices["rater"].unique()), findings,
                                                 read.rater_columns, read.from_stems, read.id_findings)
    if len(read.ranges) > 1:
        said = "; ".join(f"[{lo:g}, {hi:g}] in {where}" for (lo, hi), where in list(read.ranges.items())[:3])
        raise InputFileError(source, f"the export records different confidence ranges ({said}); one cohort has one "
                                     "confidence slider")
    excluded = ((Exclusion(read.practice, agree(read.practice, "practice trial"), "practice / familiarisation"),)
                if read.practice else ())
    fmt = "jspsych" if own else "long"
    description = ("forced-choice jsPsych data (hlstudy experiment --task forced-choice)" if own
                   else "forced-choice long table (one row per answer)")
    if len(files) > 1:
        description += f", {len(files)} files"
    ignored = ((f"survey questions not used: {', '.join(repr(q) for q in sorted(read.ignored))}",)
               if read.ignored else ())
    return ChoiceExport(
        format=fmt, description=description, source=Path(source),
        files=tuple(SourceFile(p.name, p.stat().st_size, sha256_file(p)) for p in files),
        choices=choices, answers=answers, rater_source=read.rater_source or "file names",
        findings=tuple(findings), rater_findings=tuple(rater_findings), excluded=excluded, ignored=ignored,
        declared_range=next(iter(read.ranges), None), simulated_mark=tabular.has_simulated_mark(tables),
        stopped_sessions=read.stopped, ignored_files=tuple(skipped))
