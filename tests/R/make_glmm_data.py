"""Write the seeded cohort of tests/R/ordbeta_slopes.R (then that R script writes the reference
values).  Run from the repository root:  .venv/bin/python tests/R/make_glmm_data.py

- data_ordbeta_slopes.csv: 40 raters x 52 characters drawn from the ordered beta model with a
  by-rater random slope of a character covariate x correlated with the rater's intercept, and
  piles at 0 and 100 (both cutpoints identified); 6 scores missing (NA)."""

from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.characters import CHARACTERS
from hlstudy.models.ordbeta import simulate_ordered_beta

SEED = 20261219
OUT = Path(__file__).resolve().parent / "data_ordbeta_slopes.csv"
ORDINAL_DATA = Path(__file__).resolve().parent / "ordinal_data"


def wine() -> pd.DataFrame:
    """ordinal's ``wine`` as clmm.R reads it: ``rating`` ordered 1-5, judge and bottle as text."""
    d = pd.read_csv(ORDINAL_DATA / "wine.csv", dtype={"judge": str, "bottle": str})
    d["rating"] = pd.Categorical(d["rating"], categories=[1, 2, 3, 4, 5], ordered=True)
    return d


def soup() -> pd.DataFrame:
    """ordinal's ``soup`` as clmm.R reads it: ``SURENESS`` ordered 1-6, ids as text."""
    d = pd.read_csv(ORDINAL_DATA / "soup.csv", dtype={"RESP": str, "PRODID": str, "DAY": str})
    d["SURENESS"] = pd.Categorical(d["SURENESS"], categories=[1, 2, 3, 4, 5, 6], ordered=True)
    return d


def slope_cohort(n_raters: int, seed: int = SEED) -> pd.DataFrame:
    """``n_raters`` x 52 scores: eta = 0.9 + 0.2 uppercase + 0.25 x + a_r + b_r x + c_char,
    (a, b) ~ N(0, [[0.6^2, .3 .6 .4], [., 0.4^2]]), c ~ N(0, 0.3^2), phi 6, cutpoints -2.2, 2.0."""
    rng = np.random.default_rng(seed)
    chars = pd.DataFrame({"character": [c.char_id for c in CHARACTERS], "case": [c.case for c in CHARACTERS]})
    chars["x"] = rng.normal(0, 1, len(chars)).round(4)
    raters = [f"R{i:04d}" for i in range(1, n_raters + 1)]
    data = chars.merge(pd.DataFrame({"rater": raters}), how="cross")[["rater", "character", "case", "x"]]
    cov = np.array([[0.6 ** 2, 0.3 * 0.6 * 0.4], [0.3 * 0.6 * 0.4, 0.4 ** 2]])
    effects = rng.multivariate_normal([0.0, 0.0], cov, n_raters)
    a = dict(zip(raters, effects[:, 0], strict=True))
    b = dict(zip(raters, effects[:, 1], strict=True))
    c = dict(zip(chars["character"], rng.normal(0, 0.3, len(chars)), strict=True))
    eta = (0.9 + 0.2 * (data["case"] == "Uppercase") + 0.25 * data["x"] + data["rater"].map(a)
           + data["rater"].map(b) * data["x"] + data["character"].map(c)).to_numpy()
    data["score"] = (100 * simulate_ordered_beta(eta, -2.2, 2.0, 6.0, rng)).round(2)
    return data


def main() -> None:
    data = slope_cohort(40)
    data.loc[np.random.default_rng(SEED + 1).choice(len(data), 6, replace=False), "score"] = np.nan
    data.to_csv(OUT, index=False, na_rep="NA")
    print(f"{OUT.name}: {len(data)} rows, {int((data.score == 0).sum())} at 0, {int((data.score == 100).sum())} at 100")


if __name__ == "__main__":
    main()
