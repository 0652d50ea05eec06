"""Fixed-effects design matrices with lme4's column names.

Terms: ``case`` (treatment coding, Lowercase the reference, column ``caseUppercase``: the
Uppercase - Lowercase difference), numeric covariate columns by name, ``cohort``
(treatment coding against the first cohort, columns ``cohort<name>``) and ``case:cohort``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from hlstudy.errors import HlstudyError


class ModelError(HlstudyError, ValueError):
    """Data or terms the crossed model cannot be fitted to (the message says why)."""


def design_matrix(frame: pd.DataFrame, terms: list[str]) -> pd.DataFrame:
    """``Intercept`` plus one column per coded term, one row per rating.

    >>> df = pd.DataFrame({"case": ["Uppercase", "Lowercase"], "x": [0.5, -1.0]})
    >>> design_matrix(df, ["case", "x"]).to_dict("list")
    {'Intercept': [1.0, 1.0], 'caseUppercase': [1.0, 0.0], 'x': [0.5, -1.0]}
    """
    columns: dict[str, np.ndarray] = {"Intercept": np.ones(len(frame))}
    upper = (frame["case"].astype(str) == "Uppercase").to_numpy(dtype=float) if "case" in frame else None
    cohorts = sorted(frame["cohort"].astype(str).unique()) if "cohort" in frame else []
    for term in terms:
        if term == "case":
            columns["caseUppercase"] = upper
        elif term == "cohort":
            for name in cohorts[1:]:
                columns[f"cohort{name}"] = (frame["cohort"].astype(str) == name).to_numpy(dtype=float)
        elif term in ("case:cohort", "cohort:case"):
            for name in cohorts[1:]:
                in_cohort = (frame["cohort"].astype(str) == name).to_numpy(dtype=float)
                columns[f"caseUppercase:cohort{name}"] = upper * in_cohort
        elif term in frame.columns and pd.api.types.is_numeric_dtype(frame[term]):
            columns[term] = frame[term].to_numpy(dtype=float)
        else:
            raise ModelError(f"unknown fixed-effect term {term!r}: not case, cohort, case:cohort or a numeric column")
    design = pd.DataFrame(columns, index=frame.index)
    constant = [c for c in design.columns[1:] if np.ptp(design[c].to_numpy()) == 0]
    if constant:
        raise ModelError(f"term(s) {constant} do not vary in these data; drop them from the model")
    return design
