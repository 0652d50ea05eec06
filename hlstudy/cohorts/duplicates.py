"""Data counted twice: a new cohort compared with every cohort already under ``ratings/``.

Two things make a new cohort a copy of an old one:

* the **same source**: the SHA-256 of the export file (of a folder: of its files' sorted
  hashes) equals the one an existing cohort's ``provenance.json`` records;
* the **same ratings**: a rater of the new cohort whose (character, score) pairs, all of
  them and at least :data:`MIN_PROFILE` of them, equal those of a rater of an existing
  cohort, whatever either's id (a re-export renames ``P01`` to ``1``; pseudonyms differ).
  Continuous slider scores over dozens of characters do not coincide by chance.

Rater *ids* that merely recur in another cohort (two labs both calling someone ``P1``) are
not duplicates: they are kept apart as ``cohort/rater`` and only reported.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from hlstudy.cohorts.folders import RATING, cohort_names, load_cohort
from hlstudy.errors import HlstudyError
from hlstudy.paths import ProjectPaths

#: Fewest ratings a rater's profile needs before identical profiles count as one rater twice.
MIN_PROFILE = 5
#: Scores are compared after rounding to this many decimals (0-100 scale; the canonical CSV's precision).
SCORE_DECIMALS = 6


@dataclass(frozen=True)
class Overlap:
    """What a new cohort shares with one existing cohort.

    ``same_source``: the export's hash equals the one recorded there; ``same_raters``:
    (new rater, existing rater) pairs with identical ratings; ``shared_ids``: rater ids
    used in both (not an error on their own).
    """

    cohort: str
    same_source: bool = False
    same_raters: tuple[tuple[str, str], ...] = ()
    shared_ids: tuple[str, ...] = ()

    @property
    def duplicate(self) -> bool:
        """True if the new cohort repeats data of this one."""
        return self.same_source or bool(self.same_raters)

    def describe(self, n_raters: int) -> str:
        """One sentence naming what is shared, e.g. ``the same file (sha256 1a2b3c4d...)``."""
        parts = []
        if self.same_source:
            parts.append("the same export (identical SHA-256)")
        if self.same_raters:
            shown = ", ".join(f"{new} = {old}" if new != old else str(new) for new, old in self.same_raters[:5])
            more = f", ... ({len(self.same_raters)} in all)" if len(self.same_raters) > 5 else ""
            share = "its one rater" if n_raters == 1 else f"{len(self.same_raters)} of {n_raters} raters"
            parts.append(f"identical ratings for {share} ({shown}{more})")
        return f"cohort {self.cohort!r} already holds " + " and ".join(parts)


@dataclass(frozen=True)
class Comparison:
    """The new cohort against every existing one (those it overlaps, in name order)."""

    overlaps: tuple[Overlap, ...] = field(default_factory=tuple)

    @property
    def duplicates(self) -> tuple[Overlap, ...]:
        """The overlaps that repeat data."""
        return tuple(o for o in self.overlaps if o.duplicate)

    @property
    def colliding_ids(self) -> dict[str, list[str]]:
        """``{cohort: [rater ids also used there]}``."""
        return {o.cohort: list(o.shared_ids) for o in self.overlaps if o.shared_ids}


def source_hash(files: list[dict]) -> str:
    """The hash that identifies an export: a file's SHA-256, or for several files the SHA-256
    of their sorted hashes (what ``provenance.json`` records).

    >>> source_hash([{"sha256": "ab"}])
    'ab'
    >>> source_hash([{"sha256": "b"}, {"sha256": "a"}]) == hashlib.sha256(b"ab").hexdigest()
    True
    """
    if len(files) == 1:
        return str(files[0]["sha256"])
    return hashlib.sha256("".join(sorted(str(f["sha256"]) for f in files)).encode()).hexdigest()


def recorded_hashes(provenance: dict) -> set[str]:
    """The source hashes a cohort's provenance records (ratings and questionnaire files)."""
    found = set()
    for part in ("ratings", "questionnaire"):
        section = provenance.get(part) if isinstance(provenance, dict) else None
        source = section.get("source") if isinstance(section, dict) else None
        if not isinstance(source, dict):  # a simulated cohort's source is the simulator's name
            continue
        for key in ("sha256", "sha256_of_sorted_file_hashes"):
            if source.get(key):
                found.add(str(source[key]))
    return found


