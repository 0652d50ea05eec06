"""Forced-choice cohorts: raters shown drawings answered "Was this written by a human or by a
robot?"; stored, read and added like rating cohorts, as a cohort of their own kind.

``ratings/<cohort>/`` holds ``cohort.toml`` with ``kind = "forced-choice"`` (its ``[slider]``:
the confidence slider's range and labels), ``answers.csv`` (one row per answer: ``rater``,
``stimulus``, ``char_id``, ``source`` and ``answer``, each ``human`` or ``robot``, and
``confidence_raw``, ``confidence`` (0-100), ``trial``, ``rt_ms`` where the export had them; a
simulated cohort's rows start with ``data = SIMULATED``), an optional ``questionnaire.csv``,
``provenance.json`` and, for real data, a ``.gitignore``.  It is written by the same atomic
staging as a rating cohort (:func:`hlstudy.cohorts.folders.write_cohort_files`), and
``cohort remove``, ``restore`` and ``rename`` work on it unchanged.

``cohort add --task forced-choice`` keeps every guard of a rating cohort: personal data refused
(or left out with pseudonymous rater ids), a rater answering one drawing twice refused with both
rows named, one drawing with two sources or characters refused, the same export or the same
answers as another cohort refused, the SIMULATED mark kept, nothing written unless everything
validates.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from dataclasses import replace as replaced
from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.characters import CHAR_IDS, get_character
from hlstudy.cohorts.folders import (
    ANSWERS_FILE,
    FORCED_CHOICE,
    FORMAT_VERSION,
    AddReport,
    CohortError,
    CohortMeta,
    check_cohort_name,
    cohort_provenance,
    cohort_questionnaire,
    open_cohort_folder,
    select_cohorts,
    write_cohort_files,
)
from hlstudy.cohorts.formats.common import ReadOptions
from hlstudy.cohorts.formats.text import numbers_or_error, stripped_text
from hlstudy.cohorts.normalise import SliderRangeError, normalise_slider
from hlstudy.cohorts.personal import personal_kind_of_id, pseudonyms, scan_text, source_redactor
from hlstudy.display import counted
from hlstudy.errors import InputFileError
from hlstudy.escaping import from_spreadsheet, to_spreadsheet
from hlstudy.paths import ProjectPaths
from hlstudy.provenance import Provenance, with_provenance

CANONICAL_ANSWER_COLUMNS = ("rater", "stimulus", "char_id", "source", "answer", "confidence_raw", "confidence",
                            "trial", "rt_ms")
#: The confidence slider's ends (the package's experiment): a guess on the left, certainty on the right.
CONFIDENCE_LABELS = ("guessing", "certain")
#: The confidence range of the package's experiment (and of a long table without one declared).
CONFIDENCE_RANGE = (0.0, 100.0)
WORDS = ("human", "robot")


@dataclass(frozen=True)
class ForcedChoiceCohort:
    """One forced-choice cohort read and validated: ``answers`` one row per answer (cohort,
    rater, stimulus, char_id, letter, case, source, answer as ``human``/``robot``, and
    confidence, trial, rt_ms where recorded); ``n_missing``: (rater, stimulus) cells without an
    answer."""

    meta: CohortMeta
    folder: Path
    answers: pd.DataFrame
    n_missing: int
    responses: object | None = None
    provenance: dict = field(default_factory=dict)

    @property
    def n_raters(self) -> int:
        """Number of raters with at least one answer."""
        return int(self.answers["rater"].nunique())


def _first(mask: np.ndarray | pd.Series) -> int:
    return int(np.flatnonzero(np.asarray(mask))[0])


def check_one_source_per_stimulus(answers: pd.DataFrame, where: str | Path) -> None:
    """A drawing has one source and one character: an id with two is an error naming the row.

    >>> frame = pd.DataFrame({"stimulus": ["s1", "s1"], "source": ["human", "robot"], "char_id": ["A_Uppercase"] * 2})
    >>> check_one_source_per_stimulus(frame, "answers.csv")
    Traceback (most recent call last):
    ...
    hlstudy.errors.InputFileError: answers.csv, row 2, column 'source': the stimulus 's1' is 'robot' here but ...
    """
    for column in ("source", "char_id"):
        first = answers.groupby("stimulus", sort=False)[column].transform("first")
        differs = (answers[column].astype(str) != first.astype(str)).to_numpy()
        if differs.any():
            i = _first(differs)
            row = answers.iloc[i]
            raise InputFileError(row.get("file", where), f"the stimulus {row['stimulus']!r} is {row[column]!r} here "
                                 f"but {first.iloc[i]!r} in an earlier row: one drawing has one {column}",
                                 row=int(row["row"]) if "row" in answers else i + 1, column=column,
                                 line=int(row["line"]) if "line" in answers else None)


def refuse_duplicate_answers(answers: pd.DataFrame) -> None:
    """A rater who answered one drawing twice is an error naming both rows."""
    duplicated = answers.duplicated(["rater", "stimulus"], keep=False)
    if not duplicated.any():
        return
    first = answers[duplicated].iloc[0]
    same = answers[duplicated & (answers["rater"] == first["rater"]) & (answers["stimulus"] == first["stimulus"])]
    rows = ", ".join(f"{r.file} row {r.row}" if r.file != first["file"] else f"row {r.row}" for r in same.itertuples())
    who = "a rater" if personal_kind_of_id(first["rater"]) else f"rater {first['rater']!r}"
    raise InputFileError(first["file"], f"duplicate answer: {who} answered the stimulus {first['stimulus']!r} more "
                                        f"than once ({rows}); {int(duplicated.sum())} duplicated cells in all",
                         row=int(first["row"]), column=str(first["column"]), line=int(first["line"]))


# ---------------------------------------------------------------- the canonical file
def canonical_answers_csv(answers: pd.DataFrame, simulated: bool) -> str:
    """The text of a canonical ``answers.csv`` (confidence with full precision).

    >>> frame = pd.DataFrame({"rater": ["P1"], "stimulus": ["robot-A_Uppercase"], "char_id": ["A_Uppercase"],
    ...                       "source": ["robot"], "answer": ["human"]})
    >>> print(canonical_answers_csv(frame, True), end="")
    data,rater,stimulus,char_id,source,answer
    SIMULATED,P1,robot-A_Uppercase,A_Uppercase,robot,human
    """
    frame = pd.DataFrame({c: answers[c].astype(str) for c in ("rater", "stimulus", "char_id", "source", "answer")})
    for extra in ("confidence_raw", "confidence", "trial", "rt_ms"):
        if extra in answers.columns and answers[extra].notna().any():
            values = answers[extra].astype(float)
            whole = (values.dropna() == values.dropna().round()).all() and extra in ("confidence_raw", "trial", "rt_ms")
            frame[extra] = values.astype("Int64") if whole else values
    if simulated:
        frame.insert(0, "data", "SIMULATED")
    return to_spreadsheet(frame).to_csv(index=False, lineterminator="\n")


def read_canonical_answers(path: Path, meta: CohortMeta) -> pd.DataFrame:
    """A cohort's ``answers.csv`` with every value checked (confidence recomputed from its raw value)."""
    try:
        frame = pd.read_csv(path, dtype=str, keep_default_na=False)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise InputFileError(path, f"cannot read: {exc}") from None
    columns = [c for c in frame.columns if c != "data"]
    missing = [c for c in ("rater", "stimulus", "char_id", "source", "answer") if c not in columns]
    unknown = [c for c in columns if c not in CANONICAL_ANSWER_COLUMNS]
    if missing or unknown:
        raise InputFileError(path, f"not a canonical forced-choice file (missing {missing}, unknown {unknown}); "
                                   "cohort folders are written by `hlstudy cohort add`")
    if "data" in frame.columns:
        if not meta.simulated or not (frame["data"] == "SIMULATED").all():
            raise InputFileError(path, "rows marked data = SIMULATED in a cohort whose cohort.toml says "
                                       "simulated = false (or the mark is incomplete)", column="data")
    elif meta.simulated:
        raise InputFileError(path, "a simulated cohort's answers must carry data = SIMULATED", column="data")
    if frame.empty:
        raise InputFileError(path, "no answers")
    frame["rater"] = stripped_text(from_spreadsheet(frame["rater"]))
    frame["stimulus"] = from_spreadsheet(frame["stimulus"])
    for column in ("rater", "stimulus"):
        if (frame[column] == "").any():
            raise InputFileError(path, f"empty {column}", row=_first(frame[column] == "") + 1, column=column)
    bad = ~frame["char_id"].isin(CHAR_IDS)
    if bad.any():
        i = _first(bad)
        raise InputFileError(path, f"unknown character id {frame['char_id'].iloc[i]!r}", row=i + 1, column="char_id")
    for column in ("source", "answer"):
        bad = ~frame[column].isin(WORDS)
        if bad.any():
            i = _first(bad)
            raise InputFileError(path, f"{column} {frame[column].iloc[i]!r} is neither 'human' nor 'robot'", row=i + 1,
                                 column=column)
    duplicated = frame.duplicated(["rater", "stimulus"])
    if duplicated.any():
        raise InputFileError(path, "duplicate (rater, stimulus)", row=_first(duplicated) + 1, column="stimulus")
    check_one_source_per_stimulus(frame.assign(row=np.arange(1, len(frame) + 1)), path)
    answers = pd.DataFrame({"cohort": meta.name, "rater": frame["rater"], "stimulus": frame["stimulus"],
                            "char_id": pd.Categorical(frame["char_id"], categories=list(CHAR_IDS), ordered=True),
                            "letter": frame["char_id"].map(lambda c: get_character(c).letter),
                            "case": frame["char_id"].map(lambda c: get_character(c).case),
                            "source": frame["source"], "answer": frame["answer"]})
    if "confidence_raw" in frame.columns:
        raw = numbers_or_error(path, frame["confidence_raw"], "confidence_raw", False)
        stored = numbers_or_error(path, frame["confidence"], "confidence", False) if "confidence" in frame else raw
        present = np.isfinite(raw)
        try:
            scores = np.full(raw.size, np.nan)
            scores[present] = normalise_slider(raw[present], meta.raw_min, meta.raw_max).scores
        except SliderRangeError as exc:
            i = int(np.flatnonzero(present)[int(exc.positions[0])])
            raise InputFileError(path, f"confidence_raw {raw[i]!r} outside the confidence range of cohort.toml "
                                       f"[{meta.raw_min:g}, {meta.raw_max:g}]", row=i + 1,
                                 column="confidence_raw") from None
        off = present & ~(np.abs(scores - stored) <= 1e-7)
        if off.any():
            i = _first(off)
            raise InputFileError(path, f"confidence {stored[i]!r} does not follow from confidence_raw {raw[i]!r} and "
                                       "the range of cohort.toml; was cohort.toml edited?", row=i + 1,
                                 column="confidence")
        answers["confidence"] = scores
    for extra in ("confidence_raw", "trial", "rt_ms"):
        if extra in frame.columns:
            answers[extra] = numbers_or_error(path, frame[extra], extra, False)
    return answers


