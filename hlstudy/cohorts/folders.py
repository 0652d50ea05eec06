"""Cohort folders: ``ratings/<cohort>/cohort.toml`` + ``ratings.csv`` (+ questionnaire).

``cohort.toml`` (documented with an example in ``ratings/README.md``)::

    name = "paris-2025"
    lab = "Autonomous Systems and Robotics Lab, ENSTA"
    site = "Paris, France"
    date = "2025-03-01"
    simulated = false
    notes = "free text"

    [slider]
    raw_min = 0.0
    raw_max = 1.0
    left_label = "original font"
    right_label = "human writing"

The raw files are never modified: a cohort is read, normalised and validated in memory.
"""

from __future__ import annotations

import io
import shutil
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.characters import CHAR_IDS, get_character
from hlstudy.cohorts.formats import RatingsFile, read_ratings_file
from hlstudy.cohorts.normalise import SliderRangeError, normalise_slider
from hlstudy.errors import HlstudyError, InputFileError
from hlstudy.paths import ProjectPaths


class CohortError(HlstudyError):
    """A cohort that cannot be added or combined as asked."""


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
    left_label: str = "original font"
    right_label: str = "human writing"
    notes: str = ""

    def to_toml(self) -> str:
        """The metadata as ``cohort.toml`` text."""

        def q(text: str) -> str:
            return '"' + str(text).replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'

        return "\n".join([
            f"name = {q(self.name)}", f"lab = {q(self.lab)}", f"site = {q(self.site)}",
            f"date = {q(self.date)}", f"simulated = {str(self.simulated).lower()}",
            f"notes = {q(self.notes)}", "", "[slider]", f"raw_min = {float(self.raw_min)!r}",
            f"raw_max = {float(self.raw_max)!r}", f"left_label = {q(self.left_label)}",
            f"right_label = {q(self.right_label)}", "",
        ])


def read_cohort_meta(path: str | Path) -> CohortMeta:
    """Parse and check a ``cohort.toml``.

    >>> read_cohort_meta("ratings/simulated-paper/cohort.toml").simulated  # doctest: +SKIP
    True
    """
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise InputFileError(path, f"cannot read cohort metadata: {exc}") from None
    slider = doc.get("slider", {})
    for key, table in (("name", doc), ("simulated", doc), ("raw_min", slider), ("raw_max", slider)):
        if key not in table:
            raise InputFileError(path, f"missing key {key!r}" + (" in [slider]" if table is slider else ""))
    if not isinstance(doc["simulated"], bool):
        raise InputFileError(path, "simulated must be true or false")
    meta = CohortMeta(
        name=str(doc["name"]), raw_min=float(slider["raw_min"]), raw_max=float(slider["raw_max"]),
        simulated=doc["simulated"], lab=str(doc.get("lab", "")), site=str(doc.get("site", "")),
        date=str(doc.get("date", "")), left_label=str(slider.get("left_label", "original font")),
        right_label=str(slider.get("right_label", "human writing")), notes=str(doc.get("notes", "")),
    )
    if not meta.raw_max > meta.raw_min:
        raise InputFileError(path, f"slider raw_max ({meta.raw_max}) must exceed raw_min ({meta.raw_min})")
    return meta


@dataclass(frozen=True)
class Cohort:
    """One cohort read and normalised.

    ``ratings``: one row per (rater, character) rating present, columns cohort, rater,
    char_id, letter, case, raw, score (0-100), plus trial / timestamp if the file has them.
    ``n_missing``: (rater, character) cells without a rating (empty or absent).
    """

    meta: CohortMeta
    folder: Path
    ratings: pd.DataFrame
    n_missing: int
    n_clipped: int = 0
    layout: str = "long"
    dropped_columns: tuple[str, ...] = field(default_factory=tuple)

    @property
    def n_raters(self) -> int:
        """Number of raters with at least one rating."""
        return int(self.ratings["rater"].nunique())


