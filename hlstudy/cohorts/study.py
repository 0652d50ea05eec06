"""The cohorts chosen for an analysis, loaded: their ratings, questionnaire answers and
demographics as tidy frames carrying their provenance (:func:`load_study`,
:func:`load_ratings`, :func:`load_questionnaires`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from hlstudy.paths import ProjectPaths
from hlstudy.provenance import Provenance, with_provenance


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

    @property
    def label(self) -> str:
        """``"cohort-a, cohort-b"`` (with SIMULATED in front when any is simulated)."""
        names = ", ".join(self.cohorts)
        return f"SIMULATED: {names}" if self.simulated else names


def load_study(paths: ProjectPaths, cohorts: list[str] | None = None, allow_mixed: bool = False) -> StudyRatings:
    """Ratings and questionnaire answers of the chosen cohorts.

    Default choice (:func:`hlstudy.cohorts.folders.select_cohorts`): every real cohort
    when one exists, else the simulated ones; ``cohorts`` picks; ``allow_mixed``
    combines simulated and real ones.  Every frame carries its provenance
    (:mod:`hlstudy.provenance`: simulated, which cohorts).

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
    provenance = Provenance(simulated=any(c.meta.simulated for c in loaded), cohorts=selection.names)
    frames = [with_provenance(f, provenance) for f in (combine_ratings(loaded), likert, demographics)]
    return StudyRatings(cohorts=selection.names, ratings=frames[0], likert=frames[1], codebook=codebook,
                        simulated=provenance.simulated, demographics=frames[2],
                        without_questionnaire=tuple(c.meta.name for c in loaded if c.responses is None),
                        selection=selection)


def load_ratings(cohorts: list[str] | None = None, *, project: str | Path | ProjectPaths | None = None,
                 allow_mixed: bool = False) -> pd.DataFrame:
    """The human-likeness ratings of a project's cohorts, one row per rating.

    Parameters
    ----------
    cohorts : list of str, optional
        Cohort names (folders under ``ratings/``).  Default: every real cohort when one
        exists, else the simulated one (the project ships a SIMULATED cohort).
    project : path or ProjectPaths, optional
        The project folder (default: found from the current folder, see
        :meth:`hlstudy.paths.ProjectPaths.discover`).
    allow_mixed : bool
        Combine simulated and real cohorts (refused otherwise).

    Returns
    -------
    DataFrame
        ``cohort``, ``rater`` (as the cohort names them), ``char_id`` (ordered categorical,
        registry order), ``letter``, ``case``, ``raw`` (the slider value), ``score``
        (0-100), ``rater_key`` (``cohort/rater``, unique across cohorts), ``simulated``;
        ``trial``, ``timestamp``, ``rt_ms`` when the export had them.
        ``attrs["hlstudy"]`` is the :class:`~hlstudy.provenance.Provenance` (simulated,
        cohorts) that every table and figure made from it shows.

    Examples
    --------
    >>> import hlstudy as hl
    >>> ratings = hl.load_ratings()
    >>> len(ratings), ratings["rater_key"].nunique(), ratings.attrs["hlstudy"].simulated
    (1092, 21, True)
    """
    return load_study(ProjectPaths.of(project), cohorts, allow_mixed).ratings


def load_questionnaires(cohorts: list[str] | None = None, *, project: str | Path | ProjectPaths | None = None,
                        allow_mixed: bool = False, demographics: bool = False) -> pd.DataFrame:
    """The questionnaire answers of a project's cohorts (same choice of cohorts as
    :func:`load_ratings`).

    Parameters
    ----------
    cohorts, project, allow_mixed
        As :func:`load_ratings`.
    demographics : bool
        The demographic items (one row per rater) instead of the Likert answers.

    Returns
    -------
    DataFrame
        Likert answers, one row per (rater, item): ``cohort``, ``rater``, ``item``,
        ``label``, ``table`` (``influencing_factors``: Table III, ``collaboration``: Table
        IV), ``answer`` (1-5, as given) and ``score`` (reversed items turned round).  With
        ``demographics=True``: ``cohort``, ``rater`` and one column per demographic item.

    Examples
    --------
    >>> import hlstudy as hl
    >>> likert = hl.load_questionnaires()
    >>> likert.groupby("label", sort=False)["score"].mean().round(2).head(2).to_dict()
    {'Geometric positioning': 3.71, 'Trajectory sequence': 3.57}
    >>> hl.load_questionnaires(demographics=True)["age"].describe()[["min", "max"]].tolist()
    [22.0, 48.0]
    """
    study = load_study(ProjectPaths.of(project), cohorts, allow_mixed)
    return study.demographics if demographics else study.likert


def model_data(ratings: pd.DataFrame, *, score: str = "score", rater: str = "rater_key",
               character: str = "char_id") -> pd.DataFrame:
    """The ratings as a formula sees them: ``score``, ``rater`` (unique across cohorts: the rater
    key), ``character`` (the character id, as text), beside case, cohort, letter, trial and any
    covariates; the provenance kept.

    ``score``, ``rater``, ``character``: the columns of ``ratings`` that take those names.

    >>> r = pd.DataFrame({"rater": ["R01"], "rater_key": ["lab/R01"], "char_id": ["A_Uppercase"], "score": [50.0]})
    >>> model_data(r).to_dict("records")
    [{'rater': 'lab/R01', 'character': 'A_Uppercase', 'score': 50.0}]
    """
    from hlstudy.errors import HlstudyError

    wanted = {score: "score", rater: "rater", character: "character"}
    missing = [c for c in wanted if c not in ratings.columns]
    if missing:
        raise HlstudyError(f"no column {', '.join(map(repr, missing))} in the ratings "
                           f"(columns: {', '.join(map(str, ratings.columns))})")
    # the per-cohort rater id and the simulated flag give way to the formula's names
    drop = [c for c in ("rater", "character", "score", "simulated") if c in ratings.columns and c not in wanted]
    out = ratings.drop(columns=drop).rename(columns=wanted)
    out["character"] = out["character"].astype(str)
    out.attrs = dict(ratings.attrs)
    return out


def likert_answers(study: StudyRatings, table: str | None = None) -> pd.DataFrame:
    """The cohorts' Likert answers as a formula sees them: ``answer``, ``item`` (an ordered factor
    in the codebook's order), ``table``, ``cohort`` and ``rater`` (unique across cohorts);
    ``table``: one questionnaire table's items only (``influencing_factors``, ``collaboration``).

    >>> answers = likert_answers(load_study(ProjectPaths.discover()), "collaboration")
    >>> list(answers.columns), answers["item"].cat.categories[:2].tolist()
    (['answer', 'item', 'table', 'cohort', 'rater'], ['q_prefer_humanlike', 'q_predictability'])
    """
    answers = study.likert
    if table is not None:
        answers = answers[answers["table"] == table]
    order = [c for c, item in (study.codebook or {}).items() if item.kind == "likert"] or \
        list(dict.fromkeys(answers["item"]))
    present = [i for i in order if i in set(answers["item"])]
    out = pd.DataFrame({"answer": answers["score"].to_numpy(),
                        "item": pd.Categorical(answers["item"], categories=present),
                        "table": answers["table"].to_numpy(), "cohort": answers["cohort"].astype(str).to_numpy(),
                        "rater": (answers["cohort"].astype(str) + "/" + answers["rater"].astype(str)).to_numpy()})
    out.attrs = dict(answers.attrs)
    return out
