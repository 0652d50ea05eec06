"""From an export to a cohort ready to write: every check ``cohort add`` makes, in order.

1. the name, the slider range and the target folder;
2. the export (and the questionnaire) read by :func:`hlstudy.cohorts.formats.read_export`;
3. personal data (by column name, by content, in rater ids and in ``--notes``): refused,
   or with ``--drop-personal`` left out, personal rater ids replaced by pseudonyms;
4. ratings: at least one, no rater rating a character twice, inside the slider range
   (or clipped and counted); warnings about the range and about raters;
5. questionnaire answers on the codebook's scales, from raters who have ratings;
6. whether the ratings are simulated (hlstudy's mark, or equal to the simulator's output);
7. a final scan of everything that will be written, so no personal value ever is.

Nothing is written here; :func:`hlstudy.cohorts.folders.write_cohort` does that.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from dataclasses import replace as replaced
from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.characters import CHAR_IDS
from hlstudy.cohorts.duplicates import compare_with_cohorts, refuse_duplicate_data, source_hash
from hlstudy.cohorts.folders import (
    CANONICAL_COLUMNS,
    FORMAT_VERSION,
    AddReport,
    CohortError,
    CohortMeta,
    check_cohort_name,
    normalise_ratings,
    rating_warnings,
    refuse_duplicates,
    write_cohort,
)
from hlstudy.cohorts.formats import Export, ReadOptions, read_export, read_map
from hlstudy.cohorts.personal import (
    Finding,
    pseudonyms,
    redact_name,
    redact_text,
    scan_file_name,
    scan_text,
    scan_values,
    source_redactor,
)
from hlstudy.display import agree, counted
from hlstudy.errors import HlstudyError, InputFileError, plain
from hlstudy.paths import ProjectPaths


class PersonalDataError(HlstudyError):
    """Personal data in an export, refused (the message lists where, never what)."""


@dataclass(frozen=True)
class PreparedCohort:
    """A validated cohort, not yet written."""

    meta: CohortMeta
    ratings: pd.DataFrame
    responses: pd.DataFrame | None
    provenance: dict
    report: AddReport
    pseudonyms: dict[str, str] | None = None  # the export's rater id -> its pseudonym (--drop-personal)


def _check_range(raw_min: float, raw_max: float) -> None:
    for label, value in (("--raw-min", raw_min), ("--raw-max", raw_max)):
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise CohortError(f"{label} must be a finite number, got {value!r}")
    if raw_max <= raw_min:
        raise CohortError(f"--raw-max ({raw_max:g}) must be greater than --raw-min ({raw_min:g})")


def check_target(paths: ProjectPaths, name: str, replace: bool) -> None:
    """The target folder may be written: no link, no other folder, an existing cohort only with ``replace``."""
    target = paths.ratings / name
    if target.is_symlink():
        raise CohortError(f"{target} is a symbolic link; hlstudy does not replace links (remove it yourself)")
    if target.exists() and not replace:
        raise CohortError(f"cohort {name!r} already exists at {target}; pass --replace to overwrite it")
    if target.exists() and (not target.is_dir() or not (target / "cohort.toml").is_file()):
        raise CohortError(f"{target} exists and is not a cohort folder; move it away first")


def check_name_for_real_data(paths: ProjectPaths, name: str, simulated: bool) -> None:
    """The shipped simulated cohort's name is reserved, and real ratings never go where git
    tracks files (they would be committed with the next ``git commit -a``)."""
    from hlstudy.cohorts.simulate import SIMULATED_COHORT, SIMULATED_FORCED_CHOICE

    for reserved in (SIMULATED_COHORT, SIMULATED_FORCED_CHOICE):
        if name.casefold() == reserved.casefold():  # on a case-insensitive disk they are one folder
            raise CohortError(f"the name {name!r} is reserved for a shipped SIMULATED cohort (`hlstudy simulate` "
                              "writes it); give your cohort a name of its own")
    if simulated:
        return
    tracked = git_tracked(paths.root, paths.ratings / name)
    if tracked:
        raise CohortError(f"git tracks {counted(len(tracked), 'file')} under {paths.ratings / name} (e.g. "
                          f"{tracked[0]}): real "
                          "ratings there would be committed; choose another name, or `git rm -r --cached` that "
                          "folder first")


def git_tracked(root: Path, folder: Path) -> list[str]:
    """The files git tracks under ``folder`` when ``root`` is a git work tree (else, or without
    git, none).

    >>> import tempfile
    >>> git_tracked(Path(tempfile.mkdtemp()), Path("ratings/x"))
    []
    """
    import shutil
    import subprocess

    if shutil.which("git") is None:
        return []
    try:
        done = subprocess.run(["git", "-C", str(root), "ls-files", "--", str(folder)], capture_output=True,
                              text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return []
    return done.stdout.split() if done.returncode == 0 else []


def personal_error(source: str | Path, findings: list[Finding]) -> PersonalDataError:
    """The refusal of an export with personal data: where they are, never what."""
    by_name = [f for f in findings if f.by == "name"]
    by_content = [f for f in findings if f.by == "content"]
    parts = []
    if by_name:
        parts.append("columns named like personal data: " + ", ".join(f"{f.column!r} ({f.kind})" for f in by_name))
    if by_content:
        parts.append("values that look like personal data: " + ", ".join(
            f"{f.count} in {f.column!r} ({f.kind}" + (f", first at row {f.row}" if f.row else "") + ")"
            for f in by_content))
    files = sorted({redact_name(f.file) for f in findings})
    shown = "the export" if scan_file_name(Path(source).name) else str(source)  # never print a personal value
    return PersonalDataError(
        f"{shown}: personal data found, nothing was written ({'; '.join(parts)}; in {', '.join(files)}). "
        "The study promised confidentiality: remove them from the export, or pass --drop-personal to leave them "
        "out (personal rater ids then become pseudonyms R001, R002, ...)")


def _pseudonymise(export: Export, questionnaire: Export | None) -> dict[str, str] | None:
    if not export.personal_raters and not (questionnaire and questionnaire.personal_raters):
        return None
    return pseudonyms(export.ratings["rater"])


def final_scan(frames: dict[str, pd.DataFrame], texts: dict[str, str]) -> list[Finding]:
    """Personal values left in what is about to be written (frames and free texts)."""
    found = []
    for label, frame in frames.items():
        for column in frame.columns:
            if frame[column].dtype == object:
                found += scan_values(label, str(column), frame[column].dropna().astype(str))
    for label, text in texts.items():
        found += scan_text(label, text)
    return found


def provenance_source(export: Export, mapping: dict[str, str] | None) -> dict:
    """The export's identity as provenance.json records it (file names redacted, sizes, SHA-256)."""
    files = [{"name": redact_name(f.name, mapping), "size": f.size, "sha256": f.sha256} for f in export.files]
    if len(files) == 1:
        return {"kind": "file", **files[0]}
    combined = source_hash(files)
    # File names of per-participant files are often participant codes: not kept.
    return {"kind": "folder", "name": redact_name(export.source.name, mapping), "n_files": len(files),
            "size": int(sum(f["size"] for f in files)), "sha256_of_sorted_file_hashes": combined}


