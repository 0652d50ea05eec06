"""Inter-rater reliability of the human-likeness ratings: ICC(2,1) and ICC(2,k)."""

from __future__ import annotations

import pandas as pd


def rater_icc(ratings: pd.DataFrame, rater: str = "rater_key") -> dict[str, dict]:
    """Two-way random-effects, absolute-agreement ICCs (Shrout & Fleiss 1979 ICC(2,1), ICC(2,k);
    pingouin's ``ICC(A,1)``, ``ICC(A,k)``) with 95 % CI, via pingouin.

    Characters are the targets, raters the judges; only raters and characters with complete
    data enter (pingouin's ``nan_policy="omit"``).  pingouin matches R's ``psych::ICC`` point
    estimates; its CIs are rounded to 2 decimals.

    >>> rater_icc(study.ratings)["ICC2_1"]["value"]  # doctest: +SKIP
    0.09...
    """
    import pingouin as pg

    frame = ratings.assign(char_id=ratings["char_id"].astype(str))
    icc = pg.intraclass_corr(data=frame, targets="char_id", raters=rater, ratings="score",
                             nan_policy="omit").set_index("Type")
    return {name: {"value": float(icc.loc[key, "ICC"]), "ci95": [float(v) for v in icc.loc[key, "CI95"]]}
            for name, key in (("ICC2_1", "ICC(A,1)"), ("ICC2_k", "ICC(A,k)"))}
