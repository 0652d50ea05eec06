"""Seeded ratings with the study's design and by-rater case slopes, for the lmer benchmarks:
``n_raters`` x 52 characters, rater intercepts (SD 12.6) and case slopes (SD 4, correlation
-0.3), character intercepts (SD 4.9), residual SD 18, 5 % of the cells missing at random."""

from __future__ import annotations

import numpy as np
import pandas as pd

from hlstudy.characters import CHARACTERS


def slope_ratings(n_raters: int, missing: float = 0.05, seed: int = 1) -> pd.DataFrame:
    """Columns rater, character, case, score; one row per rating (about 52 x ``n_raters``)."""
    rng = np.random.default_rng(seed)
    chars = np.array([c.char_id for c in CHARACTERS])
    upper = np.array([c.case == "Uppercase" for c in CHARACTERS])
    r, c = np.repeat(np.arange(n_raters), 52), np.tile(np.arange(52), n_raters)
    cov = np.array([[12.6**2, -0.3 * 12.6 * 4], [-0.3 * 12.6 * 4, 4.0**2]])
    rater = rng.multivariate_normal([0, 0], cov, n_raters)
    u = upper[c].astype(float)
    score = 71 + u + rater[r, 0] + rater[r, 1] * u + rng.normal(0, 4.9, 52)[c] + rng.normal(0, 18, len(r))
    frame = pd.DataFrame({"rater": np.char.add("R", r.astype(str)), "character": chars[c],
                          "case": np.where(u > 0, "Uppercase", "Lowercase"), "score": score.round(2)})
    return frame.loc[rng.random(len(frame)) >= missing].reset_index(drop=True)
