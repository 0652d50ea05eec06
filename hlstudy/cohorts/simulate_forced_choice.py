"""The project's own simulated forced-choice cohort ("human or robot?"), seeded, flagged SIMULATED.

The paper ran no forced-choice study, so no published number calibrates this one; it exists so
that the forced-choice analysis, its figure and its report section run out of the box.  Each of
``n_raters`` raters answers each of the 104 drawings (the 52 robot trajectories and one human
demonstration per character) once, in a seeded order:

    logit P(judged human) = intercept + robot_effect * [robot] + u[rater] + v[stimulus]

* u[rater] ~ N(0, ``sd_rater``): a rater's bias towards "human";
* v[stimulus]: for a robot drawing ``link_loading`` times the standardised character effect of
  the simulated rating cohort (:func:`hlstudy.cohorts.simulate.character_effects`, the same seed)
  plus N(0, ``sd_stimulus``) noise, so that the characters rated more human-like are judged
  human more often; for a human drawing N(0, ``sd_stimulus``);
* confidence (0-100) rises with how far the answer's probability is from a guess:
  ``40 + 60 |2 p - 1|`` plus N(0, ``sd_confidence``), rounded and kept within 0-100.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.special import expit

from hlstudy.characters import CHAR_IDS
from hlstudy.cohorts.simulate import SIMULATED_FORCED_CHOICE, SimulationParameters, character_effects, rater_ids
from hlstudy.paths import ProjectPaths

__all__ = ["SIMULATED_FORCED_CHOICE", "ForcedChoiceParameters", "simulated_answers", "stimulus_id",
           "write_simulated_forced_choice"]


def stimulus_id(source: str, char_id: str) -> str:
    """The id of one drawing of a forced-choice study (the experiment and the cohorts use it).

    >>> stimulus_id("robot", "A_Uppercase")
    'robot-A_Uppercase'
    """
    return f"{source}-{char_id}"


@dataclass(frozen=True)
class ForcedChoiceParameters:
    """Parameters of the simulated forced-choice cohort (logit scale unless stated)."""

    n_raters: int = 20
    intercept: float = 0.9
    robot_effect: float = -0.6
    sd_rater: float = 0.5
    sd_stimulus: float = 0.35
    link_loading: float = 0.5
    sd_confidence: float = 12.0
    seed: int = 20261224


def simulated_answers(params: ForcedChoiceParameters | None = None) -> pd.DataFrame:
    """A simulated forced-choice cohort's canonical answers: rater, stimulus, char_id, source,
    answer (``human``/``robot``), confidence_raw and confidence (0-100), trial.

    >>> answers = simulated_answers(ForcedChoiceParameters(n_raters=2))
    >>> answers.shape, sorted(answers["source"].unique())
    ((208, 8), ['human', 'robot'])
    """
    params = params or ForcedChoiceParameters()
    rng = np.random.default_rng(params.seed)
    ratings = SimulationParameters()  # the simulated rating cohort's character effects, its own seed
    character = character_effects(ratings.sd_character, np.random.default_rng(ratings.seed))
    character = (character - character.mean()) / character.std()
    stimuli = pd.DataFrame({"source": np.repeat(["robot", "human"], len(CHAR_IDS)),
                            "char_id": np.tile(CHAR_IDS, 2)})
    robot = (stimuli["source"] == "robot").to_numpy()
    v = rng.normal(0.0, params.sd_stimulus, len(stimuli)) + np.where(robot, params.link_loading * np.tile(character, 2),
                                                                     0.0)
    u = rng.normal(0.0, params.sd_rater, params.n_raters)
    eta = params.intercept + params.robot_effect * robot[None, :] + u[:, None] + v[None, :]
    p = expit(eta)
    human = rng.random(p.shape) < p
    chosen = np.where(human, p, 1 - p)
    confidence = np.clip(np.round(40 + 60 * np.abs(2 * chosen - 1) + rng.normal(0, params.sd_confidence, p.shape)),
                         0, 100)
    trials = np.argsort(rng.random(p.shape), axis=1).argsort(axis=1) + 1
    n = len(stimuli)
    return pd.DataFrame({
        "rater": np.repeat(rater_ids(params.n_raters), n),
        "stimulus": np.tile([stimulus_id(s, c) for s, c in zip(stimuli["source"], stimuli["char_id"], strict=True)],
                            params.n_raters),
        "char_id": np.tile(stimuli["char_id"], params.n_raters),
        "source": np.tile(stimuli["source"], params.n_raters),
        "answer": np.where(human, "human", "robot").ravel(),
        "confidence_raw": confidence.ravel(), "confidence": confidence.ravel(),
        "trial": trials.ravel(),
    })


def write_simulated_forced_choice(paths: ProjectPaths, name: str = SIMULATED_FORCED_CHOICE,
                                  params: ForcedChoiceParameters | None = None,
                                  replace_existing: bool = False) -> list[Path]:
    """Write ``ratings/NAME/`` (cohort.toml with ``kind = "forced-choice"``, answers.csv,
    provenance.json) atomically, as ``cohort add`` writes a cohort; every row carries
    ``data = SIMULATED``.

    >>> import tempfile
    >>> project = ProjectPaths.at(tempfile.mkdtemp())
    >>> [p.name for p in write_simulated_forced_choice(project, "demo", ForcedChoiceParameters(n_raters=3))]
    ['answers.csv', 'cohort.toml', 'provenance.json']
    """
    from hlstudy.cohorts.folders import ANSWERS_FILE, FORCED_CHOICE, CohortMeta, write_cohort_files
    from hlstudy.cohorts.forced_choice import CONFIDENCE_LABELS, CONFIDENCE_RANGE, canonical_answers_csv

    params = params or ForcedChoiceParameters()
    settings = ", ".join(f"{k}={v}" for k, v in asdict(params).items())
    meta = CohortMeta(
        name=name, raw_min=CONFIDENCE_RANGE[0], raw_max=CONFIDENCE_RANGE[1], simulated=True, kind=FORCED_CHOICE,
        left_label=CONFIDENCE_LABELS[0], right_label=CONFIDENCE_LABELS[1], lab="hlstudy simulator (no real raters)",
        notes="SIMULATED forced-choice cohort from hlstudy.cohorts.simulate_forced_choice (the paper ran no "
              f"forced-choice study: not calibrated to published numbers); not real data. Parameters: {settings}")
    provenance = {"format_version": 1, "simulated": {"flag": True, "why": "written by hlstudy simulate"},
                  "answers": {"source": "hlstudy.cohorts.simulate_forced_choice", "parameters": asdict(params)}}
    return write_cohort_files(paths, meta, {ANSWERS_FILE: canonical_answers_csv(simulated_answers(params), True)},
                              None, provenance, replace_existing=replace_existing)