def personal_summary(findings: list[Finding]) -> dict:
    """What provenance.json says of the personal data left out: how many columns, which kinds."""
    columns = {(f.file, f.column) for f in findings}
    return {"columns_left_out": len(columns), "kinds": sorted({f.kind for f in findings})}


@dataclass(frozen=True)
class Metadata:
    """The free texts of a cohort's ``cohort.toml`` (checked for personal data like every
    export cell).

    >>> Metadata(lab="a second lab").redacted().lab
    'a second lab'
    """

    lab: str = ""
    site: str = ""
    date: str = ""
    notes: str = ""

    def texts(self) -> dict[str, str]:
        """``{"--notes": ..., ...}``, labelled as the command line names them."""
        return {"--notes": self.notes, "--lab": self.lab, "--site": self.site, "--date": self.date}

    def redacted(self) -> Metadata:
        """The texts with personal values replaced by ``[removed]``."""
        return Metadata(*(redact_text(t) for t in (self.lab, self.site, self.date, self.notes)))


def _read_sources(paths: ProjectPaths, source: str | Path, questionnaire: str | Path | None, codebook: dict,
                  options: ReadOptions, fmt: str) -> tuple[Export, Export | None]:
    export = read_export(source, options, fmt)
    if questionnaire is None:
        return export, None
    if not codebook:
        raise CohortError(f"no codebook at {paths.codebook}: questionnaire items cannot be checked")
    if len(export.answers):
        raise CohortError(f"{source} already holds questionnaire answers ({export.answers['item'].nunique()} "
                          "items); do not pass --questionnaire as well")
    q_export = read_export(questionnaire, ReadOptions("questionnaire", None, options.questionnaire_map, codebook))
    if q_export.answers.empty:
        raise InputFileError(questionnaire, "no answers to codebook items; the codebook's items: "
                                            f"{', '.join(codebook)} (map columns with --questionnaire-map)")
    return export, q_export


