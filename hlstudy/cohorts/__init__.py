"""Rater cohorts: rating formats, cohort folders, normalisation, simulator, descriptives,
questionnaires."""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

from hlstudy.paths import ProjectPaths


@dataclass(frozen=True)
class StudyRatings:
    """The ratings and questionnaire answers of the cohorts chosen for an analysis."""

    cohorts: tuple[str, ...]
    ratings: pd.DataFrame
    likert: pd.DataFrame
    codebook: dict
    simulated: bool

    def questionnaire_summary(self) -> dict | None:
        """:func:`hlstudy.cohorts.describe.describe_questionnaire` of the Likert answers (None if there are none)."""
        from hlstudy.cohorts.describe import describe_questionnaire

        return describe_questionnaire(self.likert, self.codebook) if len(self.likert) else None

    @property
    def label(self) -> str:
        """``"cohort-a, cohort-b"`` (with SIMULATED in front when any is simulated)."""
        names = ", ".join(self.cohorts)
        return f"SIMULATED: {names}" if self.simulated else names


def load_study(paths: ProjectPaths, cohorts: list[str] | None = None,
               allow_mixed: bool = False) -> StudyRatings:
    """Ratings (with ``rater_key``) and Likert answers of the chosen cohorts (default: all).

    >>> load_study(ProjectPaths.at(".")).simulated  # doctest: +SKIP
    True
    """
    from hlstudy.cohorts.folders import combine_ratings, load_cohorts
    from hlstudy.cohorts.questionnaires import load_questionnaires, read_codebook

    loaded = load_cohorts(paths, cohorts, allow_mixed=allow_mixed)
    names = [c.meta.name for c in loaded]
    codebook_path = paths.questionnaires / "codebook.toml"
    codebook = read_codebook(codebook_path) if codebook_path.is_file() else {}
    likert = load_questionnaires(paths.questionnaires, names, codebook) if codebook else pd.DataFrame()
    return StudyRatings(cohorts=tuple(names), ratings=combine_ratings(loaded), likert=likert,
                        codebook=codebook, simulated=any(c.meta.simulated for c in loaded))
