"""Cohort folders: one folder per cohort under ``ratings/``, written only by hlstudy.

``ratings/<cohort>/``:

* ``cohort.toml``: name, lab, site, date, notes, whether the ratings are simulated, the
  slider range, whether the folder has a questionnaire (example in ``ratings/README.md``);
  a forced-choice cohort says ``kind = "forced-choice"`` (see
  :mod:`hlstudy.cohorts.forced_choice`) and its ``[slider]`` is the confidence slider's;
* ``ratings.csv``: the canonical long file, one row per rating present: ``rater``,
  ``char_id``, ``raw``, ``score`` (0-100), and ``trial``, ``timestamp``, ``rt_ms`` where the
  export had them; a simulated cohort's rows start with ``data = SIMULATED`` (a forced-choice
  cohort has ``answers.csv`` instead, one row per answer);
* ``questionnaire.csv`` (optional): one row per rater, one column per codebook item;
* ``provenance.json``: where the data came from (file name, size, SHA-256, detected
  format), what was excluded and why, warnings; never a personal value;
* ``.gitignore`` (real cohorts): ``*``, so rater data stay out of version control.

A cohort is built in a hidden staging folder and moved into place in one rename (swapped
with the old one when replacing), so a killed ``cohort add`` leaves the old cohort or
the new one.  Loaders read only folders whose names do not start with a dot and that
hold a valid ``cohort.toml``; other folders are reported by name, never fatal for the
rest.
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.atomic import commit_folder, folder_lock, remove_leftovers, staging_folder
from hlstudy.characters import CHAR_IDS, get_character
from hlstudy.cohorts.formats.text import stripped_text
from hlstudy.cohorts.normalise import SLIDER_LABELS, SliderRangeError, normalise_slider
from hlstudy.cohorts.personal import personal_kind_of_id
from hlstudy.display import agree, counted
from hlstudy.errors import HlstudyError, InputFileError
from hlstudy.escaping import from_spreadsheet, to_spreadsheet
from hlstudy.paths import ProjectPaths
from hlstudy.results import Result

FORMAT_VERSION = 1
META_FILE = "cohort.toml"
PENDING_META = ".cohort.toml.pending"  # a rename's new cohort.toml (see hlstudy.cohorts.manage)
RATINGS_FILE = "ratings.csv"
QUESTIONNAIRE_FILE = "questionnaire.csv"
PROVENANCE_FILE = "provenance.json"
GITIGNORE_FILE = ".gitignore"
ANSWERS_FILE = "answers.csv"  # a forced-choice cohort's canonical file (hlstudy.cohorts.forced_choice)
#: The kinds of cohort: slider ratings (the paper's task) and human-or-robot answers.
RATING, FORCED_CHOICE = "rating", "forced-choice"
KINDS = (RATING, FORCED_CHOICE)
DATA_FILES = {RATING: RATINGS_FILE, FORCED_CHOICE: ANSWERS_FILE}
CANONICAL_COLUMNS = ("rater", "char_id", "raw", "score", "trial", "timestamp", "rt_ms")
NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")
TOP_FRACTION = 0.2  # "no value in the top (bottom) 20 % of the declared range" warns


class CohortError(HlstudyError):
    """A cohort that cannot be added, read or combined as asked."""


@dataclass(frozen=True)
class CohortMeta:
    """The contents of ``cohort.toml``."""

    name: str
    raw_min: float
    raw_max: float
    simulated: bool
    lab: str = ""
    site: str = ""
    date: str = ""
    left_label: str = SLIDER_LABELS[0]
    right_label: str = SLIDER_LABELS[1]
    notes: str = ""
    questionnaire: bool = False
    declared_real: str = ""  # why a cohort that resembles simulated data was declared real
    kind: str = RATING  # RATING or FORCED_CHOICE (then the slider is the confidence slider)
    format_version: int = FORMAT_VERSION

    @property
    def data_file(self) -> str:
        """The canonical file of this kind of cohort (``ratings.csv`` or ``answers.csv``).

        >>> CohortMeta("c", 0, 100, False, kind=FORCED_CHOICE).data_file
        'answers.csv'
        """
        return DATA_FILES[self.kind]

    def to_toml(self) -> str:
        """The metadata as ``cohort.toml`` text."""

        def q(text: str) -> str:
            escaped = str(text).replace("\\", "\\\\").replace('"', '\\"')
            return '"' + escaped.replace("\n", "\\n").replace("\t", "\\t").replace("\r", "\\r") + '"'

        lines = [
            f"format_version = {self.format_version}", f"name = {q(self.name)}", f"lab = {q(self.lab)}",
            f"site = {q(self.site)}", f"date = {q(self.date)}", f"simulated = {str(self.simulated).lower()}",
        ]
        if self.kind != RATING:  # a rating cohort's file stays as earlier versions wrote it
            lines.insert(2, f"kind = {q(self.kind)}")
        if self.declared_real:
            lines.append(f"declared_real = {q(self.declared_real)}")
        lines += [
            f"questionnaire = {str(self.questionnaire).lower()}", f"notes = {q(self.notes)}", "", "[slider]",
            f"raw_min = {float(self.raw_min)!r}", f"raw_max = {float(self.raw_max)!r}",
            f"left_label = {q(self.left_label)}", f"right_label = {q(self.right_label)}", "",
        ]
        return "\n".join(lines)


def read_cohort_meta(path: str | Path) -> CohortMeta:
    """Parse and check a ``cohort.toml``.

    >>> read_cohort_meta(ProjectPaths.discover().ratings / "simulated-paper" / "cohort.toml").simulated
    True
    """
    path = Path(path)
    pending = path.with_name(PENDING_META)
    if path.name == META_FILE and pending.is_file():
        # A rename killed after its folder moved: the pending metadata names this folder and is the real one.
        try:
            if tomllib.loads(pending.read_text(encoding="utf-8")).get("name") == path.parent.name:
                path = pending
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
            pass
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InputFileError(path, f"cannot read cohort metadata: {exc}") from None
    slider = doc.get("slider", {})
    if doc.get("format_version") != FORMAT_VERSION:
        raise InputFileError(path, "written by an older hlstudy (no format_version = 1): add the cohort again "
                                   "with `hlstudy cohort add --replace` from its original export")
    for key, table in (("name", doc), ("simulated", doc), ("raw_min", slider), ("raw_max", slider)):
        if key not in table:
            raise InputFileError(path, f"missing key {key!r}" + (" in [slider]" if table is slider else ""))
    for key in ("simulated", "questionnaire"):
        if not isinstance(doc.get(key, False), bool):
            raise InputFileError(path, f"{key} must be true or false")
    kind = doc.get("kind", RATING)
    if kind not in KINDS:
        raise InputFileError(path, f"kind = {kind!r} is not one of {', '.join(repr(k) for k in KINDS)}")
    try:
        raw_min, raw_max = float(slider["raw_min"]), float(slider["raw_max"])
    except (TypeError, ValueError):
        raise InputFileError(path, "slider raw_min and raw_max must be numbers") from None
    meta = CohortMeta(
        name=str(doc["name"]), raw_min=raw_min, raw_max=raw_max, simulated=doc["simulated"],
        lab=str(doc.get("lab", "")), site=str(doc.get("site", "")), date=str(doc.get("date", "")),
        left_label=str(slider.get("left_label", SLIDER_LABELS[0])),
        right_label=str(slider.get("right_label", SLIDER_LABELS[1])), notes=str(doc.get("notes", "")),
        questionnaire=bool(doc.get("questionnaire", False)), declared_real=str(doc.get("declared_real", "")),
        kind=kind,
    )
    if not (math.isfinite(meta.raw_min) and math.isfinite(meta.raw_max) and meta.raw_max > meta.raw_min):
        raise InputFileError(path, f"slider raw_max ({meta.raw_max}) must exceed raw_min ({meta.raw_min})")
    if meta.name != path.parent.name:
        raise InputFileError(path, f"name = {meta.name!r} but the folder is {path.parent.name!r} (a copied "
                                   "folder?): make them agree")
    return meta


# ---------------------------------------------------------------- reading a cohort
@dataclass(frozen=True)
class Cohort:
    """One cohort read and validated.

    ``ratings``: one row per rating present: cohort, rater, char_id (ordered
    categorical), letter, case, raw, score (0-100), and trial / timestamp / rt_ms when
    the export had them.  ``responses``: the questionnaire (None without one).
    ``n_missing``: (rater, character) cells without a rating.
    """

    meta: CohortMeta
    folder: Path
    ratings: pd.DataFrame
    n_missing: int
    responses: object | None = None  # hlstudy.cohorts.questionnaires.Responses
    provenance: dict = field(default_factory=dict)

    @property
    def n_raters(self) -> int:
        """Number of raters with at least one rating."""
        return int(self.ratings["rater"].nunique())


def _registry_columns(char_ids: pd.Series) -> tuple[pd.Series, pd.Series]:
    registry = {c: get_character(c) for c in CHAR_IDS}
    return (char_ids.map({c: ch.letter for c, ch in registry.items()}),
            char_ids.map({c: ch.case for c, ch in registry.items()}))


def read_canonical_ratings(path: Path, meta: CohortMeta) -> pd.DataFrame:
    """A cohort's ``ratings.csv`` with every value checked (scores recomputed from raw)."""
    try:
        frame = pd.read_csv(path, dtype=str, keep_default_na=False)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise InputFileError(path, f"cannot read: {exc}") from None
    if "rater" in frame.columns:
        frame["rater"] = from_spreadsheet(frame["rater"])  # written spreadsheet-safe: '=... read back as =...
    columns = [c for c in frame.columns if c != "data"]
    missing = [c for c in ("rater", "char_id", "raw", "score") if c not in columns]
    unknown = [c for c in columns if c not in CANONICAL_COLUMNS]
    if missing or unknown:
        raise InputFileError(path, f"not a canonical cohort file (missing {missing}, unknown {unknown}); cohort "
                                   "folders are written by `hlstudy cohort add`")
    if "data" in frame.columns:
        if not meta.simulated or not (frame["data"] == "SIMULATED").all():
            raise InputFileError(path, "rows marked data = SIMULATED in a cohort whose cohort.toml says "
                                       "simulated = false (or the mark is incomplete)", column="data")
    elif meta.simulated:
        raise InputFileError(path, "a simulated cohort's ratings must carry data = SIMULATED", column="data")
    if frame.empty:
        raise InputFileError(path, "no ratings")
    bad_ids = ~frame["char_id"].isin(CHAR_IDS)
    if bad_ids.any():
        i = int(np.flatnonzero(bad_ids.to_numpy())[0])
        raise InputFileError(path, f"unknown character id {frame['char_id'].iloc[i]!r}", row=i + 1, column="char_id")
    raters = stripped_text(frame["rater"])
    if (raters == "").any():
        i = int(np.flatnonzero((raters == "").to_numpy())[0])
        raise InputFileError(path, "empty rater id", row=i + 1, column="rater")
    from hlstudy.cohorts.formats.text import numbers_or_error

    raw = numbers_or_error(path, frame["raw"], "raw", False)
    stored = numbers_or_error(path, frame["score"], "score", False)
    for name, values in (("raw", raw), ("score", stored)):
        if np.isnan(values).any():
            i = int(np.flatnonzero(np.isnan(values))[0])
            raise InputFileError(path, f"empty {name}", row=i + 1, column=name)
    try:
        scores = normalise_slider(raw, meta.raw_min, meta.raw_max).scores
    except SliderRangeError as exc:
        i = int(exc.positions[0])
        raise InputFileError(path, f"raw {raw[i]!r} outside the slider range of cohort.toml "
                                   f"[{meta.raw_min:g}, {meta.raw_max:g}]", row=i + 1, column="raw") from None
    off = np.abs(scores - stored) > 1e-9 * 100
    if off.any():
        i = int(np.flatnonzero(off)[0])
        raise InputFileError(path, f"score {stored[i]!r} does not follow from raw {raw[i]!r} and the slider range "
                                   f"of cohort.toml [{meta.raw_min:g}, {meta.raw_max:g}]; was cohort.toml edited? "
                                   "Add the cohort again with `hlstudy cohort add --replace`", row=i + 1,
                             column="score")
    duplicated = frame.duplicated(["rater", "char_id"])
    if duplicated.any():
        i = int(np.flatnonzero(duplicated.to_numpy())[0])
        raise InputFileError(path, "duplicate (rater, char_id)", row=i + 1, column="char_id")
    letters, cases = _registry_columns(frame["char_id"])
    ratings = pd.DataFrame({"cohort": meta.name, "rater": raters,
                            "char_id": pd.Categorical(frame["char_id"], categories=list(CHAR_IDS), ordered=True),
                            "letter": letters, "case": cases, "raw": raw, "score": scores})
    for extra in ("trial", "rt_ms"):
        if extra in frame.columns:
            ratings[extra] = numbers_or_error(path, frame[extra], extra, False)
    if "timestamp" in frame.columns:
        ratings["timestamp"] = frame["timestamp"].replace("", np.nan)
    return ratings


