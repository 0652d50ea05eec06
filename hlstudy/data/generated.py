"""Loader of the generated (GMM+GMR) trajectories (``generated/RL_<Letter>_<Case>.csv``).

Raw columns, as the authors publish them and as the learner writes them:
``Character,x (mm),y (mm),Force (N),Time (s),Contact (Yes/No)`` at 100 Hz.  The tidy frame:

===========  ====  ==================================================
column       unit  meaning
===========  ====  ==================================================
char_id      -     registry id (ordered categorical)
letter       -     ``A``..``Z``
case         -     ``Uppercase`` / ``Lowercase``
sample       -     0-based row index within the file
t_s          s     time stamp (10 ms grid)
x_mm, y_mm   mm    commanded pen position
force_n      N     commanded force (0 on pen-up rows)
contact      -     bool, pen in contact (``Yes``) or lifted (``No``)
===========  ====  ==================================================
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.characters import char_id_categorical, get_character, parse_character
from hlstudy.data.csvfile import read_numeric_csv
from hlstudy.data.demonstrations import (
    character_from_filename,
    list_character_files,
    project_folder,
    require_characters,
    with_dataset_provenance,
)
from hlstudy.errors import InputFileError, plain
from hlstudy.paths import GENERATED_PREFIX

GENERATED_COLUMNS = ("Character", "x (mm)", "y (mm)", "Force (N)", "Time (s)", "Contact (Yes/No)")


def read_generated_file(path: str | Path) -> pd.DataFrame:
    """One generated trajectory file as a tidy frame (columns in the module docstring).

    >>> from hlstudy.paths import ProjectPaths
    >>> read_generated_file(ProjectPaths.discover().generated_file("O_Lowercase"))["contact"].all().item()
    True
    """
    path = Path(path)
    char_id = character_from_filename(path, GENERATED_PREFIX)
    raw = read_numeric_csv(
        path, GENERATED_COLUMNS[1:5], text=("Character", "Contact (Yes/No)"),
        nonnegative=("Force (N)",),
    )
    wrong = np.flatnonzero((raw["Character"] != char_id).to_numpy())
    if wrong.size:
        raise InputFileError(
            path, f"character {raw['Character'].iloc[wrong[0]]!r} does not match the file "
            f"name ({char_id})", row=int(wrong[0]) + 1, column="Character",
        )
    contact_text = raw["Contact (Yes/No)"].astype(str).str.strip()
    bad = np.flatnonzero(~contact_text.isin(["Yes", "No"]).to_numpy())
    if bad.size:
        raise InputFileError(
            path, f"contact must be Yes or No, found {contact_text.iloc[bad[0]]!r}",
            row=int(bad[0]) + 1, column="Contact (Yes/No)",
        )
    times = raw["Time (s)"].to_numpy(dtype=float)
    back = np.flatnonzero(np.diff(times) <= 0)
    if back.size:
        i = int(back[0]) + 1
        raise InputFileError(
            path, f"the clock does not increase: {plain(times[i])} s after {plain(times[i - 1])} s (a generated "
            "trajectory is sampled on one increasing clock)", row=i + 1, column="Time (s)",
        )
    character = get_character(char_id)
    return pd.DataFrame(
        {
            "char_id": char_id_categorical([char_id] * len(raw)),
            "letter": character.letter,
            "case": character.case,
            "sample": np.arange(len(raw), dtype=np.int64),
            "t_s": raw["Time (s)"].astype(float),
            "x_mm": raw["x (mm)"].astype(float),
            "y_mm": raw["y (mm)"].astype(float),
            "force_n": raw["Force (N)"].astype(float),
            "contact": (contact_text == "Yes").to_numpy(),
        }
    )


def load_generated(folder: str | Path | None = None, *, characters: list[str] | None = None) -> pd.DataFrame:
    """Generated (GMM+GMR) trajectories as one tidy frame, one row per 10 ms sample.

    Parameters
    ----------
    folder : path, optional
        A folder of ``RL_<Letter>_<Case>.csv`` files in the published format (default:
        the project's ``demonstrations/generated``; a retrained set works the same).
    characters : list of str, optional
        Only these characters (any registry spelling).

    Returns
    -------
    DataFrame
        The columns of the module docstring (char_id, letter, case, sample, t_s, x_mm,
        y_mm, force_n, contact), registry order; ``attrs["hlstudy"]`` records whether a
        dataset folder's files are the published ones.

    Examples
    --------
    >>> import hlstudy as hl
    >>> generated = hl.load_generated()
    >>> generated["char_id"].nunique(), len(generated)
    (52, 14091)
    """
    folder = Path(folder) if folder is not None else project_folder("generated")
    files = list_character_files(folder, GENERATED_PREFIX)
    if characters is not None:
        wanted = {parse_character(c) for c in characters}
        files = [(c, p) for c, p in files if c in wanted]
        require_characters(folder, wanted, files)
    frame = pd.concat([read_generated_file(path) for _, path in files], ignore_index=True)
    frame["char_id"] = char_id_categorical(frame["char_id"].astype(str))
    return with_dataset_provenance(frame, folder)