def normalise_ratings(source: RatingsFile, meta: CohortMeta, clip: bool = False) -> Cohort:
    """Validate and normalise a read rating file with the cohort's slider range."""
    frame = source.ratings
    present = frame[np.isfinite(frame["raw"].to_numpy())]
    try:
        result = normalise_slider(present["raw"].to_numpy(), meta.raw_min, meta.raw_max, clip=clip)
    except SliderRangeError as exc:
        bad = present.iloc[int(exc.positions[0])]
        raise InputFileError(
            source.path, f"{exc.positions.size} value(s) outside the slider range "
            f"[{meta.raw_min:g}, {meta.raw_max:g}], first {bad['raw']!r}; "
            "pass --clip to clip them (the count is reported)",
            row=int(bad["source_row"]), column=str(bad["source_column"])) from None
    registry = [get_character(c) for c in present["char_id"].astype(str)]
    ratings = pd.DataFrame({
        "cohort": meta.name,
        "rater": present["rater"].to_numpy(),
        "char_id": present["char_id"].to_numpy(),
        "letter": [c.letter for c in registry],
        "case": [c.case for c in registry],
        "raw": present["raw"].to_numpy(),
        "score": result.scores,
    })
    for extra in ("trial", "timestamp"):
        if extra in present.columns:
            ratings[extra] = present[extra].to_numpy()
    ratings["char_id"] = pd.Categorical(ratings["char_id"], categories=list(CHAR_IDS), ordered=True)
    n_raters = ratings["rater"].nunique()
    n_missing = int(n_raters * len(CHAR_IDS) - len(ratings))
    return Cohort(meta=meta, folder=source.path.parent, ratings=ratings.reset_index(drop=True),
                  n_missing=n_missing, n_clipped=result.n_clipped, layout=source.layout,
                  dropped_columns=source.dropped_columns)


def load_cohort(folder: str | Path, clip: bool = False) -> Cohort:
    """Read ``folder/cohort.toml`` and ``folder/ratings.csv`` into a :class:`Cohort`.

    >>> load_cohort("ratings/simulated-paper").n_raters  # doctest: +SKIP
    21
    """
    folder = Path(folder)
    if not (folder / "cohort.toml").is_file():
        raise CohortError(f"{folder} is not a cohort folder: no cohort.toml")
    meta = read_cohort_meta(folder / "cohort.toml")
    return normalise_ratings(read_ratings_file(folder / "ratings.csv"), meta, clip=clip)


def cohort_names(paths: ProjectPaths) -> list[str]:
    """Names of the cohort folders under ``ratings/`` (sorted)."""
    if not paths.ratings.is_dir():
        return []
    return sorted(p.parent.name for p in paths.ratings.glob("*/cohort.toml"))


def load_cohorts(paths: ProjectPaths, names: list[str] | None = None,
                 allow_mixed: bool = False) -> list[Cohort]:
    """The named cohorts (default: all).  Mixing simulated and real ones needs ``allow_mixed``.

    >>> [c.meta.name for c in load_cohorts(ProjectPaths.at("."))]  # doctest: +SKIP
    ['simulated-paper']
    """
    available = cohort_names(paths)
    names = list(names) if names else available
    unknown = [n for n in names if n not in available]
    if unknown:
        raise CohortError(f"no cohort {unknown} under {paths.ratings}; available: {available}")
    if not names:
        raise CohortError(f"no cohorts under {paths.ratings}; run `hlstudy simulate` or `hlstudy cohort add`")
    cohorts = [load_cohort(paths.ratings / n) for n in names]
    kinds = {c.meta.simulated for c in cohorts}
    if len(kinds) > 1 and not allow_mixed:
        sim = [c.meta.name for c in cohorts if c.meta.simulated]
        raise CohortError(f"refusing to mix simulated cohorts {sim} with real ones; pick cohorts "
                          "with --cohort, or pass --allow-mixed to combine them knowingly")
    return cohorts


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
    combined["char_id"] = pd.Categorical(combined["char_id"].astype(str), categories=list(CHAR_IDS),
                                         ordered=True)
    return combined


@dataclass(frozen=True)
class AddReport:
    """What ``cohort add`` found and did."""

    name: str
    n_raters: int
    n_characters: int
    n_ratings: int
    n_missing: int
    n_clipped: int
    colliding_raters: dict[str, list[str]]
    dropped_columns: tuple[str, ...]
    layout: str
    written: tuple[Path, ...]

    def describe(self) -> str:
        """Human-readable summary, one fact a line."""
        lines = [
            f"cohort {self.name!r} ({self.layout} file): {self.n_raters} raters, "
            f"{self.n_characters} characters, {self.n_ratings} ratings",
            f"missing (rater, character) cells: {self.n_missing}",
            f"values clipped to the slider range: {self.n_clipped}",
        ]
        if self.dropped_columns:
            lines.append(f"personal-data columns left out of the copy: {list(self.dropped_columns)}")
        for other, ids in self.colliding_raters.items():
            lines.append(f"rater ids also used in cohort {other!r}: {ids} (kept apart as cohort/rater)")
        lines += [f"wrote {p}" for p in self.written]
        return "\n".join(lines)