def load_forced_choice_cohort(folder: str | Path, codebook: dict | None = None) -> ForcedChoiceCohort:
    """Read and validate a forced-choice cohort folder.

    >>> load_forced_choice_cohort(ProjectPaths.discover().ratings / "simulated-forced-choice").n_raters
    20
    """
    folder = Path(folder)
    meta = open_cohort_folder(folder, FORCED_CHOICE)
    answers = read_canonical_answers(folder / ANSWERS_FILE, meta)
    responses = cohort_questionnaire(folder, meta, set(answers["rater"].unique()), codebook)
    provenance = cohort_provenance(folder)
    n_missing = int(answers["rater"].nunique() * answers["stimulus"].nunique() - len(answers))
    return ForcedChoiceCohort(meta, folder, answers.reset_index(drop=True), n_missing, responses, provenance)


def load_forced_choice(cohorts: list[str] | None = None, *, project: str | Path | ProjectPaths | None = None,
                       allow_mixed: bool = False) -> pd.DataFrame:
    """The answers of a project's forced-choice cohorts, one row per answer.

    Parameters
    ----------
    cohorts : list of str, optional
        Forced-choice cohort names.  Default: every real one when one exists, else the
        simulated ones (the project ships ``simulated-forced-choice``).
    project : path or ProjectPaths, optional
        The project folder (default: found from the current folder).
    allow_mixed : bool
        Combine simulated and real cohorts (refused otherwise).

    Returns
    -------
    DataFrame
        ``cohort``, ``rater``, ``rater_key`` (``cohort/rater``), ``stimulus``, ``char_id``
        (ordered categorical), ``letter``, ``case``, ``source`` (``human``/``robot``: who drew it),
        ``answer`` (1: judged human, 0: judged robot), ``answer_text``, ``confidence`` (0-100,
        where recorded), ``trial``, ``rt_ms``, ``simulated``; ``attrs["hlstudy"]`` the provenance.
        The frame :func:`hlstudy.analyse_forced_choice` takes.

    Examples
    --------
    >>> import hlstudy as hl
    >>> answers = hl.load_forced_choice()
    >>> len(answers), answers["stimulus"].nunique(), answers.attrs["hlstudy"].simulated
    (2080, 104, True)
    """
    paths = ProjectPaths.of(project)
    selection = select_cohorts(paths, cohorts, allow_mixed, kind=FORCED_CHOICE)
    return combine_answers([load_forced_choice_cohort(paths.ratings / n) for n in selection.names])