def load_cohort(folder: str | Path, codebook: dict | None = None) -> Cohort:
    """Read and validate ``folder`` (see the module docstring) into a :class:`Cohort`.

    >>> load_cohort(ProjectPaths.discover().ratings / "simulated-paper").n_raters
    21
    """
    folder = Path(folder)
    meta = open_cohort_folder(folder, RATING)
    ratings = read_canonical_ratings(folder / RATINGS_FILE, meta)
    responses = cohort_questionnaire(folder, meta, set(ratings["rater"].unique()), codebook)
    provenance = cohort_provenance(folder)
    n_missing = int(ratings["rater"].nunique() * len(CHAR_IDS) - len(ratings))
    return Cohort(meta, folder, ratings.reset_index(drop=True), n_missing, responses, provenance)


def open_cohort_folder(folder: Path, kind: str) -> CohortMeta:
    """The metadata of a cohort folder of ``kind`` whose data file is there, or why not.

    >>> open_cohort_folder(ProjectPaths.discover().ratings / "simulated-paper", FORCED_CHOICE)
    Traceback (most recent call last):
    ...
    hlstudy.cohorts.folders.CohortError: .../simulated-paper is a rating cohort, not a forced-choice one: ...
    """
    if folder.is_symlink():
        raise CohortError(f"{folder} is a symbolic link; a cohort folder must be a real folder")
    if not (folder / META_FILE).is_file():
        raise CohortError(f"{folder} is not a cohort folder: no {META_FILE}")
    meta = read_cohort_meta(folder / META_FILE)
    if meta.kind != kind:
        reader = "hlstudy.load_ratings" if meta.kind == RATING else "hlstudy.load_forced_choice"
        raise CohortError(f"{folder} is a {meta.kind} cohort, not a {kind} one: read it with {reader}")
    if not (folder / meta.data_file).is_file():
        raise CohortError(f"{folder} has no {meta.data_file}")
    return meta