def add_cohort(paths: ProjectPaths, source: str | Path, name: str, raw_min: float, raw_max: float,
               questionnaire: str | Path | None = None, replace: bool = False, clip: bool = False,
               drop_personal: bool = False, simulated: bool = False, lab: str = "", site: str = "",
               date: str = "", notes: str = "") -> AddReport:
    """Validate a rating export (and questionnaire), then copy it into ``ratings/NAME/``.

    Nothing is written unless everything validates.  The source is never modified; with
    ``drop_personal`` the copy leaves out the personal-data columns (the source keeps them).

    >>> add_cohort(ProjectPaths.at("."), "export.csv", "lab-b", 0, 100)  # doctest: +SKIP
    """
    from hlstudy.cohorts.questionnaires import read_codebook, read_responses

    if not name or any(ch in name for ch in "/\\ ") or name.startswith("."):
        raise CohortError(f"cohort name {name!r} must be a plain folder name (no spaces or slashes)")
    folder = paths.ratings / name
    if folder.exists() and not replace:
        raise CohortError(f"cohort {name!r} already exists at {folder}; pass --replace to overwrite it")
    meta = CohortMeta(name=name, raw_min=raw_min, raw_max=raw_max, simulated=simulated, lab=lab,
                      site=site, date=date, notes=notes)
    source = Path(source)
    read = read_ratings_file(source, drop_personal=drop_personal)
    cohort = normalise_ratings(read, meta, clip=clip)
    if questionnaire is not None:
        read_responses(questionnaire, read_codebook(paths.questionnaires / "codebook.toml"),
                       drop_personal=drop_personal)

    collisions: dict[str, list[str]] = {}
    ours = set(cohort.ratings["rater"])
    for other in cohort_names(paths):
        if other == name:
            continue
        theirs = set(load_cohort(paths.ratings / other).ratings["rater"])
        if ours & theirs:
            collisions[other] = sorted(ours & theirs)

    staged = paths.ratings / f".{name}.adding"
    if staged.exists():
        shutil.rmtree(staged)
    staged.mkdir(parents=True)
    try:
        (staged / "cohort.toml").write_text(meta.to_toml(), encoding="utf-8")
        if read.dropped_columns:
            _copy_without_columns(source, staged / "ratings.csv", read)
        else:
            shutil.copyfile(source, staged / "ratings.csv")
        written = [folder / "cohort.toml", folder / "ratings.csv"]
        q_target = paths.questionnaires / name / "responses.csv"
        if folder.exists():
            shutil.rmtree(folder)
        staged.rename(folder)
        if questionnaire is not None:
            q_target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(questionnaire, q_target)
            written.append(q_target)
    finally:
        if staged.exists():
            shutil.rmtree(staged)
    return AddReport(name=name, n_raters=cohort.n_raters,
                     n_characters=int(cohort.ratings["char_id"].nunique()),
                     n_ratings=len(cohort.ratings), n_missing=cohort.n_missing,
                     n_clipped=cohort.n_clipped, colliding_raters=collisions,
                     dropped_columns=read.dropped_columns, layout=read.layout,
                     written=tuple(written))


def _copy_without_columns(source: Path, target: Path, read: RatingsFile) -> None:
    text = source.read_bytes().decode("utf-8-sig")
    frame = pd.read_csv(io.StringIO(text), sep=read.delimiter, dtype=str,
                        keep_default_na=False)
    frame = frame.drop(columns=[c for c in frame.columns if c.strip() in read.dropped_columns])
    frame.to_csv(target, sep=read.delimiter, index=False, lineterminator="\n")


def cohort_overview(paths: ProjectPaths) -> pd.DataFrame:
    """``cohort list``: one row per cohort with counts and whether it is simulated."""
    rows = []
    for name in cohort_names(paths):
        cohort = load_cohort(paths.ratings / name)
        rows.append({"cohort": name, "simulated": cohort.meta.simulated, "raters": cohort.n_raters,
                     "characters": int(cohort.ratings["char_id"].nunique()),
                     "ratings": len(cohort.ratings), "missing": cohort.n_missing,
                     "lab": cohort.meta.lab, "date": cohort.meta.date})
    return pd.DataFrame(rows, columns=["cohort", "simulated", "raters", "characters", "ratings",
                                       "missing", "lab", "date"])