def _simulated_flag(scores: pd.DataFrame, export: Export, paths: ProjectPaths, simulated: bool,
                    declare_real: str) -> tuple[bool, str, str]:
    """(simulated?, why, the user's declaration that overrides a resemblance)."""
    from hlstudy.cohorts.simulate import resemblance_to_simulated, simulated_references

    resemblance = resemblance_to_simulated(scores, simulated_references(paths))
    marked = export.simulated_mark
    why = ("--simulated" if simulated else "the file carries hlstudy's data = SIMULATED mark" if marked
           else resemblance or "")
    is_simulated = simulated or ((marked or bool(resemblance)) and not declare_real)
    declared = (f"declared real by the user ({declare_real}) although {why}"
                if declare_real and (marked or resemblance) else "")
    return is_simulated, why, declared


def questionnaire_responses(answers: pd.DataFrame, codebook: dict, raters: set[str],
                             where: str | Path, invalid: str = "refuse") -> pd.DataFrame | None:
    """The canonical questionnaire of ``answers`` (None without answers); raters must have data."""
    from hlstudy.cohorts.questionnaires import answers_to_responses

    if answers.empty:
        return None
    responses = answers_to_responses(answers, codebook, invalid=invalid)
    unknown = sorted(set(responses["rater"]) - raters)
    if unknown:
        shown = ", ".join(repr(u) for u in unknown[:10]) + (f" ({len(unknown)} in all)" if len(unknown) > 10 else "")
        raise InputFileError(where, f"questionnaire raters without ratings: {shown}; the rater ids must be the same "
                                    "in the ratings and the questionnaire", column="rater")
    return responses


def exclusions(export: Export) -> list[dict]:
    """The rows an export's reader left out on purpose, as provenance.json records them."""
    return [{"count": e.count, "what": e.what, "reason": e.reason} for e in export.excluded]


def _provenance(export: Export, q_export: Export | None, scores: pd.DataFrame, responses: pd.DataFrame | None,
                n_clipped: int, rater_ids: str, warnings: list[str], flag: tuple[bool, str, str],
                mapping: dict[str, str] | None) -> dict:
    n_raters = int(scores["rater"].nunique())
    provenance = {
        "format_version": FORMAT_VERSION,
        "ratings": {
            "source": provenance_source(export, mapping), "format": export.format, "description": export.description,
            "rater_ids": rater_ids, "excluded": exclusions(export),
            "ignored": list(export.ignored) + ([f"{len(export.ignored_files)} files of other kinds"]
                                               if export.ignored_files else []),
            "personal_data_left_out": personal_summary(list(export.findings)),
            "counts": {"raters": n_raters, "characters": int(scores["char_id"].nunique()), "ratings": len(scores),
                       "missing": n_raters * len(CHAR_IDS) - len(scores), "clipped": n_clipped,
                       "stopped_sessions": export.stopped_sessions},
            "warnings": warnings,
        },
        "questionnaire": None,
        "simulated": {"flag": flag[0], "why": flag[1], "declared_real": flag[2]},
    }
    if responses is not None:
        origin = q_export or export
        provenance["questionnaire"] = {
            "source": provenance_source(origin, mapping), "format": origin.format,
            "items": [c for c in responses.columns if c != "rater"], "raters": len(responses),
            "excluded": exclusions(origin),
            "personal_data_left_out": personal_summary(list(q_export.findings) if q_export else []),
        }
    return provenance


def _report_lines(export: Export, q_export: Export | None, provenance: dict, findings: list[Finding],
                  responses: pd.DataFrame | None, meta: CohortMeta, why: str, detected: bool,
                  old_questionnaire_removed: bool) -> list[str]:
    lines = [f"format: {export.description}" + (" (detected)" if detected else ""),
             f"rater ids: {provenance['ratings']['rater_ids']}"]
    lines += [e.describe() for e in export.excluded]
    if export.stopped_sessions:
        lines.append(f"sessions that stopped before the end: {export.stopped_sessions} (saved as they went; their "
                     "ratings so far are kept: see the incomplete raters)")
    if q_export:
        lines += [f"questionnaire {q_export.description}: " + e.describe() for e in q_export.excluded]
    lines += [f"ignored: {i}" for i in export.ignored]
    if export.ignored_files:
        lines.append(f"ignored: {counted(len(export.ignored_files), 'file')} of other kinds in the folder")
    if findings:
        lines.append("personal data left out (--drop-personal): " + "; ".join(f.describe() for f in findings))
    if responses is not None:
        lines.append(f"questionnaire: {counted(len(responses), 'rater')}, items {', '.join(responses.columns[1:])}")
    else:
        lines.append("questionnaire: none (the questionnaire outputs of the report will be skipped)")
    if old_questionnaire_removed:
        lines.append(f"the previous questionnaire of {meta.name!r} is removed: no --questionnaire was given")
    if meta.simulated:
        lines.append(f"SIMULATED: {why}; every output built on this cohort says SIMULATED")
    elif meta.declared_real:
        lines.append(f"note: {meta.declared_real}; every report states this")
    if not meta.simulated:
        lines.append(f"ratings/{meta.name}/ is git-ignored (its .gitignore): rater data stay out of version control")
    return lines


