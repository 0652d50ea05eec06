"""Write the seeded test cohorts of tests/R (then the R scripts beside them write the
reference values).  Run from the repository root:  .venv/bin/python tests/R/make_bounded_data.py

- data_ordbeta.csv: one cohort with the paper's design (21 raters x 52 characters) drawn
  from the ordered beta model, with piles at 0 and 100 as real sliders have (ordbeta.R).
- data_two_cohorts.csv: two cohorts (21 and 15 raters) whose characters differ between the
  cohorts (a character-by-cohort variance), Gaussian scores (char_by_cohort.R)."""

from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.characters import CHARACTERS
from hlstudy.models.ordbeta import simulate_ordered_beta

SEED = 20261215
OUT = Path(__file__).resolve().parent / "data_ordbeta.csv"
TWO_COHORTS = Path(__file__).resolve().parent / "data_two_cohorts.csv"


def main() -> None:
    rng = np.random.default_rng(SEED)
    chars = pd.DataFrame({"character": [c.char_id for c in CHARACTERS], "case": [c.case for c in CHARACTERS]})
    chars["x"] = rng.normal(0, 1, len(chars)).round(4)
    raters = [f"R{i:02d}" for i in range(1, 22)]
    data = chars.merge(pd.DataFrame({"rater": raters}), how="cross")[["rater", "character", "case", "x"]]
    rater_effect = dict(zip(raters, rng.normal(0, 0.7, len(raters)), strict=True))
    char_effect = dict(zip(chars["character"], rng.normal(0, 0.35, len(chars)), strict=True))
    eta = (1.0 + 0.15 * (data["case"] == "Uppercase") + 0.2 * data["x"] + data["rater"].map(rater_effect)
           + data["character"].map(char_effect)).to_numpy()
    y = simulate_ordered_beta(eta, -2.2, 2.2, 4.0, rng)
    data["score"] = (100 * y).round(2)
    data.to_csv(OUT, index=False)
    print(f"{OUT}: {len(data)} ratings, {(data.score == 0).sum()} at 0, {(data.score == 100).sum()} at 100")
    frames = []
    char_effect = dict(zip(chars["character"], rng.normal(0, 5, len(chars)), strict=True))
    for cohort, n_raters, shift in (("lab-a", 21, 0.0), ("lab-b", 15, 4.0)):
        raters = [f"{cohort}/R{i:02d}" for i in range(1, n_raters + 1)]
        part = chars.merge(pd.DataFrame({"rater": raters}), how="cross")[["rater", "character", "case"]]
        part.insert(1, "cohort", cohort)
        within = dict(zip(chars["character"], rng.normal(0, 6, len(chars)), strict=True))
        score = (70 + shift + 2.0 * (part["case"] == "Uppercase") + part["character"].map(char_effect)
                 + part["character"].map(within) + part["rater"].map(dict(zip(raters, rng.normal(0, 12, n_raters),
                                                                              strict=True)))
                 + rng.normal(0, 15, len(part)))
        frames.append(part.assign(score=score.round(2)))
    pd.concat(frames).to_csv(TWO_COHORTS, index=False)
    print(f"{TWO_COHORTS}: {sum(len(f) for f in frames)} ratings")


if __name__ == "__main__":
    main()
