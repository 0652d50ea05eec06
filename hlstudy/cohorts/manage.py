"""Removing and renaming cohort folders, each in one step a killed command cannot split.

* **remove**: the folder is renamed to a hidden trash name (one ``rename``: from then on no
  loader sees it) and deleted; a kill after the rename leaves only an invisible folder that
  the next write under ``ratings/`` deletes.
* **rename**: ``cohort.toml`` must name its folder, so the new ``cohort.toml`` is written
  first beside the old one as :data:`PENDING_META` (hidden, ignored while its name differs
  from the folder's), then the folder is renamed (one ``rename``), then the pending file
  replaces ``cohort.toml`` (one ``os.replace``).  A kill before the folder's rename leaves
  the old cohort; after it, :func:`hlstudy.cohorts.folders.read_cohort_meta` reads the
  pending file, whose name now matches: the renamed cohort.

Both take the lock every writer under ``ratings/`` takes.
"""

from __future__ import annotations

import os
import secrets
import shutil
from dataclasses import dataclass, replace
from pathlib import Path

from hlstudy.atomic import TRASH_PREFIX, folder_lock, fsync_directory, remove_leftovers, write_text_atomic
from hlstudy.cohorts.folders import (
    META_FILE,
    PENDING_META,
    RATINGS_FILE,
    CohortError,
    check_cohort_name,
    read_canonical_ratings,
    read_cohort_meta,
)
from hlstudy.cohorts.intake import check_name_for_real_data
from hlstudy.errors import HlstudyError
from hlstudy.paths import ProjectPaths
from hlstudy.results import Result


@dataclass(frozen=True)
class CohortChange(Result):
    """What ``cohort remove`` / ``cohort rename`` did."""

    action: str
    name: str
    new_name: str
    simulated: bool
    n_raters: int
    n_ratings: int
    files: tuple[str, ...]

    def summary(self) -> str:
        """One line, e.g. ``removed cohort 'lab-c-2072' (real): 2 raters, 104 ratings; ...``."""
        kind = "SIMULATED" if self.simulated else "real"
        what = f"{self.n_raters} raters, {self.n_ratings} ratings; files {', '.join(self.files)}"
        if self.action == "removed":
            return f"removed cohort {self.name!r} ({kind}): {what}"
        return f"renamed cohort {self.name!r} to {self.new_name!r} ({kind}): {what}"

    def to_dict(self) -> dict:
        """The change as a JSON-ready dict."""
        return {"action": self.action, "name": self.name, "new_name": self.new_name, "simulated": self.simulated,
                "n_raters": self.n_raters, "n_ratings": self.n_ratings, "files": list(self.files)}


def _existing(paths: ProjectPaths, name: str) -> tuple[Path, CohortChange]:
    check_cohort_name(name)
    folder = paths.ratings / name
    if folder.is_symlink():
        raise CohortError(f"{folder} is a symbolic link, not a cohort folder; remove the link yourself")
    if not (folder / META_FILE).is_file():
        known = sorted(p.name for p in paths.ratings.iterdir() if not p.name.startswith(".")) \
            if paths.ratings.is_dir() else []
        raise CohortError(f"no cohort {name!r} under {paths.ratings}" + (f"; cohorts: {', '.join(known)}"
                                                                            if known else ""))
    meta = read_cohort_meta(folder / META_FILE)
    try:
        ratings = read_canonical_ratings(folder / RATINGS_FILE, meta)
        n_raters, n_ratings = int(ratings["rater"].nunique()), len(ratings)
    except HlstudyError:  # a damaged cohort can still be removed or renamed; its counts are unknown
        n_raters, n_ratings = 0, 0
    files = tuple(sorted(p.name for p in folder.iterdir()))
    return folder, CohortChange("", name, "", meta.simulated, n_raters, n_ratings, files)


def remove_cohort(project: str | Path | ProjectPaths, name: str) -> CohortChange:
    """Remove ``ratings/NAME/`` (asks nothing; the summary says what went).

    >>> import shutil, tempfile
    >>> project = ProjectPaths.at(tempfile.mkdtemp())
    >>> _ = shutil.copytree(ProjectPaths.discover().ratings / "simulated-paper", project.ratings / "copy")
    >>> _ = (project.ratings / "copy" / "cohort.toml").write_text(
    ...     (project.ratings / "copy" / "cohort.toml").read_text().replace('"simulated-paper"', '"copy"'))
    >>> print(remove_cohort(project, "copy").summary())  # doctest: +ELLIPSIS
    removed cohort 'copy' (SIMULATED): 21 raters, 1092 ratings; files cohort.toml, ...
    >>> (project.ratings / "copy").exists()
    False
    """
    paths = ProjectPaths.of(project)
    with folder_lock(paths.ratings):
        folder, change = _existing(paths, name)
        trash = paths.ratings / f"{TRASH_PREFIX}{name}-{os.getpid()}-{secrets.token_hex(4)}"
        os.rename(folder, trash)
        fsync_directory(paths.ratings)
        shutil.rmtree(trash, ignore_errors=True)
    return CohortChange("removed", name, "", change.simulated, change.n_raters, change.n_ratings, change.files)


def rename_cohort(project: str | Path | ProjectPaths, name: str, new_name: str) -> CohortChange:
    """Rename ``ratings/NAME/`` to ``ratings/NEW_NAME/`` (its ``cohort.toml`` with it).

    >>> import shutil, tempfile
    >>> project = ProjectPaths.at(tempfile.mkdtemp())
    >>> _ = shutil.copytree(ProjectPaths.discover().ratings / "simulated-paper", project.ratings / "copy")
    >>> _ = (project.ratings / "copy" / "cohort.toml").write_text(
    ...     (project.ratings / "copy" / "cohort.toml").read_text().replace('"simulated-paper"', '"copy"'))
    >>> rename_cohort(project, "copy", "lab-b").new_name
    'lab-b'
    >>> read_cohort_meta(project.ratings / "lab-b" / "cohort.toml").name
    'lab-b'
    """
    paths = ProjectPaths.of(project)
    check_cohort_name(new_name)
    with folder_lock(paths.ratings):
        remove_leftovers(paths.ratings)
        folder, change = _existing(paths, name)
        target = paths.ratings / new_name
        if target.exists() or target.is_symlink():
            raise CohortError(f"{target} already exists; remove it first (`hlstudy cohort remove {new_name}`) "
                              "or choose another name")
        check_name_for_real_data(paths, new_name, change.simulated)
        meta = read_cohort_meta(folder / META_FILE)
        write_text_atomic(folder / PENDING_META, replace(meta, name=new_name).to_toml())
        os.rename(folder, target)
        fsync_directory(paths.ratings)
        os.replace(target / PENDING_META, target / META_FILE)
        fsync_directory(target)
    return CohortChange("renamed", name, new_name, change.simulated, change.n_raters, change.n_ratings,
                        change.files)