def cohort_questionnaire(folder: Path, meta: CohortMeta, raters: set[str], codebook: dict | None = None):
    """A cohort folder's questionnaire (:class:`hlstudy.cohorts.questionnaires.Responses`), or None;
    every rater in it must be one of ``raters`` (those with data)."""
    from hlstudy.cohorts.questionnaires import read_codebook, read_responses

    if not meta.questionnaire:
        return None
    path = folder / QUESTIONNAIRE_FILE
    if not path.is_file():
        raise CohortError(f"{folder}: cohort.toml says questionnaire = true but there is no {QUESTIONNAIRE_FILE}")
    if codebook is None:
        codebook = read_codebook(folder.parent.parent / "questionnaires" / "codebook.toml")
    responses = read_responses(path, codebook, cohort=meta.name)
    unknown = sorted(set(responses.other["rater"].unique()) - raters)
    if unknown:
        raise InputFileError(path, f"questionnaire raters without {'ratings' if meta.kind == RATING else 'answers'}: "
                                   f"{unknown[:10]}", column="rater")
    return responses


def cohort_provenance(folder: Path) -> dict:
    """A cohort folder's ``provenance.json`` (empty without one)."""
    if not (folder / PROVENANCE_FILE).is_file():
        return {}
    try:
        return json.loads((folder / PROVENANCE_FILE).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise InputFileError(folder / PROVENANCE_FILE, f"cannot read: {exc}") from None


@dataclass(frozen=True)
class CohortEntry:
    """A folder under ``ratings/``: its metadata if readable, else why not."""

    name: str
    meta: CohortMeta | None
    problem: str = ""

    def of_kind(self, kind: str | None) -> bool:
        """True if the entry is a readable cohort of ``kind`` (any kind when None)."""
        return self.meta is not None and (kind is None or self.meta.kind == kind)


def scan_cohorts(paths: ProjectPaths) -> list[CohortEntry]:
    """Every visible folder under ``ratings/`` with its metadata or its problem (sorted).

    Hidden folders (staging, trash) and plain files are not cohorts and are not listed.
    """
    if not paths.ratings.is_dir():
        return []
    entries = []
    for folder in sorted(paths.ratings.iterdir()):
        if folder.name.startswith(".") or not (folder.is_dir() or folder.is_symlink()):
            continue
        if folder.is_symlink():
            entries.append(CohortEntry(folder.name, None, "a symbolic link, not a cohort folder"))
        elif not (folder / META_FILE).is_file():
            entries.append(CohortEntry(folder.name, None, f"not a cohort folder (no {META_FILE})"))
        else:
            try:
                meta = read_cohort_meta(folder / META_FILE)
            except HlstudyError as exc:
                entries.append(CohortEntry(folder.name, None, str(exc)))
                continue
            if (folder / meta.data_file).is_file():
                entries.append(CohortEntry(folder.name, meta))
            else:
                entries.append(CohortEntry(folder.name, None, f"no {meta.data_file}"))
    return entries


def cohort_names(paths: ProjectPaths, kind: str | None = None) -> list[str]:
    """Names of the readable cohort folders under ``ratings/`` (sorted), of one ``kind`` or all."""
    return [e.name for e in scan_cohorts(paths) if e.of_kind(kind)]


@dataclass(frozen=True)
class CohortSelection:
    """Which cohorts an analysis uses, which it leaves out and why, and unreadable folders."""

    names: tuple[str, ...]
    left_out: tuple[str, ...] = ()
    note: str = ""
    problems: tuple[str, ...] = ()
    allow_mixed: bool = False


def select_cohorts(paths: ProjectPaths, names: list[str] | None = None, allow_mixed: bool = False,
                   kind: str = RATING) -> CohortSelection:
    """The cohorts of one ``kind`` an analysis uses, the same rule for every command and report step.

    * ``names`` given: those (all must be readable; simulated with real only with
      ``allow_mixed``);
    * otherwise every real cohort when at least one exists (simulated ones are left out,
      and the note says so), the simulated ones when they are alone, all with
      ``allow_mixed``.

    >>> select_cohorts(ProjectPaths.discover()).names
    ('simulated-paper',)
    """
    entries = scan_cohorts(paths)
    problems = tuple(f"ratings/{e.name}: {e.problem}" for e in entries if e.meta is None)
    readable = {e.name: e.meta for e in entries if e.of_kind(kind)}
    other = {e.name: e.meta.kind for e in entries if e.meta is not None and e.meta.kind != kind}
    what = "cohorts" if kind == RATING else f"{kind} cohorts"
    if names:
        names = list(dict.fromkeys(names))
        unreadable = {e.name: e.problem for e in entries if e.meta is None and e.name in names}
        if unreadable:
            raise CohortError("; ".join(f"cohort {n!r} cannot be read: {why}" for n, why in unreadable.items()))
        wrong = [f"{n!r} is a {other[n]} cohort" for n in names if n in other]
        if wrong:
            raise CohortError(f"{'; '.join(wrong)}, not one of the {what} this analysis reads; available: "
                              f"{sorted(readable)}")
        unknown = [n for n in names if n not in readable]
        if unknown:
            raise CohortError(f"no cohort {unknown} under {paths.ratings}; available: {sorted(readable)}")
        kinds = {readable[n].simulated for n in names}
        if len(kinds) > 1 and not allow_mixed:
            sim = [n for n in names if readable[n].simulated]
            raise CohortError(f"refusing to mix simulated cohorts {sim} with real ones; pick cohorts with "
                              "--cohort, or pass --allow-mixed to combine them knowingly")
        return CohortSelection(tuple(names), (), "", problems, allow_mixed)
    if not readable:
        hint = f" ({counted(len(problems), 'folder')} could not be read: {'; '.join(problems)})" if problems else ""
        raise CohortError(f"no {what} under {paths.ratings}{hint}; run `hlstudy simulate"
                          + ("" if kind == RATING else f" --task {kind}") + "` or `hlstudy cohort add"
                          + ("" if kind == RATING else f" --task {kind}") + "`")
    real = [n for n, m in readable.items() if not m.simulated]
    simulated = [n for n, m in readable.items() if m.simulated]
    if allow_mixed or not real:
        chosen = sorted(readable) if allow_mixed else simulated
        note = "real and simulated cohorts combined (--allow-mixed)" if allow_mixed and real and simulated else ""
        return CohortSelection(tuple(chosen), (), note, problems, allow_mixed)
    note = (f"simulated {agree(len(simulated), 'cohort')} {', '.join(simulated)} left out: real {what} exist "
            f"(pick cohorts with "
            "--cohort, or combine them with --allow-mixed)") if simulated else ""
    return CohortSelection(tuple(real), tuple(simulated), note, problems, allow_mixed)


def names_of_kind(paths: ProjectPaths, names: list[str] | None, kind: str) -> list[str] | None:
    """The ``names`` (from ``--cohort``) that are cohorts of ``kind``, or that are no readable cohort
    of another kind (so that a wrong name is still reported); None when none was named.

    >>> names_of_kind(ProjectPaths.discover(), ["simulated-paper", "simulated-forced-choice"], FORCED_CHOICE)
    ['simulated-forced-choice']
    """
    if not names:
        return None
    other = {e.name for e in scan_cohorts(paths) if e.meta is not None and e.meta.kind != kind}
    return [n for n in names if n not in other]


def select_forced_choice(paths: ProjectPaths, names: list[str] | None, allow_mixed: bool,
                         ratings: CohortSelection | None) -> tuple[CohortSelection | None, str]:
    """The forced-choice cohorts a report analyses beside the rating cohorts ``ratings``, or None
    and why not.  The rule of :func:`select_cohorts` per kind, and one more: the shipped
    SIMULATED forced-choice cohort is left out when the rating cohorts are real (a lab's report
    shows no simulated section it did not ask for; name it with ``--cohort`` or pass
    ``--allow-mixed``).

    >>> selection, why = select_forced_choice(ProjectPaths.discover(), None, False, None)
    >>> selection.names, why
    (('simulated-forced-choice',), '')
    """
    chosen = names_of_kind(paths, names, FORCED_CHOICE)
    if names and not chosen:
        return None, "no forced-choice cohort among the cohorts named with --cohort"
    try:
        selection = select_cohorts(paths, chosen, allow_mixed, kind=FORCED_CHOICE)
    except CohortError as exc:
        return None, str(exc)
    readable = {e.name: e.meta for e in scan_cohorts(paths) if e.meta is not None}
    simulated = all(readable[n].simulated for n in selection.names)
    real_ratings = ratings is not None and any(not readable[n].simulated for n in ratings.names if n in readable)
    if not chosen and not allow_mixed and simulated and real_ratings:
        return None, (f"the simulated forced-choice {agree(len(selection.names), 'cohort')} "
                      f"{', '.join(selection.names)} left out: the rating cohorts are real (name it with --cohort, "
                      "or pass --allow-mixed)")
    return selection, ""


def load_cohorts(paths: ProjectPaths, names: list[str] | None = None, allow_mixed: bool = False,
                 selection: CohortSelection | None = None) -> list[Cohort]:
    """The selected cohorts (:func:`select_cohorts`), read and validated.

    >>> [c.meta.name for c in load_cohorts(ProjectPaths.discover())]
    ['simulated-paper']
    """
    from hlstudy.cohorts.questionnaires import read_codebook

    selection = selection or select_cohorts(paths, names, allow_mixed)
    codebook = read_codebook(paths.codebook) if paths.codebook.is_file() else {}
    return [load_cohort(paths.ratings / n, codebook) for n in selection.names]


def combine_ratings(cohorts: list[Cohort]) -> pd.DataFrame:
    """One ratings frame over cohorts, with ``rater_key`` = ``cohort/rater`` (unique raters)
    and ``simulated`` per row."""
    frames = []
    for cohort in cohorts:
        frame = cohort.ratings.copy()
        frame["rater_key"] = cohort.meta.name + "/" + frame["rater"].astype(str)
        frame["simulated"] = cohort.meta.simulated
        frames.append(frame)
    combined = pd.concat(frames, ignore_index=True)
    combined["char_id"] = pd.Categorical(combined["char_id"].astype(str), categories=list(CHAR_IDS), ordered=True)
    return combined


# ---------------------------------------------------------------- writing a cohort
def check_cohort_name(name: str) -> str:
    """A cohort name: 1-64 characters, letters, digits, ``.``, ``_``, ``-``, not starting with a dot.

    >>> check_cohort_name("paris-2027")
    'paris-2027'
    """
    if not isinstance(name, str) or not NAME_PATTERN.match(name) or name.endswith("."):
        shown = name if len(str(name)) <= 40 else str(name)[:37] + "..."
        raise CohortError(f"cohort name {shown!r} is not allowed: use 1-64 letters, digits, '.', '_' or '-', "
                          "starting with a letter or digit (it becomes a folder name)")
    return name


def canonical_ratings_csv(ratings: pd.DataFrame, simulated: bool) -> str:
    """The text of a canonical ``ratings.csv`` (raw and score with full precision)."""
    frame = pd.DataFrame({"rater": ratings["rater"].astype(str), "char_id": ratings["char_id"].astype(str),
                          "raw": ratings["raw"].astype(float), "score": ratings["score"].astype(float)})
    for extra in ("trial", "timestamp", "rt_ms"):
        if extra in ratings.columns and ratings[extra].notna().any():
            frame[extra] = ratings[extra].to_numpy()
    if "trial" in frame and (frame["trial"].dropna() == frame["trial"].dropna().round()).all():
        frame["trial"] = frame["trial"].astype("Int64")
    if simulated:
        frame.insert(0, "data", "SIMULATED")
    return to_spreadsheet(frame).to_csv(index=False, lineterminator="\n")


def canonical_questionnaire_csv(responses: pd.DataFrame) -> str:
    """The text of a canonical ``questionnaire.csv`` (numbers without trailing ``.0``)."""
    frame = responses.copy()
    for column in frame.columns[1:]:
        if frame[column].dtype.kind == "f":
            values = frame[column]
            if (values.dropna() == values.dropna().round()).all():
                frame[column] = values.astype("Int64")
    return to_spreadsheet(frame).to_csv(index=False, lineterminator="\n")


def write_cohort(paths: ProjectPaths, meta: CohortMeta, ratings: pd.DataFrame, responses: pd.DataFrame | None,
                 provenance: dict, replace_existing: bool = False) -> list[Path]:
    """Write a whole cohort folder atomically (staged, then one rename or swap).

    ``ratings`` needs rater, char_id, raw, score (and optional trial, timestamp, rt_ms);
    ``responses`` is the canonical questionnaire frame (or None).
    """
    return write_cohort_files(paths, meta, {RATINGS_FILE: canonical_ratings_csv(ratings, meta.simulated)}, responses,
                              provenance, replace_existing)


def write_cohort_files(paths: ProjectPaths, meta: CohortMeta, data: dict[str, str], responses: pd.DataFrame | None,
                       provenance: dict, replace_existing: bool = False) -> list[Path]:
    """Write a cohort folder of any kind atomically: ``cohort.toml``, the ``data`` files (name ->
    text), the questionnaire, ``provenance.json`` and, for real data, the ``.gitignore``."""
    check_cohort_name(meta.name)
    target = paths.ratings / meta.name
    with folder_lock(paths.ratings):
        remove_leftovers(paths.ratings)
        if target.is_symlink():
            raise CohortError(f"{target} is a symbolic link; hlstudy does not replace links (remove it yourself)")
        if target.exists():
            if not replace_existing:
                raise CohortError(f"cohort {meta.name!r} already exists at {target}; pass --replace to overwrite it")
            if not target.is_dir() or not (target / META_FILE).is_file():
                raise CohortError(f"{target} exists and is not a cohort folder; move it away first")
        staged = staging_folder(paths.ratings, meta.name)
        try:
            (staged / META_FILE).write_text(meta.to_toml(), encoding="utf-8")
            for file, text in data.items():
                (staged / file).write_text(text, encoding="utf-8")
            if responses is not None:
                (staged / QUESTIONNAIRE_FILE).write_text(canonical_questionnaire_csv(responses), encoding="utf-8")
            (staged / PROVENANCE_FILE).write_text(json.dumps(provenance, indent=2, sort_keys=True) + "\n",
                                                  encoding="utf-8")
            if not meta.simulated:
                (staged / GITIGNORE_FILE).write_text("# Rater data: kept out of version control by hlstudy.\n*\n",
                                                     encoding="utf-8")
            written = sorted(p.name for p in staged.iterdir())
            commit_folder(staged, target)
        finally:
            if staged.exists():
                import shutil

                shutil.rmtree(staged, ignore_errors=True)
    return [target / name for name in written]


def normalise_ratings(ratings: pd.DataFrame, meta: CohortMeta, clip: bool = False) -> tuple[pd.DataFrame, int]:
    """Present ratings with their 0-100 ``score`` (and letter, case); the number clipped.

    Values outside the slider range are an error naming file, row and column unless
    ``clip``.  Empty cells (NaN raw) are left out: they are missing ratings.
    """
    present = ratings[np.isfinite(ratings["raw"].to_numpy(dtype=float))].reset_index(drop=True)
    try:
        result = normalise_slider(present["raw"].to_numpy(dtype=float), meta.raw_min, meta.raw_max, clip=clip)
    except SliderRangeError as exc:
        bad = present.iloc[int(exc.positions[0])]
        raise InputFileError(
            bad["file"], f"{counted(exc.positions.size, 'value')} outside the slider range "
            f"[{meta.raw_min:g}, {meta.raw_max:g}], first {float(bad['raw']):g}; check --raw-min/--raw-max, or pass "
            "--clip to clip them (the count is reported)", row=int(bad["row"]), column=str(bad["column"]),
            line=int(bad["line"])) from None
    out = present.copy()
    out["raw"] = np.clip(present["raw"].to_numpy(dtype=float), meta.raw_min, meta.raw_max)
    out["score"] = result.scores
    letters, cases = _registry_columns(out["char_id"].astype(str))
    out["letter"], out["case"] = letters, cases
    return out, result.n_clipped


def refuse_duplicates(ratings: pd.DataFrame) -> None:
    """A rater who rated a character twice is an error naming both rows."""
    duplicated = ratings.duplicated(["rater", "char_id"], keep=False)
    if not duplicated.any():
        return
    first = ratings[duplicated].iloc[0]
    same = ratings[duplicated & (ratings["rater"] == first["rater"]) & (ratings["char_id"] == first["char_id"])]
    rows = ", ".join(f"{r.file} row {r.row}" if r.file != first["file"] else f"row {r.row}"
                     for r in same.itertuples())
    # A personal id (an e-mail, a name) is never printed: the rows say which rater it is.
    who = "a rater" if personal_kind_of_id(first["rater"]) else f"rater {first['rater']!r}"
    raise InputFileError(first["file"], f"duplicate rating: {who} rated {first['char_id']} more "
                                        f"than once ({rows}); {int(duplicated.sum())} duplicated cells in all",
                         row=int(first["row"]), column=str(first["column"]), line=int(first["line"]))


def rating_warnings(scores: pd.DataFrame, meta: CohortMeta) -> list[str]:
    """What a careful analyst wants to hear about a new cohort: a declared slider range the
    data never come near, raters with one constant value, raters missing over half.

    >>> meta = CohortMeta("c", 0, 1000, False)
    >>> frame = pd.DataFrame({"rater": ["a", "a"], "char_id": ["A_Uppercase", "B_Uppercase"], "raw": [100., 800.]})
    >>> for warning in rating_warnings(frame, meta):
    ...     print(warning.split(":")[0])
    no value in the top 20 % of the declared slider range [0, 1000] (highest 800)
    raters with more than half of the 52 characters missing
    """
    warnings = []
    width = meta.raw_max - meta.raw_min
    raw = scores["raw"].to_numpy(dtype=float)
    if raw.size:
        if not (raw > meta.raw_max - TOP_FRACTION * width).any():
            warnings.append(f"no value in the top 20 % of the declared slider range [{meta.raw_min:g}, "
                            f"{meta.raw_max:g}] (highest {raw.max():g}): is --raw-max right?")
        if not (raw < meta.raw_min + TOP_FRACTION * width).any():
            warnings.append(f"no value in the bottom 20 % of the declared slider range [{meta.raw_min:g}, "
                            f"{meta.raw_max:g}] (lowest {raw.min():g}): is --raw-min right?")
    by_rater = scores.groupby("rater", sort=False)["raw"]
    sizes, distinct = by_rater.size(), by_rater.nunique()
    constant = sizes.index[(sizes > 1) & (distinct == 1)].tolist()
    if constant:
        warnings.append(f"raters who gave one constant value: {_listed(constant)}")
    sparse = sizes.index[sizes < len(CHAR_IDS) / 2].tolist()
    if sparse:
        warnings.append(f"raters with more than half of the 52 characters missing: {_listed(sparse)}")
    return warnings


def _listed(names: list[str], limit: int = 10) -> str:
    shown = ", ".join(str(n) for n in names[:limit])
    return shown + (f", ... ({len(names)} in all)" if len(names) > limit else "")


@dataclass(frozen=True, repr=False)
class AddReport(Result):
    """What ``cohort add`` found and did (printed line by line)."""

    name: str
    format: str
    n_raters: int
    n_characters: int
    n_ratings: int
    n_missing: int
    n_clipped: int
    simulated: bool
    written: tuple[Path, ...]
    lines: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    colliding_raters: dict[str, list[str]] = field(default_factory=dict)
    kind: str = RATING

    def to_dict(self) -> dict:
        """The report as a JSON-ready dict (counts, flags, lines, warnings, files written)."""
        return {"name": self.name, "format": self.format, "n_raters": self.n_raters,
                "n_characters": self.n_characters, "n_ratings": self.n_ratings, "n_missing": self.n_missing,
                "n_clipped": self.n_clipped, "simulated": self.simulated, "written": [str(p) for p in self.written],
                "lines": list(self.lines), "warnings": list(self.warnings),
                "colliding_raters": {k: list(v) for k, v in self.colliding_raters.items()}, "kind": self.kind}

    def summary(self) -> str:
        """Human-readable summary, one fact a line."""
        kind = "SIMULATED" if self.simulated else "real"
        if self.kind == FORCED_CHOICE:
            out = [f"forced-choice cohort {self.name!r} ({kind}; {self.format}): {counted(self.n_raters, 'rater')}, "
                   f"{counted(self.n_characters, 'character')}, {counted(self.n_ratings, 'answer')}",
                   f"missing (rater, stimulus) cells: {self.n_missing}", *self.lines]
        else:
            out = [f"cohort {self.name!r} ({kind}; {self.format}): {counted(self.n_raters, 'rater')}, "
                   f"{counted(self.n_characters, 'character')}, {counted(self.n_ratings, 'rating')}",
                   f"missing (rater, character) cells: {self.n_missing}",
                   f"values clipped to the slider range: {self.n_clipped}", *self.lines]
        for other, ids in self.colliding_raters.items():
            out.append(f"rater ids also used in cohort {other!r}: {_listed(ids)} (kept apart as cohort/rater)")
        out += [f"wrote {p}" for p in self.written]
        return "\n".join(out)
