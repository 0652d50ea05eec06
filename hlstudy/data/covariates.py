"""Per-character covariates (features, a lab's own measures): read from a CSV and joined to
the ratings, the registry's own columns checked against the registry."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.characters import CHAR_IDS, get_character, normalise_case, parse_character
from hlstudy.display import agree
from hlstudy.errors import HlstudyError, InputFileError
from hlstudy.provenance import provenance_of, with_provenance


def read_covariates(path: str | Path) -> pd.DataFrame:
    """A per-character covariate CSV as a frame (a character column and numeric columns).

    >>> import tempfile
    >>> p = Path(tempfile.mkdtemp()) / "c.csv"; _ = p.write_text("character,ldlj\\nA_Uppercase,-7.5\\n")
    >>> read_covariates(p).to_dict("records")
    [{'character': 'A_Uppercase', 'ldlj': -7.5}]
    """
    path = Path(path)
    if not path.is_file():
        raise InputFileError(path, "cannot read the covariates: " + ("no such file" if not path.exists()
                                                                     else "not a file"))
    try:
        frame = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, ValueError) as exc:
        raise InputFileError(path, f"cannot read the covariates: {exc}") from None
    if frame.empty:
        raise InputFileError(path, "the covariate file has no rows")
    return frame


REGISTRY_COLUMNS = ("case", "letter", "glyph")


def attach_covariates(ratings: pd.DataFrame, covariates: pd.DataFrame, source: str = "covariates") -> pd.DataFrame:
    """Join per-character covariates (a ``character`` column in any registry spelling).

    The registry's own columns win: a ``case``, ``letter`` or ``glyph`` column (as a
    features table has) is checked against the registry and dropped; one that contradicts
    it is an error naming the row.  A covariate named like a column of the ratings
    (``score``, ``rater``, ...) is an error.

    >>> from hlstudy.characters import registry_frame
    >>> r = pd.DataFrame({"char_id": pd.Categorical(["A_Uppercase"]), "case": ["Uppercase"], "score": [50.0]})
    >>> list(attach_covariates(r, registry_frame().assign(x=1.0)).columns)
    ['char_id', 'case', 'score', 'order', 'x']
    """
    column = next((c for c in covariates.columns if str(c).lower() in ("character", "char_id", "char")), None)
    if column is None:
        raise InputFileError(source, f"no character column; found {list(covariates.columns)}")
    table = covariates.copy()
    try:
        table["char_id"] = [parse_character(v) for v in table[column]]
    except HlstudyError as exc:
        raise InputFileError(source, str(exc), column=column) from None
    if table["char_id"].duplicated().any():
        first = int(np.flatnonzero(table["char_id"].duplicated())[0]) + 1
        raise InputFileError(source, "a character appears twice", row=first, column=column)
    registry = {c: get_character(c) for c in table["char_id"]}
    for name in REGISTRY_COLUMNS:
        own = next((c for c in table.columns if c != column and str(c).lower() == name), None)
        if own is None:
            continue
        for i, (char_id, value) in enumerate(zip(table["char_id"], table[own], strict=True)):
            expected = {"case": registry[char_id].case, "letter": registry[char_id].letter,
                        "glyph": registry[char_id].glyph}[name]
            given = str(value).strip()
            try:
                given = normalise_case(given) if name == "case" else given
            except HlstudyError:
                pass
            if given != expected and not (name == "letter" and given.upper() == expected):
                raise InputFileError(source, f"{name} {str(value)!r} contradicts the registry ({char_id} is "
                                             f"{expected!r})", row=i + 1, column=own)
        table = table.drop(columns=own)
    table = table.drop(columns=[column] if column != "char_id" else [])
    clashes = [c for c in table.columns if c != "char_id" and c in ratings.columns]
    if clashes:
        raise InputFileError(source, f"covariate {agree(len(clashes), 'column')} {clashes} "
                                     f"{agree(len(clashes), 'has', 'have')} the names of the ratings' own columns; "
                                     "rename them", column=clashes[0])
    merged = ratings.assign(char_id=ratings["char_id"].astype(str)).merge(table, on="char_id", how="left")
    merged["char_id"] = pd.Categorical(merged["char_id"], categories=list(CHAR_IDS), ordered=True)
    return with_provenance(merged, provenance_of(ratings))
