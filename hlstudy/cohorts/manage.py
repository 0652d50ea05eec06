"""Removing and renaming cohort folders, each in one step a killed command cannot split.

* **remove**: the folder is moved (one ``rename``: from then on no loader sees it) into
  ``ratings/.removed/NAME-<time>/``, from where :func:`restore_cohort` brings it back; with
  ``purge`` it goes to a hidden trash name and is deleted, with every kept copy of it.  A
  kill after the rename leaves only an invisible folder that the next write under
  ``ratings/`` deletes.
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
    FORCED_CHOICE,
    META_FILE,
    PENDING_META,
    RATINGS_FILE,
    CohortError,
    check_cohort_name,
    read_canonical_ratings,
    read_cohort_meta,
)
from hlstudy.cohorts.intake import check_name_for_real_data
from hlstudy.display import counted
from hlstudy.errors import HlstudyError
from hlstudy.paths import ProjectPaths
from hlstudy.results import Result


@dataclass(frozen=True, repr=False)
class CohortChange(Result):
    """What ``cohort remove`` / ``cohort rename`` did."""

    action: str
    name: str
    new_name: str
    simulated: bool
    n_raters: int
    n_ratings: int
    files: tuple[str, ...]
    kept: str = ""   # removed: where the restorable copy is ("" after --purge); restored: from where
    unit: str = "rating"  # what a data row is: a rating, or a forced-choice cohort's answer

    def summary(self) -> str:
        """One line, e.g. ``removed cohort 'lab-c-2072' (real): 2 raters, 104 ratings; ...``."""
        kind = "SIMULATED" if self.simulated else "real"
        what = (f"{counted(self.n_raters, 'rater')}, {counted(self.n_ratings, self.unit)}; "
                f"{'file' if len(self.files) == 1 else 'files'} {', '.join(self.files)}")
        if self.action == "removed":
            undo = (f"; kept in {self.kept} (undo: `hlstudy cohort restore {self.name}`)" if self.kept
                    else "; deleted for good (--purge)")
            return f"removed cohort {self.name!r} ({kind}): {what}{undo}"
        if self.action == "restored":
            return f"restored cohort {self.name!r} ({kind}) from {self.kept}: {what}"
        return f"renamed cohort {self.name!r} to {self.new_name!r} ({kind}): {what}"

    def to_dict(self) -> dict:
        """The change as a JSON-ready dict."""
        return {"action": self.action, "name": self.name, "new_name": self.new_name, "simulated": self.simulated,
                "n_raters": self.n_raters, "n_ratings": self.n_ratings, "files": list(self.files), "kept": self.kept}


def _existing(paths: ProjectPaths, name: str) -> tuple[Path, CohortChange]:
    check_cohort_name(name)
    folder = paths.ratings / name
    if folder.is_symlink():
        raise CohortError(f"{folder} is a symbolic link, not a cohort folder; remove the link yourself")
    if not (folder / META_FILE).is_file():
        from hlstudy.cohorts.folders import cohort_names

        known = cohort_names(paths)  # cohorts only: never README.md or a stray file
        raise CohortError(f"no cohort {name!r} under {paths.ratings}" + (f"; cohorts: {', '.join(known)}"
                                                                            if known else ""))
    meta = read_cohort_meta(folder / META_FILE)
    try:
        if meta.kind == FORCED_CHOICE:
            from hlstudy.cohorts.forced_choice import read_canonical_answers

            ratings = read_canonical_answers(folder / meta.data_file, meta)
        else:
            ratings = read_canonical_ratings(folder / RATINGS_FILE, meta)
        n_raters, n_ratings = int(ratings["rater"].nunique()), len(ratings)
    except HlstudyError:  # a damaged cohort can still be removed or renamed; its counts are unknown
        n_raters, n_ratings = 0, 0
    files = tuple(sorted(p.name for p in folder.iterdir()))
    return folder, CohortChange("", name, "", meta.simulated, n_raters, n_ratings, files,
                                unit="answer" if meta.kind == FORCED_CHOICE else "rating")


#: Where removed cohorts are kept, restorable (hidden: no loader reads it; each copy keeps
#: its own .gitignore, so real ratings stay out of version control there too).
REMOVED_FOLDER = ".removed"


def kept_copies(paths: ProjectPaths, name: str | None = None) -> list[Path]:
    """The removed, restorable copies under ``ratings/.removed/`` (of ``name``, or all), oldest first.

    >>> import tempfile
    >>> kept_copies(ProjectPaths.at(tempfile.mkdtemp()))
    []
    """
    folder = paths.ratings / REMOVED_FOLDER
    if not folder.is_dir():
        return []
    copies = [p for p in folder.iterdir() if p.is_dir() and not p.is_symlink() and (p / META_FILE).is_file()]
    if name is not None:
        copies = [p for p in copies if p.name.rsplit("-", 2)[0] == name]
    return sorted(copies, key=lambda p: p.name.rsplit("-", 2)[-2:])


def remove_cohort(project: str | Path | ProjectPaths, name: str, purge: bool = False) -> CohortChange:
    """Remove ``ratings/NAME/``: kept under ``ratings/.removed/`` (``cohort restore NAME`` brings
    it back), or with ``purge`` deleted for good, its kept copies too.  Asks nothing (the
    command line asks on a terminal); the summary says what went and how to undo it.

    >>> import shutil, tempfile
    >>> project = ProjectPaths.at(tempfile.mkdtemp())
    >>> _ = shutil.copytree(ProjectPaths.discover().ratings / "simulated-paper", project.ratings / "copy")
    >>> _ = (project.ratings / "copy" / "cohort.toml").write_text(
    ...     (project.ratings / "copy" / "cohort.toml").read_text().replace('"simulated-paper"', '"copy"'))
    >>> change = remove_cohort(project, "copy")
    >>> change.summary().split("; ")[-1]
    'kept in ...'
    >>> (project.ratings / "copy").exists(), restore_cohort(project, "copy").action
    (False, 'restored')
    """
    import time

    paths = ProjectPaths.of(project)
    with folder_lock(paths.ratings):
        remove_leftovers(paths.ratings)
        folder, change = _existing(paths, name)
        if purge:
            for path in [folder, *kept_copies(paths, name)]:
                trash = paths.ratings / f"{TRASH_PREFIX}{name}-{os.getpid()}-{secrets.token_hex(4)}"
                os.rename(path, trash)
                fsync_directory(path.parent)
                shutil.rmtree(trash, ignore_errors=True)
            kept = ""
        else:
            keep = paths.ratings / REMOVED_FOLDER
            keep.mkdir(exist_ok=True)
            stamp = time.strftime("%Y%m%d-%H%M%S")
            target = keep / f"{name}-{stamp}"
            while target.exists():
                stamp = f"{stamp[:15]}{secrets.randbelow(10)}"
                target = keep / f"{name}-{stamp}"
            os.rename(folder, target)
            fsync_directory(paths.ratings)
            kept = f"ratings/{REMOVED_FOLDER}/{target.name}"
    return replace(change, action="removed", kept=kept)


def removal_question(project: str | Path | ProjectPaths, name: str, purge: bool = False) -> str:
    """What ``cohort remove`` asks before removing (the cohort checked to exist first).

    >>> print(removal_question(ProjectPaths.discover(), "simulated-paper"))
    remove cohort 'simulated-paper' (SIMULATED, 21 raters, 1,092 ratings; a copy is kept for ...)?
    """
    _, change = _existing(ProjectPaths.of(project), name)
    kind = "SIMULATED" if change.simulated else "real"
    how = "deleted for good, with its kept copies" if purge else "a copy is kept for `hlstudy cohort restore`"
    return (f"remove cohort {name!r} ({kind}, {counted(change.n_raters, 'rater')}, "
            f"{counted(change.n_ratings, 'rating')}; {how})?")


def restore_cohort(project: str | Path | ProjectPaths, name: str) -> CohortChange:
    """Bring back the newest removed copy of ``name`` (``ratings/.removed/NAME-<time>/``) as
    ``ratings/NAME/``; refused where a cohort of that name exists again."""
    paths = ProjectPaths.of(project)
    check_cohort_name(name)
    with folder_lock(paths.ratings):
        remove_leftovers(paths.ratings)
        copies = kept_copies(paths, name)
        if not copies:
            kept = sorted({p.name.rsplit("-", 2)[0] for p in kept_copies(paths)})
            raise CohortError(f"no removed copy of {name!r} under ratings/{REMOVED_FOLDER}/" +
                              (f"; kept: {', '.join(kept)}" if kept else " (a cohort removed with --purge is gone)"))
        target = paths.ratings / name
        if target.exists() or target.is_symlink():
            raise CohortError(f"{target} exists: remove or rename it first, then restore {name!r}")
        source = copies[-1]
        os.rename(source, target)
        fsync_directory(paths.ratings)
    _, change = _existing(paths, name)
    return replace(change, action="restored", kept=f"ratings/{REMOVED_FOLDER}/{source.name}")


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
        from hlstudy.cohorts.simulate import SIMULATED_COHORT

        if name.casefold() == SIMULATED_COHORT.casefold():
            raise CohortError(f"{name!r} is the shipped SIMULATED cohort: it keeps its name (the report and the "
                              "tests look for it); `hlstudy simulate --name NEW` writes a simulated cohort of another "
                              "name")
        target = paths.ratings / new_name
        if target.exists() or target.is_symlink():
            if new_name.casefold() == SIMULATED_COHORT.casefold():
                raise CohortError(f"{new_name!r} is the shipped SIMULATED cohort's name: choose another name")
            raise CohortError(f"a cohort {new_name!r} already exists ({target}): choose another name (or rename "
                              f"that cohort first: `hlstudy cohort rename {new_name} OTHER`)")
        check_name_for_real_data(paths, new_name, change.simulated)
        meta = read_cohort_meta(folder / META_FILE)
        write_text_atomic(folder / PENDING_META, replace(meta, name=new_name).to_toml())
        os.rename(folder, target)
        fsync_directory(paths.ratings)
        os.replace(target / PENDING_META, target / META_FILE)
        fsync_directory(target)
    return replace(change, action="renamed", new_name=new_name)