def combine_answers(cohorts: list[ForcedChoiceCohort]) -> pd.DataFrame:
    """One answers frame over forced-choice cohorts (``rater_key`` = ``cohort/rater``, answer as 1/0),
    carrying their provenance."""
    frames = []
    for cohort in cohorts:
        frame = cohort.answers.copy()
        frame.insert(2, "rater_key", cohort.meta.name + "/" + frame["rater"].astype(str))
        frame["answer_text"] = frame["answer"]
        frame["answer"] = (frame["answer"] == "human").astype(int)
        frame["simulated"] = cohort.meta.simulated
        frames.append(frame)
    combined = pd.concat(frames, ignore_index=True)
    combined["char_id"] = pd.Categorical(combined["char_id"].astype(str), categories=list(CHAR_IDS), ordered=True)
    provenance = Provenance(simulated=any(c.meta.simulated for c in cohorts),
                            cohorts=tuple(c.meta.name for c in cohorts))
    return with_provenance(combined, provenance)


# ---------------------------------------------------------------- adding a cohort
@dataclass(frozen=True)
class ChoiceRequest:
    """Everything ``cohort add --task forced-choice`` was asked (see :func:`add_forced_choice_cohort`)."""

    source: str | Path
    name: str
    raw_min: float | None = None
    raw_max: float | None = None
    reading: ReadOptions = ReadOptions()
    metadata: object | None = None  # hlstudy.cohorts.intake.Metadata
    replace: bool = False
    drop_personal: bool = False
    simulated: bool = False
    declare_real: str = ""
    allow_duplicate: bool = False
    invalid_answers: str = "refuse"


