"""Write the seeded study-design cohorts of tests/R for lmer.R (then ``Rscript tests/R/lmer.R``
writes the reference values).  Run from the repository root:
``.venv/bin/python tests/R/make_lmer_data.py``

- data_slopes.csv: 30 raters x 52 characters, by-rater intercepts and case slopes (correlated),
  character intercepts, a numeric character feature and a three-level one (kind); 8 % of the cells missing at random
  and 5 scores left empty (NA), as real cohorts have them.
- data_singular.csv: 12 raters x 52 characters with no rater variance at all: the fit of
  ``(1 | rater)`` is on its boundary (lme4: "boundary (singular) fit").
"""

from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.characters import CHARACTERS

SEED = 20261218
HERE = Path(__file__).resolve().parent


def _design(rng: np.random.Generator, n_raters: int) -> pd.DataFrame:
    chars = pd.DataFrame({"character": [c.char_id for c in CHARACTERS], "case": [c.case for c in CHARACTERS]})
    chars["feat"] = rng.normal(0, 1, len(chars)).round(4)
    raters = pd.DataFrame({"rater": [f"R{i:02d}" for i in range(1, n_raters + 1)]})
    return raters.merge(chars, how="cross")


def main() -> None:
    rng = np.random.default_rng(SEED)
    data = _design(rng, 30)
    cov = np.array([[9.0 ** 2, 0.4 * 9.0 * 5.0], [0.4 * 9.0 * 5.0, 5.0 ** 2]])
    rater = rng.multivariate_normal([0, 0], cov, 30)
    char = rng.normal(0, 6.0, 52)
    r = data["rater"].str[1:].astype(int).to_numpy() - 1
    c = np.tile(np.arange(52), 30)
    upper = (data["case"] == "Uppercase").to_numpy(float)
    data["score"] = (70 + 2.0 * upper + 3.0 * data["feat"] + rater[r, 0] + rater[r, 1] * upper + char[c]
                     + rng.normal(0, 15.0, len(data))).round(3)
    data = data.loc[rng.random(len(data)) > 0.08].reset_index(drop=True)
    data.loc[rng.choice(len(data), 5, replace=False), "score"] = np.nan
    # a three-level character factor for the F tests (its own generator: the columns above stay as they were)
    kinds = dict(zip(sorted(data["character"].unique()),
                     np.random.default_rng(SEED + 1).choice(["loop", "line", "mixed"], 52), strict=True))
    data["kind"] = data["character"].map(kinds)
    data[["rater", "character", "case", "feat", "kind", "score"]].to_csv(HERE / "data_slopes.csv", index=False)

    data = _design(rng, 12)
    char = rng.normal(0, 6.0, 52)
    c = np.tile(np.arange(52), 12)
    data["score"] = (70 + 1.5 * (data["case"] == "Uppercase") + char[c] + rng.normal(0, 15.0, len(data))).round(3)
    data[["rater", "character", "case", "score"]].to_csv(HERE / "data_singular.csv", index=False)


if __name__ == "__main__":
    main()
