"""The learner run for one character, and for many in worker processes: choose the
demonstrations (:func:`choose_demonstrations`), fit and regress each stroke
(:func:`learn_stroke`), assemble the 100 Hz trajectory (:func:`learn_character`,
:func:`learn_characters`).  The stages themselves live in the sibling modules (see
:mod:`hlstudy.learning`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial

import numpy as np
import pandas as pd
from scipy.interpolate import CubicSpline

from hlstudy.characters import CHAR_IDS, char_id_categorical, get_character, parse_character
from hlstudy.learning.export import StrokeRegression, assemble_trajectory, trajectory_csv
from hlstudy.learning.gmr import N_COMPONENTS, Mixture, fit_mixture, regress
from hlstudy.learning.preprocess import N_SAMPLES, ResampledDemonstration, resample_character
from hlstudy.learning.selection import N_SELECTED, N_TRAINING, select_typical, stroke_bounds, training_set
from hlstudy.parallel import map_in_order
from hlstudy.results import Result

GMR_POINTS = 500
STEP_S = 0.01  # the GMM's input: t = (1..L) * 0.01 within a stroke


@dataclass(frozen=True)
class LearnerConfig:
    """The learner's choices (defaults: the paper's, with a deterministic EM start)."""

    n_samples: int = N_SAMPLES
    n_selected: int = N_SELECTED
    n_training: int = N_TRAINING
    n_components: int = N_COMPONENTS
    gmr_points: int = GMR_POINTS
    init: str = "time"
    seed: int = 0
    clock: str = "authors"  # or "joined": see hlstudy.learning.preprocess


def _key(d: ResampledDemonstration) -> tuple[int, int]:
    return d.participant, d.repetition


@dataclass(frozen=True, repr=False)
class DemonstrationChoice(Result):
    """Which demonstrations the learner takes for one character: the ``selected`` most typical
    ones and the ``training`` ones (as (participant, repetition)), their mean duration (s)
    and the stroke count; ``*_demos`` hold the resampled demonstrations themselves."""

    char_id: str
    selected: list[tuple[int, int]]
    avg_duration_s: float
    n_strokes: int
    training: list[tuple[int, int]]
    selected_demos: list[ResampledDemonstration] = field(repr=False, default_factory=list)
    training_demos: list[ResampledDemonstration] = field(repr=False, default_factory=list)

    def to_dict(self) -> dict:
        """The ``hlstudy learn --json`` object.

        >>> DemonstrationChoice("A_Uppercase", [(1, 2)], 2.5, 1, [(1, 2)]).to_dict()["selected"]
        [[1, 2]]
        """
        return {"char_id": self.char_id, "selected": [list(k) for k in self.selected],
                "avg_duration_s": self.avg_duration_s, "n_strokes": self.n_strokes,
                "training": [list(k) for k in self.training]}


@dataclass(frozen=True, repr=False)
class LearnedCharacter(Result):
    """What the learner chose and produced for one character."""

    char_id: str
    selected: list[tuple[int, int]]
    avg_duration_s: float
    n_strokes: int
    training: list[tuple[int, int]]
    training_demos: list[ResampledDemonstration] = field(repr=False)
    trajectory: pd.DataFrame = field(repr=False)
    mixtures: list[Mixture] = field(repr=False)

    def to_dict(self) -> dict:
        """What the learner chose (as :meth:`DemonstrationChoice.to_dict`) and each stroke's EM
        convergence (``em``)."""
        choice = DemonstrationChoice(self.char_id, self.selected, self.avg_duration_s, self.n_strokes, self.training)
        return {**choice.to_dict(), "em": self.em_report()}

    def em_report(self) -> list[dict]:
        """EM iterations and convergence of each stroke's mixture."""
        return [{"stroke": i, "n_iter": m.n_iter, "converged": m.converged} for i, m in enumerate(self.mixtures)]

    def published_csv(self) -> str:
        """The trajectory in the published ``RL_<id>.csv`` format (10 ms rows)."""
        return trajectory_csv(self.char_id, self.trajectory)

    def tidy_trajectory(self) -> pd.DataFrame:
        """The trajectory as the generated loader's tidy frame (plus the GMR SD columns)."""
        c = get_character(self.char_id)
        out = self.trajectory.copy()
        out.insert(0, "sample", np.arange(len(out)))
        out.insert(0, "case", c.case)
        out.insert(0, "letter", c.letter)
        out.insert(0, "char_id", char_id_categorical([self.char_id] * len(out)))
        return out

    def training_frame(self) -> pd.DataFrame:
        """The training demonstrations as tidy rows (time = t_norm x average duration), for figures."""
        rows = [pd.DataFrame({"char_id": self.char_id, "participant": d.participant, "repetition": d.repetition,
                              "x_mm": d.pos[:, 0], "y_mm": d.pos[:, 1], "force_n": d.pos[:, 2],
                              "t_s": d.pos[:, 3] * self.avg_duration_s}) for d in self.training_demos]
        return pd.concat(rows, ignore_index=True)


def choose_demonstrations(demonstrations: pd.DataFrame, config: LearnerConfig = LearnerConfig()
                          ) -> DemonstrationChoice:
    """The selected demonstrations of one character, their mean duration (s), the training
    demonstrations and the stroke count.

    >>> import hlstudy as hl
    >>> choice = choose_demonstrations(hl.load_demonstrations(characters=["E_Uppercase"]))
    >>> len(choice.selected), round(choice.avg_duration_s, 3), len(choice.training), choice.n_strokes
    (21, 4.538, 10, 3)
    """
    demos = resample_character(demonstrations, config.clock)
    selected, avg_duration = select_typical(demos, config.n_selected)
    training, n_strokes = training_set(selected, config.n_training)
    char_id = str(demonstrations["char_id"].astype(str).iloc[0]) if len(demonstrations) else ""
    return DemonstrationChoice(char_id, [_key(d) for d in selected], avg_duration, n_strokes,
                               [_key(d) for d in training], list(selected), list(training))


