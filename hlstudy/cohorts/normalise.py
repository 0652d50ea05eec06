"""Mapping raw slider values to the 0-100 human-likeness score.

score = 100 * (raw - min) / (max - min), with the cohort's own slider range: 0 is the
slider's left end ("original font"), 100 its right end ("human writing"), 50 the neutral
midpoint.  A value outside the range is an error unless the caller asks to clip.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hlstudy.display import counted
from hlstudy.errors import plain
from hlstudy.scale import SCORE_MAX, SCORE_MIN

#: The slider's end labels in the paper's rating study (left, right).
SLIDER_LABELS = ("original font", "human writing")


class SliderRangeError(ValueError):
    """Raw values outside the slider range; ``positions`` are their 0-based indices."""

    def __init__(self, message: str, positions: np.ndarray) -> None:
        super().__init__(message)
        self.positions = positions


@dataclass(frozen=True)
class NormalisedScores:
    """Scores (0-100, NaN where raw was NaN) and how many raw values were clipped."""

    scores: np.ndarray
    n_clipped: int


def normalise_slider(raw: np.ndarray | list[float], raw_min: float, raw_max: float,
                     clip: bool = False) -> NormalisedScores:
    """Linear map of raw slider values onto 0-100 (NaN stays NaN).

    >>> normalise_slider([0.0, 0.5, 1.0], 0, 1).scores.tolist()
    [0.0, 50.0, 100.0]
    >>> normalise_slider([-5, 105], 0, 100, clip=True).n_clipped
    2
    """
    if not (np.isfinite(raw_min) and np.isfinite(raw_max)) or raw_max <= raw_min:
        raise ValueError(f"slider range must have min < max, got [{raw_min}, {raw_max}]")
    values = np.asarray(raw, dtype=float)
    outside = np.flatnonzero((values < raw_min) | (values > raw_max))
    if outside.size and not clip:
        raise SliderRangeError(
            f"{counted(outside.size, 'value')} outside the slider range [{raw_min}, {raw_max}], first "
            f"{plain(values[outside[0]])}; pass clip to clip them to the range", outside)
    clipped = np.clip(values, raw_min, raw_max)
    # Multiply first: (raw - min) * 100 is exact for whole slider steps, so one correctly
    # rounded division gives the score nearest to its true value (a 0-100 slider's 57 stays
    # 57, not 57.00000000000001); the clip keeps a rounding ulp from leaving [0, 100].
    scores = np.clip((clipped - raw_min) * SCORE_MAX / (raw_max - raw_min), SCORE_MIN, SCORE_MAX)
    return NormalisedScores(scores=scores, n_clipped=int(outside.size))