def slider_range(export: Export, raw_min: float | None, raw_max: float | None) -> tuple[float, float, str]:
    """The slider range to normalise with, and the line that says where it came from.

    The export's own declaration (jsPsych's ``slider_min``/``slider_max``, PsychoPy's
    ``ticks``) wins: a given range that disagrees is refused with both named.
    """
    declared = export.declared_range
    if declared is None:
        if raw_min is None:
            raise CohortError(f"{export.source}: the export does not record the slider's range; give it with "
                              "--raw-min (value at 'original font') and --raw-max (value at 'human writing')")
        given = f"slider range [{raw_min:g}, {raw_max:g}]: as given (--raw-min/--raw-max)"
        return float(raw_min), float(raw_max), given
    low, high = declared
    if raw_min is not None and (float(raw_min), float(raw_max)) != (low, high):
        raise CohortError(f"--raw-min {raw_min:g} --raw-max {raw_max:g} disagrees with the slider range the export "
                          f"records, [{low:g}, {high:g}] ({export.declared_by}); nothing was written. Leave out "
                          "--raw-min/--raw-max to use the recorded range")
    how = "as given, and as the export records" if raw_min is not None else "as the export records"
    return low, high, f"slider range [{low:g}, {high:g}]: {how} ({export.declared_by})"


def _keep_complete_enough(scores: pd.DataFrame, min_trials: int, source: str | Path
                          ) -> tuple[pd.DataFrame, list[str]]:
    """The ratings of raters with at least ``min_trials`` ratings, and the raters left out."""
    if min_trials <= 0:
        return scores, []
    counts = scores.groupby("rater", sort=False)["char_id"].size()
    left_out = sorted(str(r) for r in counts.index[counts < min_trials])
    if len(left_out) == len(counts):
        raise InputFileError(source, f"every rater has fewer than --min-trials {min_trials} ratings "
                                     f"(most: {int(counts.max())}); nothing was written")
    return scores[~scores["rater"].astype(str).isin(left_out)].reset_index(drop=True), left_out


def incomplete_raters(scores: pd.DataFrame, responses: pd.DataFrame | None, left_out: list[str],
                      min_trials: int, limit: int = 20) -> list[str]:
    """Lines naming each rater with fewer than 52 ratings (id, ratings present, questionnaire
    or not), and those left out by ``--min-trials``.

    >>> scores = pd.DataFrame({"rater": ["P1"] * 52 + ["P2"] * 26, "char_id": list(CHAR_IDS) + list(CHAR_IDS[:26])})
    >>> incomplete_raters(scores, None, [], 0)
    ['incomplete raters (kept; --min-trials N leaves out raters below N): P2 26/52 trials, no questionnaire']
    """
    lines = []
    answered = set(responses["rater"].astype(str)) if responses is not None else set()
    counts = scores.groupby("rater", sort=False)["char_id"].size()
    short = [(str(r), int(n)) for r, n in counts.items() if n < len(CHAR_IDS)]
    if short:
        shown = ", ".join(f"{r} {n}/{len(CHAR_IDS)} trials, "
                          + ("questionnaire" if r in answered else "no questionnaire") for r, n in short[:limit])
        more = f", ... ({len(short)} in all)" if len(short) > limit else ""
        lines.append(f"incomplete raters (kept; --min-trials N leaves out raters below N): {shown}{more}")
    if left_out:
        lines.append(f"left out with fewer than --min-trials {min_trials} ratings: {counted(len(left_out), 'rater')} "
                     f"({', '.join(left_out[:limit])}{', ...' if len(left_out) > limit else ''})")
    return lines


def _resolved(reading: ReadOptions, codebook: dict) -> ReadOptions:
    """The options with their map files read (a map given as a path) and the codebook set."""
    def read(value: object, kind: str, book: dict | None = None) -> object:
        return read_map(value, kind, book) if isinstance(value, str | Path) else value

    return replaced(reading, role="ratings", codebook=codebook,
                    character_map=read(reading.character_map, "character"),
                    questionnaire_map=read(reading.questionnaire_map, "item", codebook))


