"""Loader of the human demonstration files (``human/<Letter>_<Case>.csv``, 40 Hz).

Raw columns: ``participant, repetition, x_mm, y_mm, time, force_N``; one file per
character, trajectories one after another.  The tidy frame has one row per sample:

============  =====  ===========================================================
column        unit   meaning
============  =====  ===========================================================
char_id       -      registry id (ordered categorical, registry order)
letter        -      ``A``..``Z``
case          -      ``Uppercase`` / ``Lowercase``
participant   -      demonstrator id (1..22)
repetition    -      repetition (1..3)
sample        -      0-based index of the sample within its trajectory (file order)
t_s           s      time stamp as recorded
x_mm, y_mm    mm     pen position on the screen (0.077 mm pixels)
force_n       N      normal force (>= 0)
============  =====  ===========================================================

Known quirks are kept, not dropped, and reported by :func:`find_time_quirks`: three
``P_Lowercase`` trajectories have a time reset inside the record (the clock restarts near
0 part-way through), so two of them do not start at t = 0.  :func:`continuous_time` gives
a monotone clock for kinematics.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.characters import CHAR_IDS, char_id_categorical, get_character, parse_character
from hlstudy.data.csvfile import read_numeric_csv
from hlstudy.errors import DatasetError, InputFileError

HUMAN_COLUMNS = ("participant", "repetition", "x_mm", "y_mm", "time", "force_N")
TRAJECTORY_KEYS = ["char_id", "participant", "repetition"]


def character_from_filename(path: Path, prefix: str = "") -> str:
    """The registry id a data file is named after (``RL_A_Uppercase.csv`` -> ``A_Uppercase``)."""
    stem = path.stem
    if prefix and stem.startswith(prefix):
        stem = stem[len(prefix):]
    if stem not in CHAR_IDS:
        raise InputFileError(
            path, f"unknown character name {stem!r} in the file name (expected e.g. "
            f"{prefix}A_Uppercase.csv ... {prefix}Z_Lowercase.csv)"
        )
    return stem


def list_character_files(folder: Path, prefix: str = "") -> list[tuple[str, Path]]:
    """``(char_id, path)`` for every CSV in ``folder``, in registry order; names checked."""
    folder = Path(folder)
    if not folder.is_dir():
        raise DatasetError(
            f"no dataset folder {folder}; run `hlstudy data fetch` (or `--from DIR`) first"
        )
    found = [(character_from_filename(p, prefix), p) for p in sorted(folder.glob("*.csv"))]
    if not found:
        raise DatasetError(f"{folder} holds no CSV files; run `hlstudy data fetch` first")
    order = {c: i for i, c in enumerate(CHAR_IDS)}
    return sorted(found, key=lambda item: order[item[0]])


def _read_columns(path: Path) -> tuple[str, dict[str, np.ndarray]]:
    """(char_id, the checked raw columns as arrays) of one human file."""
    char_id = character_from_filename(path)
    raw = read_numeric_csv(
        path, HUMAN_COLUMNS, nonnegative=("force_N",), integer=("participant", "repetition")
    )
    columns = {c: raw[c].to_numpy() for c in HUMAN_COLUMNS}
    keys = columns["participant"].astype(np.int64) * 1000 + columns["repetition"].astype(np.int64)
    # A trajectory's samples must be contiguous: a key that reappears later would be two
    # recordings silently merged.
    starts = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]]) if keys.size else np.zeros(0, dtype=np.intp)
    if starts.size != np.unique(keys).size:
        seen: set[int] = set()
        for start in starts.tolist():
            if int(keys[start]) in seen:
                raise InputFileError(
                    path, "trajectory (participant, repetition) appears in two separate blocks",
                    row=start + 1, column="participant",
                )
            seen.add(int(keys[start]))
    columns["sample"] = np.arange(keys.size) - np.repeat(starts, np.diff(np.r_[starts, keys.size]))
    return char_id, columns


def _tidy(files: list[tuple[str, dict[str, np.ndarray]]]) -> pd.DataFrame:
    """The tidy frame (module docstring) of files read by :func:`_read_columns`, in order."""
    counts = [len(columns["time"]) for _, columns in files]

    def per_file(values: list[str]) -> pd.api.extensions.ExtensionArray:
        # A text column the way pandas infers one from a list of str, repeated per file.
        return pd.Series(values).repeat(counts).array

    def joined(name: str, dtype: type) -> np.ndarray:
        return np.concatenate([columns[name] for _, columns in files] or [np.zeros(0)]).astype(dtype)

    characters = [get_character(char_id) for char_id, _ in files]
    return pd.DataFrame(
        {
            "char_id": char_id_categorical(per_file([char_id for char_id, _ in files])),
            "letter": per_file([c.letter for c in characters]),
            "case": per_file([c.case for c in characters]),
            "participant": joined("participant", np.int64),
            "repetition": joined("repetition", np.int64),
            "sample": joined("sample", np.int64),
            "t_s": joined("time", float),
            "x_mm": joined("x_mm", float),
            "y_mm": joined("y_mm", float),
            "force_n": joined("force_N", float),
        }
    )


def read_demonstration_file(path: str | Path) -> pd.DataFrame:
    """One human file as a tidy frame (see the module docstring for the columns).

    >>> from hlstudy.paths import ProjectPaths
    >>> read_demonstration_file(ProjectPaths.discover().human_file("B_Uppercase")).columns[:3].tolist()
    ['char_id', 'letter', 'case']
    """
    return _tidy([_read_columns(Path(path))])


def load_demonstrations(folder: str | Path | None = None, *, characters: list[str] | None = None) -> pd.DataFrame:
    """The human demonstrations as one tidy frame, one row per 40 Hz sample, registry order.

    Parameters
    ----------
    folder : path, optional
        A folder of ``<Letter>_<Case>.csv`` files (default: the project's
        ``demonstrations/human``, see :class:`hlstudy.paths.ProjectPaths`).
    characters : list of str, optional
        Only these characters (any registry spelling: ``E_Uppercase``, ``e_lower``).

    Returns
    -------
    DataFrame
        The columns of the module docstring (char_id, letter, case, participant,
        repetition, sample, t_s, x_mm, y_mm, force_n).  ``attrs["hlstudy"]`` records
        whether the files are the published ones (a changed file: ``modified_dataset``).

    Examples
    --------
    >>> import hlstudy as hl
    >>> demos = hl.load_demonstrations()
    >>> demos.groupby(["char_id", "participant", "repetition"], observed=True).ngroups
    3142
    >>> hl.load_demonstrations(characters=["B_upper"])["char_id"].unique().tolist()
    ['B_Uppercase']
    """
    folder = Path(folder) if folder is not None else project_folder("human")
    files = list_character_files(folder)
    if characters is not None:
        wanted = {parse_character(c) for c in characters}
        files = [(c, p) for c, p in files if c in wanted]
        require_characters(folder, wanted, files)
    # The files' columns joined first and made one frame: a frame per file cost 10 ms each.
    frame = _tidy([_read_columns(path) for _, path in files])
    return with_dataset_provenance(frame, folder)


def project_folder(name: str) -> Path:
    """The discovered project's ``human`` (or ``generated``) dataset folder.

    >>> project_folder("generated").name
    'generated'
    """
    from hlstudy.paths import ProjectPaths

    paths = ProjectPaths.discover()
    return paths.human if name == "human" else paths.generated


def require_characters(folder: Path, wanted: set[str], files: list[tuple[str, Path]]) -> None:
    """Refuse a dataset folder that has no file for a wanted character (a :class:`DatasetError`
    naming the folder and the characters)."""
    missing = sorted(wanted - {c for c, _ in files})
    if missing:
        raise DatasetError(f"{folder} has no file for {', '.join(missing)}")


def with_dataset_provenance(frame: pd.DataFrame, folder: Path) -> pd.DataFrame:
    """``frame`` marked ``modified_dataset`` when ``folder`` is a dataset folder whose files
    differ from the published ones."""
    from hlstudy.data.fetch import folder_is_published
    from hlstudy.provenance import Provenance, with_provenance

    return with_provenance(frame, Provenance(modified_dataset=folder_is_published(folder) is False))


def find_time_quirks(frame: pd.DataFrame) -> pd.DataFrame:
    """Trajectories whose clock is not a simple monotone record starting at 0.

    Returns one row per quirk: char_id, participant, repetition, kind (``time_reset``:
    the time stamp drops inside the record; ``nonzero_start``: the first sample is not at
    t = 0), sample (where), detail (text).

    >>> find_time_quirks(load_demonstrations())["kind"].value_counts().to_dict()
    {'time_reset': 3, 'nonzero_start': 2}
    """
    rows = []
    for key, group in frame.groupby(TRAJECTORY_KEYS, observed=True, sort=True):
        t = group["t_s"].to_numpy()
        drops = np.flatnonzero(np.diff(t) < 0)
        for i in drops:
            rows.append((*key, "time_reset", int(i + 1),
                         f"time drops from {t[i]:.4f} s to {t[i + 1]:.4f} s"))
        if t[0] != 0:
            rows.append((*key, "nonzero_start", 0, f"first time stamp {t[0]:.4f} s"))
    quirks = pd.DataFrame(
        rows, columns=[*TRAJECTORY_KEYS, "kind", "sample", "detail"]
    )
    quirks["char_id"] = char_id_categorical(quirks["char_id"].astype(str))
    return quirks


def continuous_time(frame: pd.DataFrame) -> pd.Series:
    """A monotone clock per trajectory (s): resets are joined and the start shifted to 0.

    After a reset the later part continues from the last time stamp before it plus the
    trajectory's median sample interval, so the record keeps every sample in its file order.

    >>> df = pd.DataFrame({"char_id": "A", "participant": 1, "repetition": 1,
    ...                    "t_s": [0.1, 0.2, 0.0, 0.1]})
    >>> continuous_time(df).round(3).tolist()
    [0.0, 0.1, 0.2, 0.3]
    """

    # Vectorised over all trajectories; each trajectory's rows are contiguous (loader check).
    t = frame["t_s"].to_numpy(dtype=float)
    group = frame.groupby(TRAJECTORY_KEYS, observed=True, sort=False).ngroup().to_numpy()
    if t.size == 0:
        return pd.Series(t, index=frame.index)
    same = np.concatenate([[False], group[1:] == group[:-1]])
    step = np.concatenate([[0.0], np.diff(t)])
    positive = pd.Series(np.where(same & (step > 0), step, np.nan)).groupby(group).median()
    typical = positive.reindex(range(group.max() + 1)).fillna(0.0).to_numpy()[group]
    # A reset's shift is the same for every later sample, so shifts accumulate.
    shift = np.where(same & (step < 0), typical - step, 0.0)
    first = ~same
    cumulative = np.cumsum(shift)
    base = np.maximum.accumulate(np.where(first, np.arange(t.size), 0))
    values = t + cumulative - cumulative[base]
    return pd.Series(values - values[base], index=frame.index)