def _confidence(choices: pd.DataFrame, low: float, high: float) -> pd.DataFrame:
    raw = choices["confidence_raw"].to_numpy(dtype=float)
    present = np.isfinite(raw)
    outside = present & ((raw < low) | (raw > high))
    if outside.any():
        bad = choices.iloc[_first(outside)]
        raise InputFileError(bad["file"], f"{counted(int(outside.sum()), 'confidence value')} outside the confidence "
                                          f"range [{low:g}, {high:g}], first {float(bad['confidence_raw']):g}; check "
                                          "--raw-min/--raw-max", row=int(bad["row"]), line=int(bad["line"]),
                             column="confidence")
    scores = np.full(raw.size, np.nan)
    if present.any():
        scores[present] = normalise_slider(raw[present], low, high).scores
    return choices.assign(confidence=scores)


def _confidence_range(export, raw_min: float | None, raw_max: float | None) -> tuple[float, float, str]:
    has = bool(np.isfinite(export.choices["confidence_raw"].to_numpy(dtype=float)).any())
    if (raw_min is None) != (raw_max is None):
        raise CohortError("give both --raw-min and --raw-max (the confidence scale's ends), or neither")
    declared = export.declared_range
    if declared is not None:
        if raw_min is not None and (raw_min, raw_max) != declared:
            raise CohortError(f"--raw-min/--raw-max [{raw_min:g}, {raw_max:g}] disagree with the confidence range "
                              f"the export records [{declared[0]:g}, {declared[1]:g}]")
        return float(declared[0]), float(declared[1]), (f"confidence range [{declared[0]:g}, {declared[1]:g}] as "
                                                        "the export records it")
    if raw_min is not None:
        if not raw_max > raw_min:
            raise CohortError(f"--raw-max ({raw_max:g}) must be greater than --raw-min ({raw_min:g})")
        return float(raw_min), float(raw_max), f"confidence range [{raw_min:g}, {raw_max:g}] from --raw-min/--raw-max"
    if has:
        raise CohortError("the export has confidence values but records no range: give the confidence scale's ends "
                          "with --raw-min and --raw-max")
    return (*CONFIDENCE_RANGE, "no confidence recorded")