@dataclass(frozen=True)
class CohortRequest:
    """Everything ``cohort add`` was asked: the export and its questionnaire, the cohort's
    name and slider range (None: the range the export declares), how to read the export
    (:class:`ReadOptions`), the free texts of ``cohort.toml`` (:class:`Metadata`) and the
    choices (replace, clip, drop personal data, simulated, the reason to add as real data
    that resemble the simulator's, adding data another cohort holds, the fewest trials a
    rater needs to be kept)."""

    source: str | Path
    name: str
    raw_min: float | None = None
    raw_max: float | None = None
    questionnaire: str | Path | None = None
    reading: ReadOptions = ReadOptions()
    metadata: Metadata = Metadata()
    replace: bool = False
    clip: bool = False
    drop_personal: bool = False
    simulated: bool = False
    declare_real: str = ""
    invalid_answers: str = "refuse"
    allow_duplicate: bool = False
    min_trials: int = 0
    missing_codes: tuple[float, ...] = ()
    confirm_range: bool = False


#: With --clip, how far outside the slider range (a share of its width) a value may be and
#: still be clipped: a rounding slip, not a missing-value code such as SPSS's -99.
CLIP_TOLERANCE = 0.1


def _missing_codes(ratings: pd.DataFrame, codes: tuple[float, ...]) -> tuple[pd.DataFrame, str]:
    """The ratings with cells holding a declared missing-value code made empty, and the line
    that says how many (empty without codes)."""
    if not codes:
        return ratings, ""
    coded = ratings["raw"].isin(list(codes)).to_numpy()
    shown = ", ".join(f"{c:g}" for c in codes)
    line = f"missing-value codes {shown} (--missing-codes): {counted(int(coded.sum()), 'cell')} read as missing ratings"
    return ratings.assign(raw=ratings["raw"].where(~coded)), line


def _refuse_far_outside(ratings: pd.DataFrame, raw_min: float, raw_max: float, clip: bool) -> None:
    """A value far outside the slider range is refused even with --clip: clipping -99 to the
    left end would turn a missing-value code into a rating."""
    raw = ratings["raw"].to_numpy(dtype=float)
    margin = CLIP_TOLERANCE * (raw_max - raw_min) if clip else 0.0
    far = np.flatnonzero(np.isfinite(raw) & ((raw < raw_min - margin) | (raw > raw_max + margin)))
    if not far.size:
        return
    bad = ratings.iloc[int(far[0])]
    value = float(bad["raw"])
    advice = (f"is it a missing-value code (SPSS -99, 999)? declare it with --missing-codes {plain(value)}; else check "
              "--raw-min/--raw-max" + ("" if clip else ", or pass --clip to clip values just outside the range"))
    raise InputFileError(bad["file"], f"{counted(far.size, 'value')} outside the slider range [{raw_min:g}, "
                                      f"{raw_max:g}]"
                         + (f" by more than {CLIP_TOLERANCE:.0%} of its width (too far to clip)" if clip else "")
                         + f", first {plain(value)}; {advice}", row=int(bad["row"]), column=str(bad["column"]),
                         line=int(bad["line"]))


def _refuse_fractions(ratings: pd.DataFrame, raw_min: float, raw_max: float, confirmed: bool) -> None:
    """Every value within [0, 1] under a slider range of 10 or more is an export of fractions
    read with the wrong range (100 times too small scores), unless the user says otherwise."""
    raw = ratings["raw"].to_numpy(dtype=float)
    raw = raw[np.isfinite(raw)]
    if confirmed or raw_max - raw_min < 10 or not raw.size or raw.min() < 0 or raw.max() > 1 \
            or not (raw_min <= 0 and raw_max >= 1):
        return
    raise CohortError(f"every value lies within [0, 1] (highest {raw.max():g}) but the slider range is "
                      f"[{raw_min:g}, {raw_max:g}]: the export records fractions of the slider; give --raw-min 0 "
                      "--raw-max 1, or pass --confirm-range if the raters really stayed at its left end")