def _resample_rows(values: np.ndarray, length: int) -> np.ndarray:
    """Not-a-knot cubic spline from N to ``length`` equally spaced samples (MATLAB ``spline``)."""
    n = len(values)
    if n == length:
        return values
    old, new = np.linspace(0, 1, n), np.linspace(0, 1, length)
    if n < 4:  # too few knots for not-a-knot: a polynomial through all points, as MATLAB does
        return np.column_stack([np.polyval(np.polyfit(old, values[:, j], n - 1), new) for j in range(values.shape[1])])
    return CubicSpline(old, values, axis=0, bc_type="not-a-knot")(new)


def learn_stroke(training: list[ResampledDemonstration], stroke: int, config: LearnerConfig
                 ) -> tuple[StrokeRegression, Mixture]:
    """Fit the mixture of one stroke on the training demonstrations and regress it on t."""
    bounds = [stroke_bounds(d.pos)[stroke] for d in training]
    length = int(np.floor(np.mean([b - a + 1 for a, b in bounds]) + 0.5))
    t = np.arange(1, length + 1) * STEP_S
    data = np.vstack([np.column_stack([t, _resample_rows(d.pos[a:b + 1], length)])
                      for d, (a, b) in zip(training, bounds, strict=True)])
    mixture = fit_mixture(data, config.n_components, config.init, config.seed)
    query = np.linspace(data[:, 0].min(), data[:, 0].max(), config.gmr_points)
    mean, cov = regress(mixture, query)
    sd = np.sqrt(np.clip(np.diagonal(cov, axis1=1, axis2=2)[:, :3], 0.0, None))
    return StrokeRegression(mean, sd), mixture


def learn_character(demonstrations: pd.DataFrame, *, config: LearnerConfig = LearnerConfig()) -> LearnedCharacter:
    """Run the whole GMM+GMR learner on one character's demonstrations.

    Parameters
    ----------
    demonstrations : DataFrame
        The tidy demonstrations of one character (:func:`hlstudy.load_demonstrations`).
    config : LearnerConfig
        The learner's choices (default: the paper's, deterministic EM start).

    Returns
    -------
    LearnedCharacter
        ``.selected`` and ``.training`` (participant, repetition), ``.n_strokes``,
        ``.avg_duration_s``, ``.trajectory`` (the 100 Hz output: t_s, x_mm, y_mm,
        force_n, contact and the GMR SDs), ``.tidy_trajectory()`` and ``.training_frame()``.

    Notes
    -----
    The paper's pipeline and the authors' MATLAB code (module docstring): 21 most typical
    demonstrations, 10 for training with the modal stroke count, a K = 20 mixture per
    stroke on ``[t, x, y, force, t_norm]``, regression on t, a 10 ms trajectory.

    References
    ----------
    Calinon (2016), Intell Serv Robot 9(1): GMM/GMR for robot learning from demonstration.

    Examples
    --------
    >>> import hlstudy as hl
    >>> learned = hl.learn_character(hl.load_demonstrations(characters=["E_Uppercase"]))
    >>> learned.n_strokes, len(learned.training), round(float(learned.trajectory["contact"].mean()), 2)
    (3, 10, 0.73)
    """
    from hlstudy.parallel import blas_threads

    char_ids = demonstrations["char_id"].astype(str).unique()
    if len(char_ids) != 1:
        raise ValueError(f"learn_character needs the demonstrations of one character, got {list(char_ids)}")
    # The mixtures' matrices are 5 x 5: BLAS threads only contend (12x slower on 2 cores),
    # wherever the learner runs (a worker, the serial path, a figure).
    with blas_threads(1):
        choice = choose_demonstrations(demonstrations, config)
        regressions, mixtures = zip(*(learn_stroke(choice.training_demos, s, config)
                                      for s in range(choice.n_strokes)), strict=True)
    trajectory = assemble_trajectory(list(regressions), choice.avg_duration_s)
    return LearnedCharacter(str(char_ids[0]), choice.selected, choice.avg_duration_s, choice.n_strokes,
                            choice.training, choice.training_demos, trajectory, list(mixtures))


def learn_characters(demonstrations: pd.DataFrame, characters: list[str] | None = None, *,
                     config: LearnerConfig = LearnerConfig(), progress: bool = False,
                     jobs: int = 1) -> list[LearnedCharacter]:
    """Learn each character of a demonstrations frame (default: every character in it).

    ``jobs > 1`` learns characters in that many worker processes; the result does not
    depend on it (every step is deterministic for a given config).

    >>> import hlstudy as hl
    >>> [item.char_id for item in learn_characters(hl.load_demonstrations(characters=["C_Lowercase"]))]
    ['C_Lowercase']
    """
    present = [str(c) for c in demonstrations["char_id"].astype(str).unique()]
    wanted = [parse_character(c) for c in characters] if characters is not None else \
        [c for c in CHAR_IDS if c in present]
    missing = [c for c in wanted if c not in present]
    if missing:
        raise ValueError(f"no demonstrations of {', '.join(missing)}")
    groups = dict(tuple(demonstrations.groupby(demonstrations["char_id"].astype(str), sort=False)))
    frames = [groups[c] for c in wanted]
    return map_in_order(partial(learn_character, config=config), frames, jobs, "learn" if progress else None)
