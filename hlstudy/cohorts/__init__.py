"""Rater cohorts: rating exports (:mod:`~hlstudy.cohorts.formats`), personal data
(:mod:`~hlstudy.cohorts.personal`), cohort folders (:mod:`~hlstudy.cohorts.folders`,
:mod:`~hlstudy.cohorts.intake`), normalisation, the simulator, descriptive results and
questionnaires."""

from __future__ import annotations

from dataclasses import dataclass, field

import pandas as pd

from hlstudy.paths import ProjectPaths


@dataclass(frozen=True)
class StudyRatings:
    """The ratings and questionnaire answers of the cohorts chosen for an analysis.

    ``ratings``: one row per rating (cohort, rater, rater_key = cohort/rater, char_id,
    letter, case, raw, score, simulated).  ``likert``: one row per (rater, Likert item).
    ``demographics``: one row per rater who answered the questionnaire (cohort, rater,
    the codebook's demographic items).  ``without_questionnaire``: chosen cohorts that
    have none.  ``selection``: which cohorts were left out and why.
    """

    cohorts: tuple[str, ...]
    ratings: pd.DataFrame
    likert: pd.DataFrame
    codebook: dict
    simulated: bool
    demographics: pd.DataFrame = field(default_factory=pd.DataFrame)
    without_questionnaire: tuple[str, ...] = ()
    selection: object | None = None  # hlstudy.cohorts.folders.CohortSelection

    def questionnaire_summary(self) -> dict | None:
        """:func:`hlstudy.cohorts.describe.describe_questionnaire` of the Likert answers (None if there are none)."""
        from hlstudy.cohorts.describe import describe_questionnaire

        return describe_questionnaire(self.likert, self.codebook) if len(self.likert) else None

    @property
    def label(self) -> str:
        """``"cohort-a, cohort-b"`` (with SIMULATED in front when any is simulated)."""
        names = ", ".join(self.cohorts)
        return f"SIMULATED: {names}" if self.simulated else names


def load_study(paths: ProjectPaths, cohorts: list[str] | None = None, allow_mixed: bool = False) -> StudyRatings:
    """Ratings and questionnaire answers of the chosen cohorts.

    Default choice (:func:`hlstudy.cohorts.folders.select_cohorts`): every real cohort
    when one exists, else the simulated ones; ``cohorts`` picks; ``allow_mixed``
    combines simulated and real ones.

    >>> study = load_study(ProjectPaths.discover())
    >>> study.cohorts, study.simulated, len(study.ratings), len(study.likert)
    (('simulated-paper',), True, 1092, 168)
    """
    from hlstudy.cohorts.folders import combine_ratings, load_cohorts, select_cohorts
    from hlstudy.cohorts.questionnaires import read_codebook

    selection = select_cohorts(paths, cohorts, allow_mixed)
    loaded = load_cohorts(paths, selection=selection)
    codebook = read_codebook(paths.codebook) if paths.codebook.is_file() else {}
    with_answers = [c for c in loaded if c.responses is not None]
    likert_columns = ["cohort", "rater", "item", "label", "table", "answer", "score"]
    likert = (pd.concat([c.responses.likert for c in with_answers], ignore_index=True) if with_answers
              else pd.DataFrame(columns=likert_columns))
    demographics = (pd.concat([c.responses.other for c in with_answers], ignore_index=True) if with_answers
                    else pd.DataFrame(columns=["cohort", "rater"]))
    return StudyRatings(cohorts=selection.names, ratings=combine_ratings(loaded), likert=likert, codebook=codebook,
                        simulated=any(c.meta.simulated for c in loaded), demographics=demographics,
                        without_questionnaire=tuple(c.meta.name for c in loaded if c.responses is None),
                        selection=selection)