def prepare_cohort(paths: ProjectPaths, request: CohortRequest) -> PreparedCohort:
    """Every check of ``cohort add`` (see the module docstring); raises before writing anything."""
    from hlstudy.cohorts.questionnaires import read_codebook

    source, name, raw_min, raw_max = request.source, request.name, request.raw_min, request.raw_max
    questionnaire, simulated, declare_real = request.questionnaire, request.simulated, request.declare_real
    # 1. name, range, target
    check_cohort_name(name)
    check_name_for_real_data(paths, name, simulated)
    if (raw_min is None) != (raw_max is None):
        raise CohortError("give both --raw-min and --raw-max, or neither (then the export must record the range)")
    if raw_min is not None:
        _check_range(raw_min, raw_max)
    if request.min_trials < 0 or request.min_trials > len(CHAR_IDS):
        raise CohortError(f"--min-trials must be between 0 and {len(CHAR_IDS)}, got {request.min_trials}")
    if simulated and declare_real:
        raise CohortError("--simulated and --declare-real contradict each other")
    check_target(paths, name, request.replace)
    # 2. the exports
    codebook = read_codebook(paths.codebook) if paths.codebook.is_file() else {}
    options = _resolved(request.reading, codebook)
    export, q_export = _read_sources(paths, source, questionnaire, codebook, options, options.format)
    # 3. personal data
    metadata = request.metadata
    findings = list(export.findings) + (list(q_export.findings) if q_export else [])
    findings += [f for label, text in metadata.texts().items() for f in scan_text(label, text)]
    if findings and not request.drop_personal:
        raise personal_error(source, findings)
    if request.drop_personal:
        metadata = metadata.redacted()
    mapping = _pseudonymise(export, q_export)
    # 4. ratings
    ratings = export.ratings
    if ratings.empty:
        raise InputFileError(source, "no ratings: the export has no rating rows (only a header?)")
    refuse_duplicates(ratings)
    if mapping:
        ratings = ratings.assign(rater=ratings["rater"].map(mapping))
    raw_min, raw_max, range_line = slider_range(export, raw_min, raw_max)
    ratings, codes_line = _missing_codes(ratings, request.missing_codes)
    _refuse_far_outside(ratings, raw_min, raw_max, request.clip)
    _refuse_fractions(ratings, raw_min, raw_max, request.confirm_range)
    slider = CohortMeta(name=name, raw_min=float(raw_min), raw_max=float(raw_max), simulated=simulated)
    scores, n_clipped = normalise_ratings(ratings, slider, clip=request.clip)
    if scores.empty:
        raise InputFileError(source, "no ratings: every rating cell is empty")
    warnings = rating_warnings(scores, slider)
    no_rating = sorted(set(ratings["rater"].unique()) - set(scores["rater"].unique()))
    if no_rating:
        warnings.append(f"raters without a single rating, left out: {', '.join(map(str, no_rating[:10]))}")
    scores, left_out = _keep_complete_enough(scores, request.min_trials, source)
    comparison = compare_with_cohorts(paths, name, scores, [{"sha256": f.sha256} for f in export.files], codebook)
    if not request.allow_duplicate:
        refuse_duplicate_data(comparison, name, int(scores["rater"].nunique()))
    for overlap in comparison.duplicates:
        warnings.append(f"{overlap.describe(int(scores['rater'].nunique()))}; added anyway (--allow-duplicate): "
                        "do not analyse the two cohorts together")
    # 5. questionnaire
    answers = export.answers if len(export.answers) else (q_export.answers if q_export else export.answers)
    if len(answers) and left_out:
        ids = answers["rater"].astype(str)
        answers = answers[~(ids.map(mapping) if mapping else ids).isin(left_out)]
    if len(answers) and mapping:
        unknown = set(answers["rater"]) - set(mapping)
        if unknown:
            raise InputFileError(questionnaire or source, f"{counted(len(unknown), 'questionnaire rater')} "
                                                          f"{agree(len(unknown), 'has', 'have')} no ratings "
                                                          "(ids not shown: they are personal)", column="rater")
        answers = answers.assign(rater=answers["rater"].map(mapping))
    responses = questionnaire_responses(answers, codebook, set(scores["rater"].unique()), questionnaire or source,
                                         request.invalid_answers)
    if responses is not None and responses.attrs.get("invalid_answers"):
        warnings.append(f"{counted(responses.attrs['invalid_answers'], 'questionnaire answer')} outside the "
                        f"codebook's range "
                        "or options kept as missing (--invalid-answers missing)")
    # 6. simulated or real
    flag = _simulated_flag(scores, export, paths, simulated, declare_real)
    meta = CohortMeta(name=name, raw_min=float(raw_min), raw_max=float(raw_max), simulated=flag[0],
                      questionnaire=responses is not None, declared_real=flag[2], lab=metadata.lab,
                      site=metadata.site, date=metadata.date, notes=metadata.notes)
    # 7. nothing personal in what is written
    canonical = scores[[c for c in CANONICAL_COLUMNS if c in scores.columns]].reset_index(drop=True)
    frames = {"ratings": canonical, **({"questionnaire": responses} if responses is not None else {})}
    leaks = final_scan(frames, metadata.texts())
    if leaks:
        raise PersonalDataError(
            "personal data would be written even with --drop-personal: " + "; ".join(f.describe() for f in leaks)
            + ". It sits in a column the analysis needs; remove it from the export")

    rater_ids = ("pseudonyms R001, R002, ... in order of first appearance (the export's ids are personal)"
                 if mapping else export.rater_source)
    provenance = _provenance(export, q_export, scores, responses, n_clipped, rater_ids, warnings, flag, mapping)
    provenance["ratings"]["slider_range"] = range_line
    if codes_line:
        provenance["ratings"]["missing_codes"] = codes_line
    provenance["ratings"]["left_out_below_min_trials"] = {"min_trials": request.min_trials, "raters": len(left_out)}
    if comparison.duplicates:
        provenance["duplicates_allowed"] = [o.cohort for o in comparison.duplicates]
    old_removed = request.replace and responses is None and (paths.ratings / name / "questionnaire.csv").is_file()
    lines = [range_line] + ([codes_line] if codes_line else [])
    lines += _report_lines(export, q_export, provenance, findings, responses, meta, flag[1], options.format == "auto",
                           old_removed)
    lines += incomplete_raters(scores, responses, left_out, request.min_trials)
    # every text about the sources, written or printed, through one redaction of their names
    names = [f.name for e in (export, q_export) if e is not None for f in e.files]
    names += [Path(e.source).name for e in (export, q_export) if e is not None]
    redact = source_redactor(names, mapping)
    provenance, lines, warnings = redact(provenance), redact(lines), redact(warnings)
    counts = provenance["ratings"]["counts"]
    report = AddReport(name=name, format=export.format, n_raters=counts["raters"], n_characters=counts["characters"],
                       n_ratings=counts["ratings"], n_missing=counts["missing"], n_clipped=n_clipped,
                       simulated=meta.simulated, written=(), lines=tuple(lines), warnings=tuple(warnings),
                       colliding_raters=comparison.colliding_ids)
    return PreparedCohort(meta, canonical, responses, provenance, report, mapping)


