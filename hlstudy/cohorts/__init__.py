"""Rater cohorts, one module per job:

- :mod:`~hlstudy.cohorts.formats`: reading the rating exports of each platform;
- :mod:`~hlstudy.cohorts.personal`: finding personal data (names, e-mail, ids, ...);
- :mod:`~hlstudy.cohorts.intake`: ``cohort add``'s checks and its report;
- :mod:`~hlstudy.cohorts.folders`: the storage of cohort folders (``ratings/NAME/``), their
  choice and loading;
- :mod:`~hlstudy.cohorts.study`: the chosen cohorts as tidy frames (:func:`load_study`);
- :mod:`~hlstudy.cohorts.normalise`, :mod:`~hlstudy.cohorts.questionnaires`: the slider's
  scale and the questionnaire codebook;
- :mod:`~hlstudy.cohorts.simulate`: the seeded simulator of the shipped SIMULATED cohort.

Their statistics are analyses (:mod:`hlstudy.analyses.describe`).
"""

from hlstudy.cohorts.study import StudyRatings, load_questionnaires, load_ratings, load_study

__all__ = ["StudyRatings", "load_questionnaires", "load_ratings", "load_study"]
