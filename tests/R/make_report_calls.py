"""Write tests/R/report_calls.txt: the R calls the report prints (``model_results.json``'s
``r_calls``) for the cohort of tests/R/data_ordbeta.csv; tests/R/report_calls.R then runs each
in R and records what happened.  Run from the repository root:
.venv/bin/python tests/R/make_report_calls.py && Rscript tests/R/report_calls.R"""

from pathlib import Path

import pandas as pd

from hlstudy.analyses.random_structure import choose_random_structure
from hlstudy.products.results_section import r_calls

HERE = Path(__file__).resolve().parent


def report_calls() -> list[str]:
    """The calls the report prints for tests/R/data_ordbeta.csv (complete: no missing cells)."""
    ratings = pd.read_csv(HERE / "data_ordbeta.csv").rename(columns={"rater": "rater_key", "character": "char_id"})
    return r_calls(choose_random_structure(ratings), False)


if __name__ == "__main__":
    (HERE / "report_calls.txt").write_text("\n".join(report_calls()) + "\n")