def add_cohort(project: str | Path | ProjectPaths, source: str | Path, name: str, raw_min: float | None = None,
               raw_max: float | None = None, *, questionnaire: str | Path | None = None,
               reading: ReadOptions | None = None, metadata: Metadata | None = None, replace: bool = False,
               clip: bool = False, drop_personal: bool = False, simulated: bool = False, declare_real: str = "",
               invalid_answers: str = "refuse", allow_duplicate: bool = False, min_trials: int = 0,
               missing_codes: tuple[float, ...] = (), confirm_range: bool = False,
               key_out: str | Path | None = None) -> AddReport:
    """Read a rating export (and questionnaire), check everything, then write ``ratings/NAME/``.

    Parameters
    ----------
    project : path or ProjectPaths
        The project whose ``ratings/`` gets the cohort.
    source : path
        The export: a file (CSV, TSV, JSON, xlsx of Qualtrics, jsPsych / JATOS, PsychoPy,
        Google Forms, or a plain long / wide table) or a folder of per-participant files.
    name : str
        The cohort's name (its folder).
    raw_min, raw_max : float, optional
        The slider's values at "original font" and "human writing" (scores are
        ``100 (raw - raw_min) / (raw_max - raw_min)``).  Leave them out when the export
        records the range (jsPsych's ``slider_min``/``slider_max``, PsychoPy's ``ticks``);
        given, they must agree with it.
    questionnaire : path, optional
        Questionnaire answers in a file of their own.
    reading : ReadOptions, optional
        How to read the export when detection is not enough: ``format``, ``character_map``,
        ``questionnaire_map`` (map files), ``sheet``, ``rater_column``, ``value_column``
        (see ``ratings/README.md``).
    metadata : Metadata, optional
        What ``cohort.toml`` records: ``lab``, ``site``, ``date``, ``notes``.
    replace, clip, drop_personal, simulated, declare_real
        Replace an existing cohort; clip values outside the slider range (counted); leave
        personal data out (pseudonymous rater ids); mark the ratings SIMULATED; the reason
        for adding as real a file that resembles the simulator's output.
    invalid_answers : {"refuse", "missing"}
        A demographic answer outside the codebook's ``range`` or ``options``: an error
        (default), or kept as missing and counted.
    allow_duplicate : bool
        Add although an existing cohort holds the same export or the same raters' ratings
        (refused by default: every analysis would count them twice).
    min_trials : int
        Leave out raters with fewer ratings than this (default 0: keep all; the summary
        names every incomplete rater either way).
    missing_codes : tuple of float
        Values that mean "no answer" (SPSS's -99, 999): read as missing ratings and counted.
        Any other value outside the slider range is an error (with ``clip``, one within 10 %
        of the range's width is clipped).
    confirm_range : bool
        Add although every value lies within [0, 1] under a slider range of 10 or more
        (refused by default: an export of fractions read with the wrong range).
    key_out : path, optional
        With pseudonyms (``drop_personal``): write the key (``original_id,pseudonym``) to this
        new file, outside the project (it holds personal data).

    Returns
    -------
    AddReport
        Counts, warnings and the files written (``describe()`` prints them).

    Notes
    -----
    Nothing is written unless everything validates, the sources are never modified, and
    no personal data is written (see :mod:`hlstudy.cohorts.personal`): personal columns
    are refused unless ``drop_personal``, which leaves them out and turns personal rater
    ids into pseudonyms.  The folder appears whole or not at all.

    Examples
    --------
    >>> import shutil, tempfile
    >>> import hlstudy as hl
    >>> from hlstudy.paths import ProjectPaths
    >>> project = ProjectPaths.at(tempfile.mkdtemp())
    >>> _ = shutil.copytree(ProjectPaths.discover().questionnaires, project.questionnaires)
    >>> export = project.root / "export.csv"
    >>> _ = export.write_text("rater,character,value\\nP1,A_Uppercase,0.8\\nP1,b_lower,0.2\\n"
    ...                       "P2,A_Uppercase,0.6\\nP2,b_lower,0.5\\n")
    >>> report = hl.add_cohort(project, export, "lab-b", 0, 1, metadata=hl.Metadata(lab="a second lab"))
    >>> report.n_raters, report.n_ratings, hl.load_ratings(project=project)["score"].tolist()
    (2, 4, [80.0, 20.0, 60.0, 50.0])
    """
    paths = ProjectPaths.of(project)
    if key_out is not None:
        check_key_file(paths, key_out)
    request = CohortRequest(source, name, raw_min, raw_max, questionnaire, reading or ReadOptions(),
                            metadata or Metadata(), replace, clip, drop_personal, simulated, declare_real,
                            invalid_answers, allow_duplicate, min_trials, tuple(missing_codes), confirm_range)
    prepared = prepare_cohort(paths, request)
    written = write_cohort(paths, prepared.meta, prepared.ratings, prepared.responses, prepared.provenance,
                           replace_existing=request.replace)
    return written_report(prepared.report, written, key_out, prepared.pseudonyms)