def rater_profiles(ratings: pd.DataFrame) -> dict[tuple, list[str]]:
    """``{(char_id, rounded score) pairs, sorted: [raters with exactly these]}`` for raters
    with at least :data:`MIN_PROFILE` ratings.

    >>> frame = pd.DataFrame({"rater": ["a"] * 5 + ["b"] * 5, "char_id": list("VWXYZ") * 2,
    ...                       "score": [1.0, 2, 3, 4, 5] * 2})
    >>> list(rater_profiles(frame).values())
    [['a', 'b']]
    """
    raters = ratings["rater"].astype(str).to_numpy()
    chars = ratings["char_id"].astype(str).to_numpy()
    scores = ratings["score"].astype(float).round(SCORE_DECIMALS).to_numpy()
    profiles: dict[tuple, list[str]] = {}
    if np.isnan(scores).any():  # NaN does not sort: the pairs rater by rater
        for rater in pd.unique(raters):
            mine = raters == rater
            if mine.sum() >= MIN_PROFILE:
                key = tuple(sorted(zip(chars[mine].tolist(), scores[mine].tolist(), strict=True)))
                profiles.setdefault(key, []).append(str(rater))
        return profiles
    # One sort of all ratings by (rater in order of appearance, character, score): each rater's
    # pairs come out sorted as sorted() sorts them, without a group-by loop over the raters.
    codes, names = pd.factorize(raters)
    char_names = np.array(sorted(set(chars.tolist())), dtype=object)
    char_codes = np.searchsorted(char_names, chars)
    order = np.lexsort((scores, char_codes, codes))
    counts = np.bincount(codes, minlength=len(names))
    sorted_chars, sorted_scores = char_names[char_codes[order]].tolist(), scores[order].tolist()
    start = 0
    for code, count in enumerate(counts.tolist()):
        if count >= MIN_PROFILE:
            key = tuple(zip(sorted_chars[start:start + count], sorted_scores[start:start + count], strict=True))
            profiles.setdefault(key, []).append(str(names[code]))
        start += count
    return profiles


def compare_with_cohorts(paths: ProjectPaths, name: str, ratings: pd.DataFrame, files: list[dict],
                         codebook: dict | None = None) -> Comparison:
    """Compare a new cohort's ratings (rater, char_id, score) and source files (dicts with
    ``sha256``) with every readable cohort except ``name`` itself (being replaced).

    >>> import tempfile
    >>> compare_with_cohorts(ProjectPaths.at(tempfile.mkdtemp()), "x", pd.DataFrame(
    ...     {"rater": [], "char_id": [], "score": []}), [{"sha256": "0"}]).overlaps
    ()
    """
    new_hash = source_hash(files) if files else ""
    new_profiles = rater_profiles(ratings)
    new_ids = set(ratings["rater"].astype(str).unique())
    overlaps = []
    for other in cohort_names(paths, RATING):
        if other == name:
            continue
        try:
            cohort = load_cohort(paths.ratings / other, codebook)
        except HlstudyError:
            continue  # reported by `cohort list`; not this command's business
        provenance = cohort.provenance
        same_source = bool(new_hash) and new_hash in recorded_hashes(provenance)
        theirs = rater_profiles(cohort.ratings)
        pairs = sorted((new, old) for key, raters in new_profiles.items() for new in raters
                       for old in theirs.get(key, [])[:1])
        shared = sorted(new_ids & set(cohort.ratings["rater"].astype(str).unique()))
        if same_source or pairs or shared:
            overlaps.append(Overlap(other, same_source, tuple(pairs), tuple(shared)))
    return Comparison(tuple(overlaps))


class DuplicateCohortError(HlstudyError):
    """A new cohort that repeats data an existing cohort already holds."""


def refuse_duplicate_data(comparison: Comparison, name: str, n_raters: int) -> None:
    """Raise :class:`DuplicateCohortError` naming the cohort(s) the data are already in.

    >>> refuse_duplicate_data(Comparison((Overlap("lab-c-2027", same_source=True),)), "lab-c-2072", 2)
    Traceback (most recent call last):
    hlstudy.cohorts.duplicates.DuplicateCohortError: cohort 'lab-c-2027' already holds the same export ...
    """
    duplicates = comparison.duplicates
    if not duplicates:
        return
    said = "; ".join(o.describe(n_raters) for o in duplicates)
    raise DuplicateCohortError(
        f"{said}: adding it as {name!r} would count these raters twice in every analysis; nothing was written. "
        f"To add more data to {duplicates[0].cohort!r}, use `hlstudy cohort add ... --name {duplicates[0].cohort} "
        f"--replace` with the complete export; to remove a copy added by mistake, `hlstudy cohort remove NAME`; "
        "for a deliberate re-analysis of the same data, pass --allow-duplicate")
