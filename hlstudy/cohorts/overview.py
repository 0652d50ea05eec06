"""``cohort list``: every cohort of the project, of either kind, with its counts (and the folders
that cannot be read, by name and why)."""

from __future__ import annotations

import pandas as pd

from hlstudy.cohorts.folders import FORCED_CHOICE, load_cohort, scan_cohorts
from hlstudy.cohorts.forced_choice import load_forced_choice_cohort
from hlstudy.cohorts.questionnaires import read_codebook
from hlstudy.errors import HlstudyError
from hlstudy.paths import ProjectPaths


def cohort_overview(paths: ProjectPaths) -> tuple[pd.DataFrame, list[str]]:
    """``cohort list``: one row per readable cohort (``kind``, counts of raters, characters, ratings
    or answers, missing cells), and one line per folder that is not.

    A folder whose files fail validation is listed among the problems, not fatal.

    >>> overview, problems = cohort_overview(ProjectPaths.discover())
    >>> overview[["cohort", "kind", "raters"]].values.tolist(), problems
    ([['simulated-forced-choice', 'forced-choice', 20], ['simulated-paper', 'rating', 21]], [])
    """
    codebook = read_codebook(paths.codebook) if paths.codebook.is_file() else {}
    rows, problems = [], []
    for entry in scan_cohorts(paths):
        if entry.meta is None:
            problems.append(f"ratings/{entry.name}: {entry.problem}")
            continue
        try:
            if entry.meta.kind == FORCED_CHOICE:
                choice = load_forced_choice_cohort(paths.ratings / entry.name, codebook)
                counts = {"raters": choice.n_raters, "characters": int(choice.answers["char_id"].nunique()),
                          "ratings": 0, "answers": len(choice.answers), "missing": choice.n_missing}
                cohort = choice
            else:
                cohort = load_cohort(paths.ratings / entry.name, codebook)
                counts = {"raters": cohort.n_raters, "characters": int(cohort.ratings["char_id"].nunique()),
                          "ratings": len(cohort.ratings), "answers": 0, "missing": cohort.n_missing}
        except HlstudyError as exc:
            problems.append(f"ratings/{entry.name}: {exc}")
            continue
        rows.append({"cohort": entry.name, "kind": entry.meta.kind, "simulated": cohort.meta.simulated, **counts,
                     "questionnaire": cohort.responses is not None, "lab": cohort.meta.lab, "date": cohort.meta.date})
    columns = ["cohort", "kind", "simulated", "raters", "characters", "ratings", "answers", "missing", "questionnaire",
               "lab", "date"]
    return pd.DataFrame(rows, columns=columns), problems
