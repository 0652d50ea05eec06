"""Reading a rating export: detect its format (or take the one given), read it with the
format's module, scan it for personal data, and return an :class:`Export` (see
:mod:`hlstudy.cohorts.formats` for the formats and the detection order)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

import hlstudy.cohorts.formats.gforms as gforms
import hlstudy.cohorts.formats.jspsych as jspsych
import hlstudy.cohorts.formats.psychopy as psychopy
import hlstudy.cohorts.formats.qualtrics as qualtrics
import hlstudy.cohorts.formats.tabular as tabular
from hlstudy.cohorts.formats.common import (
    Exclusion,
    Interpretation,
    RawTable,
    ReadOptions,
)
from hlstudy.cohorts.formats.text import ENCODING_NAMES, SUPPORTED_SUFFIXES, read_grid, read_text, stripped_text
from hlstudy.cohorts.personal import Finding, scan_column_names, scan_file_name, scan_ids, scan_values
from hlstudy.errors import InputFileError
from hlstudy.hashing import sha256_file

FORMATS = ("long", "wide", "qualtrics", "jspsych", "psychopy", "gforms")
FORMAT_TITLES = {"long": "long table (one row per rating)", "wide": "wide table (one row per rater)",
                 "qualtrics": "Qualtrics export", "jspsych": "jsPsych data", "psychopy": "PsychoPy Builder data",
                 "gforms": "Google Forms responses"}
_MODULES = {"qualtrics": qualtrics, "jspsych": jspsych, "psychopy": psychopy, "gforms": gforms}

__all__ = ["FORMATS", "FORMAT_TITLES", "Export", "SourceFile", "detect_format", "identity_findings", "read_export",
           "source_files"]


@dataclass(frozen=True)
class SourceFile:
    """Identity of one file read: its name (never its folder), size and SHA-256."""

    name: str
    size: int
    sha256: str


@dataclass(frozen=True)
class Export:
    """A rating export read into tidy frames (nothing written anywhere yet).

    ``ratings``: rater (as in the file), char_id, raw (NaN = empty cell), trial,
    timestamp, rt_ms, and where each came from (file, row, line, column).
    ``answers``: rater, item (codebook name), text (as given), index_based (jsPsych
    survey-likert option index), file, row, line, column.
    """

    format: str
    description: str
    source: Path
    files: tuple[SourceFile, ...]
    ratings: pd.DataFrame
    answers: pd.DataFrame
    excluded: tuple[Exclusion, ...]
    ignored: tuple[str, ...]
    rater_source: str
    findings: tuple[Finding, ...]
    rater_findings: tuple[Finding, ...]
    simulated_mark: bool = False
    ignored_files: tuple[str, ...] = field(default_factory=tuple)
    declared_range: tuple[float, float] | None = None  # the slider's (min, max) as the export records it
    declared_by: str = ""  # where: "export.csv row 1: slider_min/slider_max"
    stopped_sessions: int = 0  # sessions saved as they went that never reached the end (kept, counted)

    @property
    def personal_raters(self) -> bool:
        """True if the rater ids are personal (by their column's name or their content)."""
        return bool(self.rater_findings)


def source_files(source: str | Path) -> tuple[list[Path], list[str]]:
    """The files a source stands for (a file, or a folder's readable files) and the names
    of the folder's files that were skipped (other suffixes, hidden files).

    >>> source_files("no/such/file")
    Traceback (most recent call last):
    hlstudy.errors.InputFileError: no/such/file: no such file or folder
    """
    path = Path(source)
    if path.is_file():
        return [path], []
    if path.is_dir():
        files: list[Path] = []
        skipped: list[str] = []
        for item in sorted(path.iterdir()):
            if item.name.startswith((".", "~$")) or not item.is_file():
                continue
            if item.suffix.lower() in SUPPORTED_SUFFIXES:
                files.append(item)
            else:
                skipped.append(item.name)
        if not files:
            raise InputFileError(path, f"the folder holds no rating files ({', '.join(SUPPORTED_SUFFIXES)})")
        return files, skipped
    if path.exists():
        from hlstudy.cohorts.formats.text import special_kind

        raise InputFileError(path, f"is {special_kind(path.stat().st_mode)}, not a file of data nor a folder")
    raise InputFileError(path, "no such file or folder")


def detect_format(path: Path, options: ReadOptions | None = None) -> str:
    """The format of one file (see the module docstring for the order of the checks)."""
    options = options or ReadOptions()
    suffix = path.suffix.lower()
    if suffix != ".xlsx":
        text = read_text(path, options.limits)
        if jspsych.looks_like_json(text):
            return "jspsych"
        if suffix == ".json":
            raise InputFileError(path, "a .json file is read as jsPsych data, but this one has no trial_type")
    grid = read_grid(path, options.sheet, options.limits)
    header = [str(c).strip() for c in grid.cells.iloc[0]]
    if qualtrics.looks_like(grid):
        return "qualtrics"
    if jspsych.looks_like_header(header):
        return "jspsych"
    if psychopy.looks_like(grid):
        return "psychopy"
    if gforms.looks_like(grid):
        return "gforms"
    table = tabular.grid_table(grid)
    return "long" if tabular.is_long(table, options) else "wide"


def _load(fmt: str, path: Path, options: ReadOptions) -> list[RawTable]:
    module = _MODULES.get(fmt, tabular)
    return module.load(path, options)


def _interpret(fmt: str, tables: list[RawTable], options: ReadOptions,
               personal: set[tuple[str, str]]) -> Interpretation:
    if fmt in ("long", "wide"):
        return tabular.interpret(tables, options, personal, layout=fmt)
    return _MODULES[fmt].interpret(tables, options, personal)


def scan_tables(tables: list[RawTable]) -> list[Finding]:
    findings: list[Finding] = []
    seen: set[tuple[str, str, str]] = set()
    for table in tables:
        for finding in scan_column_names(table.file.name, table.columns):
            key = (finding.file, finding.column, "name")
            if key not in seen:
                seen.add(key)
                findings.append(finding)
        for position, column in enumerate(table.columns):
            if (table.file.name, column, "name") in seen or (table.file.name, column, "content") in seen:
                continue
            for finding in scan_values(table.file.name, column, table.data[position], table.rows):
                seen.add((finding.file, finding.column, "content"))
                findings.append(finding)
    return findings


def identity_findings(source: str | Path, files: list[Path], raters: list[str], findings: list[Finding],
                      rater_columns: set[tuple[str, str]], raters_from_file_names: bool,
                      id_findings: list[Finding]) -> tuple[list[Finding], list[Finding]]:
    """Every personal-data finding of an export and those that make its rater ids personal: the
    cell findings of the rater columns, file stems read as ids, ids that are people's names or
    e-mails whatever their column, ids a platform gave (``id_findings``), and a file or folder
    named after a participant.

    >>> found, raters = identity_findings("x.csv", [Path("x.csv")], ["ann@uni.example"], [], set(), False, [])
    >>> [f.column for f in raters], len(found)
    (['rater ids'], 1)
    """
    findings = list(findings)
    rater_findings = [f for f in findings if (f.file, f.column) in rater_columns]
    if raters_from_file_names:
        found = scan_values(str(Path(source).name), "file name", pd.Series([p.stem for p in files]))
        rater_findings += found
        findings += found
    if not rater_findings:  # ids that are people's names or e-mails, whatever their column is called
        found = scan_ids(str(Path(source).name), "rater ids", raters)
        rater_findings += found
        findings += found
    rater_findings += id_findings  # e.g. jsPsych's participant_source: a platform's URL id
    findings += id_findings
    # A file or folder named after a participant: found like any other personal value.
    names = [(f"the name of file {k + 1} of {len(files)}", p.name) for k, p in enumerate(files)]
    if Path(source).is_dir():
        names.append(("the folder's name", Path(source).name))
    findings += [f for label, name in names for f in scan_file_name(name, label)]
    return findings, rater_findings


def _with_detected_format(exc: InputFileError, files: list[Path], options: ReadOptions, fmt: str) -> InputFileError:
    """A reading error under a ``--format`` the user gave: the same error, plus the format the
    file looks like when that is another one (instead of advice that fits the wrong format)."""
    try:
        detected = detect_format(files[0], options)
    except InputFileError:
        return exc
    if detected == fmt:
        return exc
    return InputFileError(exc.path, f"this looks like {FORMAT_TITLES[detected]}, not --format {fmt}: use --format "
                                    f"{detected} (or leave --format out to detect it); read as --format {fmt}: "
                                    f"{exc.message}", row=exc.row, column=exc.column, line=exc.line)


def read_export(source: str | Path, options: ReadOptions | None = None, fmt: str = "auto") -> Export:
    """Read a rating (or questionnaire) export; detect its format unless ``fmt`` is given.

    Nothing is written and the source is never modified.  Personal data are found, not
    acted on: the caller (``cohort add``) refuses or drops them.

    >>> import tempfile
    >>> from pathlib import Path
    >>> source = Path(tempfile.mkdtemp()) / "export.csv"
    >>> _ = source.write_text("rater,char_id,value\\nP1,A_Uppercase,55\\nP1,B_Lowercase,70\\n")
    >>> export = read_export(source)
    >>> export.format, len(export.ratings)
    ('long', 2)
    """
    options = options or ReadOptions()
    if fmt != "auto" and fmt not in FORMATS:
        raise InputFileError(source, f"unknown format {fmt!r}; choose auto or one of {', '.join(FORMATS)}")
    files, skipped = source_files(source)
    if len(files) > 1:
        options.limits.check_size(Path(source), sum(p.stat().st_size for p in files), "the folder's files together")
    formats = {path: (detect_format(path, options) if fmt == "auto" else fmt) for path in files}
    kinds = sorted(set(formats.values()))
    if len(kinds) > 1:
        by_kind = {k: [p.name for p, f in formats.items() if f == k] for k in kinds}
        raise InputFileError(source, f"the folder mixes formats: {by_kind}; one cohort is one export format")
    chosen = kinds[0]
    try:
        tables = [table for path in files for table in _load(chosen, path, options)]
        findings = scan_tables(tables)
        personal = {(f.file, f.column) for f in findings}
        interpretation = _interpret(chosen, tables, options, personal)
    except InputFileError as exc:
        if fmt == "auto":
            raise
        raise _with_detected_format(exc, files, options, fmt) from None
    ratings = interpretation.ratings.reset_index(drop=True)
    if len(ratings):
        ratings["rater"] = stripped_text(ratings["rater"])
    findings, rater_findings = identity_findings(
        source, files, list(ratings["rater"].unique()) if len(ratings) else [], findings,
        interpretation.rater_columns, interpretation.raters_from_file_names, interpretation.id_findings)
    ranges = interpretation.declared_ranges
    if len(ranges) > 1:
        said = "; ".join(f"[{lo:g}, {hi:g}] in {where}" for (lo, hi), where in list(ranges.items())[:3])
        raise InputFileError(source, f"the export records different slider ranges ({said}); one cohort has one "
                                     "slider: add each range as a cohort of its own")
    declared = next(iter(ranges), None)
    if declared is not None and not declared[1] > declared[0]:
        raise InputFileError(source, f"the export records a slider range [{declared[0]:g}, {declared[1]:g}] whose "
                                     f"maximum is not above its minimum ({ranges[declared]})")
    description = f"{FORMAT_TITLES[chosen]}"
    if chosen == "qualtrics":
        description += f", {tables[0].detail.get('header_rows', 1)} header rows"
    unusual = sorted({t.detail.get("encoding", "utf-8") for t in tables} - {"utf-8", "utf-8-sig", "utf-16", "utf-32"})
    if unusual:
        description += ", " + " and ".join(ENCODING_NAMES.get(e, e) for e in unusual) + " text"
        # each file decoded on its own: say which (by position: a file's name may be a person's) and where
        said = {path: t.detail["encoding_note"] for t in tables if t.detail.get("encoding_note")
                for path in [t.file]}
        where = [(f"file {files.index(path) + 1} of {len(files)}: " if len(files) > 1 else "") + note
                 for path, note in said.items() if path in files]
        description += f" ({'; '.join(where[:3])}{'; ...' if len(where) > 3 else ''})" if where else ""
    if len(files) > 1:
        description += f", {len(files)} files"
    elif chosen == "jspsych" and len(tables) > 1:
        description += f", {len(tables)} results concatenated"
    return Export(
        format=chosen, description=description, source=Path(source),
        files=tuple(SourceFile(p.name, p.stat().st_size, sha256_file(p)) for p in files),
        ratings=ratings, answers=interpretation.answers.reset_index(drop=True),
        excluded=tuple(interpretation.excluded),
        ignored=tuple(interpretation.ignored) + tuple(f"{n} {what}" for what, n in interpretation.counted.items()),
        rater_source=interpretation.rater_source, findings=tuple(findings), rater_findings=tuple(rater_findings),
        simulated_mark=tabular.has_simulated_mark(tables), ignored_files=tuple(skipped),
        declared_range=declared, declared_by=ranges.get(declared, "") if declared else "",
        stopped_sessions=interpretation.stopped,
    )