def _same_answers_as(paths: ProjectPaths, name: str, answers: pd.DataFrame, hashes: set[str]) -> list[str]:
    """Cohorts that hold this export (same SHA-256) or the same raters' answers (a rater's whole
    answer profile, over at least 10 drawings, equal to one of theirs)."""
    from hlstudy.cohorts.folders import scan_cohorts

    found = []
    profiles = {tuple(sorted(zip(g["stimulus"], g["answer"], strict=True))) for _, g in answers.groupby("rater")
                if len(g) >= 10}
    for entry in scan_cohorts(paths):
        if entry.meta is None or entry.name == name:
            continue
        try:
            recorded = json.loads((paths.ratings / entry.name / "provenance.json").read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            recorded = {}
        source = (recorded.get("answers") or recorded.get("ratings") or {}).get("source") or {}
        same = isinstance(source, dict) and source.get("sha256") in hashes
        if not same and entry.meta.kind == FORCED_CHOICE:
            try:
                other = load_forced_choice_cohort(paths.ratings / entry.name).answers
            except CohortError:
                continue
            same = any(tuple(sorted(zip(g["stimulus"], g["answer"], strict=True))) in profiles
                       for _, g in other.groupby("rater"))
        if same:
            found.append(entry.name)
    return found


def prepare_forced_choice(paths: ProjectPaths, request: ChoiceRequest) -> tuple:
    """Every check of ``cohort add --task forced-choice``; raises before writing anything.
    Returns (meta, canonical answers, questionnaire responses or None, provenance, report, pseudonyms)."""
    from hlstudy.cohorts.formats.forced_choice import read_choice_export
    from hlstudy.cohorts.intake import (
        Metadata,
        PersonalDataError,
        check_name_for_real_data,
        check_target,
        exclusions,
        final_scan,
        personal_error,
        personal_summary,
        provenance_source,
        questionnaire_responses,
    )
    from hlstudy.cohorts.questionnaires import read_codebook

    source, name = request.source, request.name
    check_cohort_name(name)
    check_name_for_real_data(paths, name, request.simulated)
    if request.simulated and request.declare_real:
        raise CohortError("--simulated and --declare-real contradict each other")
    check_target(paths, name, request.replace)
    codebook = read_codebook(paths.codebook) if paths.codebook.is_file() else {}
    export = read_choice_export(source, replaced(request.reading, role="ratings", codebook=codebook))
    metadata = request.metadata or Metadata()
    findings = list(export.findings) + [f for label, text in metadata.texts().items() for f in scan_text(label, text)]
    if findings and not request.drop_personal:
        raise personal_error(source, findings)
    if request.drop_personal:
        metadata = metadata.redacted()
    mapping = pseudonyms(export.choices["rater"]) if export.personal_raters else None
    choices = export.choices
    if choices.empty:
        raise InputFileError(source, "no answers: the export has no forced-choice rows")
    refuse_duplicate_answers(choices)
    check_one_source_per_stimulus(choices, source)
    if mapping:
        choices = choices.assign(rater=choices["rater"].map(mapping))
    low, high, range_line = _confidence_range(export, request.raw_min, request.raw_max)
    choices = _confidence(choices, low, high)
    others = _same_answers_as(paths, name, choices, {f.sha256 for f in export.files})
    warnings = []
    if others and not request.allow_duplicate:
        raise CohortError(f"cohort {others[0]!r} already holds this export or the same raters' answers: every "
                          "analysis would count them twice (pass --allow-duplicate to add it anyway)")
    if others:
        warnings.append(f"the same data as cohort {others[0]!r}; added anyway (--allow-duplicate): do not analyse the "
                        "two cohorts together")
    answers = export.answers
    if len(answers) and mapping:
        answers = answers.assign(rater=answers["rater"].map(mapping))
    responses = questionnaire_responses(answers, codebook, set(choices["rater"]), source, request.invalid_answers)
    simulated = request.simulated or (export.simulated_mark and not request.declare_real)
    marked = "the file carries hlstudy's data = SIMULATED mark"
    why = "--simulated" if request.simulated else marked if simulated else ""
    declared = (f"declared real by the user ({request.declare_real}) although the file carries hlstudy's data = "
                "SIMULATED mark" if request.declare_real and export.simulated_mark else "")
    meta = CohortMeta(name=name, raw_min=low, raw_max=high, simulated=simulated, kind=FORCED_CHOICE,
                      left_label=CONFIDENCE_LABELS[0], right_label=CONFIDENCE_LABELS[1],
                      questionnaire=responses is not None, declared_real=declared, lab=metadata.lab,
                      site=metadata.site, date=metadata.date, notes=metadata.notes)
    canonical = choices[[c for c in CANONICAL_ANSWER_COLUMNS if c in choices.columns]].reset_index(drop=True)
    frames = {"answers": canonical, **({"questionnaire": responses} if responses is not None else {})}
    leaks = final_scan(frames, metadata.texts())
    if leaks:
        raise PersonalDataError("personal data would be written even with --drop-personal: "
                                + "; ".join(f.describe() for f in leaks) + ". Remove it from the export")
    n_raters, n_stimuli = int(canonical["rater"].nunique()), int(canonical["stimulus"].nunique())
    counts = {"raters": n_raters, "stimuli": n_stimuli, "characters": int(canonical["char_id"].nunique()),
              "answers": len(canonical), "missing": n_raters * n_stimuli - len(canonical),
              "judged_human": int((canonical["answer"] == "human").sum()),
              "stopped_sessions": export.stopped_sessions}
    rater_ids = ("pseudonyms R001, R002, ... in order of first appearance (the export's ids are personal)"
                 if mapping else export.rater_source)
    provenance = {"format_version": FORMAT_VERSION,
                  "answers": {"source": provenance_source(export, mapping), "format": export.format,
                              "description": export.description, "rater_ids": rater_ids,
                              "excluded": exclusions(export), "confidence_range": range_line, "counts": counts,
                              "warnings": warnings, "personal_data_left_out": personal_summary(list(export.findings))},
                  "simulated": {"flag": simulated, "why": why, "declared_real": declared}}
    lines = [f"format: {export.description}", f"rater ids: {rater_ids}", range_line,
             f"answers judged human: {counts['judged_human']} of {counts['answers']}",
             *[e.describe() for e in export.excluded]]
    if export.stopped_sessions:
        lines.append(f"sessions that stopped before the end: {export.stopped_sessions} (their answers so far are kept)")
    lines += [f"ignored: {i}" for i in export.ignored]
    if findings:
        lines.append("personal data left out (--drop-personal): " + "; ".join(f.describe() for f in findings))
    lines.append(f"questionnaire: {counted(len(responses), 'rater')}, items {', '.join(responses.columns[1:])}"
                 if responses is not None else "questionnaire: none")
    if simulated:
        lines.append(f"SIMULATED: {why}; every output built on this cohort says SIMULATED")
    else:
        lines.append(f"ratings/{name}/ is git-ignored (its .gitignore): rater data stay out of version control")
    names = [f.name for f in export.files] + [Path(export.source).name]
    redact = source_redactor(names, mapping)
    provenance, lines, warnings = redact(provenance), redact(lines), redact(warnings)
    report = AddReport(name=name, format=export.format, n_raters=n_raters, n_characters=counts["characters"],
                       n_ratings=len(canonical), n_missing=counts["missing"], n_clipped=0, simulated=simulated,
                       written=(), lines=tuple(lines), warnings=tuple(warnings), kind=FORCED_CHOICE)
    return meta, canonical, responses, provenance, report, mapping


def add_forced_choice_cohort(project: str | Path | ProjectPaths, source: str | Path, name: str, *,
                             raw_min: float | None = None, raw_max: float | None = None,
                             reading: ReadOptions | None = None, metadata: object | None = None,
                             replace: bool = False, drop_personal: bool = False, simulated: bool = False,
                             declare_real: str = "", allow_duplicate: bool = False, invalid_answers: str = "refuse",
                             key_out: str | Path | None = None) -> AddReport:
    """Read a forced-choice export, check everything, then write ``ratings/NAME/`` (kind forced-choice).

    Parameters
    ----------
    project : path or ProjectPaths
        The project whose ``ratings/`` gets the cohort.
    source : path
        The data of ``hlstudy experiment build --task forced-choice`` (a participant's CSV or
        JSON, a folder of them, a JATOS export) or a long table (rater, stimulus, source,
        answer, optional char_id, confidence, trial, rt_ms; see
        :mod:`hlstudy.cohorts.formats.forced_choice`).
    name : str
        The cohort's name (its folder).
    raw_min, raw_max : float, optional
        The confidence scale's ends, for a long table with a confidence column (the
        package's experiment records its range: 0 = guessing, 100 = certain).
    reading : ReadOptions, optional
        ``rater_column``, ``sheet``, ``limits``.
    metadata : Metadata, optional
        ``lab``, ``site``, ``date``, ``notes`` of ``cohort.toml``.
    replace, drop_personal, simulated, declare_real, allow_duplicate, invalid_answers, key_out
        As for :func:`hlstudy.add_cohort`.

    Returns
    -------
    AddReport
        Counts (raters, answers, missing cells), warnings, the files written.

    Examples
    --------
    >>> import tempfile
    >>> import hlstudy as hl
    >>> from hlstudy.paths import ProjectPaths
    >>> project = ProjectPaths.at(tempfile.mkdtemp())
    >>> export = project.root / "answers.csv"
    >>> _ = export.write_text("rater,stimulus,source,answer\\nP1,robot-A_Uppercase,robot,human\\n"
    ...                       "P1,human-A_Uppercase,human,robot\\nP2,robot-A_Uppercase,robot,robot\\n")
    >>> report = hl.add_forced_choice_cohort(project, export, "lab-fc")
    >>> report.n_raters, report.n_missing, hl.load_forced_choice(project=project)["answer"].tolist()
    (2, 1, [1, 0, 0])
    """
    from hlstudy.cohorts.intake import check_key_file, written_report

    paths = ProjectPaths.of(project)
    if key_out is not None:
        check_key_file(paths, key_out)
    request = ChoiceRequest(source, name, raw_min, raw_max, reading or ReadOptions(), metadata, replace,
                            drop_personal, simulated, declare_real, allow_duplicate, invalid_answers)
    meta, answers, responses, provenance, report, mapping = prepare_forced_choice(paths, request)
    written = write_cohort_files(paths, meta, {ANSWERS_FILE: canonical_answers_csv(answers, meta.simulated)},
                                 responses, provenance, replace_existing=request.replace)
    return written_report(report, written, key_out, mapping)