def written_report(report: AddReport, written: list[Path], key_out: str | Path | None,
                   mapping: dict[str, str] | None) -> AddReport:
    """The report of a cohort just written, with the files, and the pseudonym key written to
    ``key_out`` when rater ids were replaced (said either way when a key was asked for)."""
    said: tuple[str, ...] = ()
    if key_out is not None and mapping:
        write_key_file(key_out, mapping)
        said = (f"pseudonym key: {len(mapping)} ids written to {key_out} (personal data: keep it apart)",)
    elif key_out is not None:
        said = ("--key-out: no rater id was replaced, so no key was written",)
    return replaced(report, lines=report.lines + said, written=tuple(written))


def check_key_file(paths: ProjectPaths, key_out: str | Path) -> None:
    """The pseudonym key goes to a new file outside the project (it links pseudonyms to people)."""
    from hlstudy.containment import is_inside

    key = Path(key_out)
    if is_inside(key, paths.root):
        raise CohortError(f"--key-out {key} is inside the project ({paths.root}): the key links pseudonyms to "
                          "people and must be kept apart from the data; give a path outside it")
    if key.exists() or key.is_symlink():
        raise CohortError(f"--key-out {key} exists: hlstudy writes the key to a new file only (choose another name)")
    if not key.parent.is_dir():
        raise CohortError(f"--key-out {key}: no folder {key.parent}")


def write_key_file(key_out: str | Path, mapping: dict[str, str]) -> Path:
    """``original_id,pseudonym`` per rater, created exclusively and readable by its owner only."""
    import csv
    import io
    import os

    from hlstudy.containment import open_no_follow

    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["original_id", "pseudonym"])
    writer.writerows(sorted(mapping.items(), key=lambda item: item[1]))
    fd = open_no_follow(key_out, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as handle:
        handle.write(buffer.getvalue())
        handle.flush()
        os.fsync(handle.fileno())
    return Path(key_out)
