"""The human-likeness score's scale: one place for its ends and its neutral point.

Scores run from 0 ("original font", robotic) to 100 ("human writing"); the paper counts
ratings strictly above the neutral 50 as judged human-like.  Every module that needs the
scale takes it from here.
"""

from __future__ import annotations

import numpy as np

#: The score's ends (points).
SCORE_MIN: float = 0.0
SCORE_MAX: float = 100.0
SCORE_BOUNDS: tuple[float, float] = (SCORE_MIN, SCORE_MAX)
#: The middle of the slider (points): above it a rating leans towards "human writing".
NEUTRAL_SCORE: float = 50.0


def within_score_scale(scores: object, bounds: tuple[float, float] = SCORE_BOUNDS) -> bool:
    """True if every (non-missing) score lies within ``bounds`` (points, default 0-100).

    Models defined on the bounded scale (the logit squeeze, the ordered beta model) need it.

    >>> within_score_scale([0.0, 55.5, 100.0]), within_score_scale([-1.0, 50.0])
    (True, False)
    """
    values = np.asarray(scores, dtype=float)
    values = values[~np.isnan(values)]
    return bool(values.size == 0 or (values.min() >= bounds[0] and values.max() <= bounds[1]))
