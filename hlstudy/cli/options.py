"""What the commands share: argparse types (inputs and outputs distinct), the option groups
several commands take, and the helpers every handler uses to find the project, verify the
dataset, choose the output folder and print.

Light on purpose: this module is imported by ``hlstudy --help``; whatever a handler needs
beyond the standard library it imports itself.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from hlstudy.paths import ProjectPaths

EXIT_USER_ERROR = 2


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``hlstudy model: error: ... (see hlstudy model --help)``)."""

    def error(self, message: str):  # noqa: D102 - argparse's hook
        self.exit(EXIT_USER_ERROR, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


# ---------------------------------------------------------------- what every handler uses
def project_paths(args: argparse.Namespace) -> ProjectPaths:
    """The project's folders: ``--root`` (or $HLSTUDY_ROOT, else the cwd) and ``--data-dir``."""
    root = args.root or os.environ.get("HLSTUDY_ROOT") or Path.cwd()
    return ProjectPaths.at(root, args.data_dir or os.environ.get("HLSTUDY_DATA_DIR") or None)


def dataset(args: argparse.Namespace, paths: ProjectPaths):
    """The dataset's state, verified before anything is computed from it."""
    from hlstudy.data.fetch import dataset_state

    return dataset_state(paths, getattr(args, "allow_modified_data", False))


def output_folder(args: argparse.Namespace, paths: ProjectPaths, state=None, out: str | Path | None = None,
                  inputs: tuple[str | Path, ...] = ()):
    """Where a command writes: ``--out`` (default ``figures/``), never into the project's inputs
    nor the command's own ``inputs`` (see :func:`hlstudy.containment.check_output_folder`)."""
    from hlstudy.outputs import project_output_folder

    return project_output_folder(paths, out if out is not None else args.out, overwrite=args.overwrite,
                                 modified_dataset=bool(state and state.modified), inputs=inputs)


def requested_folder(args: argparse.Namespace, paths: ProjectPaths, state=None):
    """The ``--out`` folder when one was given, else None: a single command prints its tables
    and writes files only where ``--out`` says (the report's ``figures/`` is the report's)."""
    if getattr(args, "json", False) or not args.out:
        return None
    return output_folder(args, paths, state)


def print_tables(tables: list, shown: Sequence[str] = ()) -> None:
    """Each table's caption (SIMULATED-marked where it is) and its display, on stdout; the notes
    that tables share once, under the last of them, and none of those already ``shown`` (a
    summary printed above them)."""
    printed = set(shown)
    for k, table in enumerate(tables):
        if k:
            print()
        print(table.full_caption)
        print(table.display.to_string(index=False))
        if k + 1 < len(tables) and tuple(tables[k + 1].notes) == tuple(table.notes):
            continue
        for note in table.notes:
            if note not in printed:
                print(f"  {note}")
                printed.add(note)


def invoked_command(argv0: str | None = None) -> str:
    """How to run hlstudy again exactly as it was run now, for a printed next command:
    ``hlstudy`` when that is on PATH, else the script's path (``.venv/bin/hlstudy`` from the
    project folder), else ``python -m hlstudy.cli``.

    >>> invoked_command("/nowhere/python-or-pytest").endswith(" -m hlstudy.cli")
    True
    """
    import shutil

    script = Path(argv0 if argv0 is not None else sys.argv[0])
    if script.name != "hlstudy":
        return f"{sys.executable} -m hlstudy.cli"
    on_path = shutil.which("hlstudy")
    if on_path and Path(on_path).resolve() == script.resolve():
        return "hlstudy"
    try:
        shown = str(script.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(script.resolve())
    return shown if "/" in shown else f"./{shown}"


def study(args: argparse.Namespace, paths: ProjectPaths):
    """The cohorts ``--cohort`` / ``--allow-mixed`` choose, loaded."""
    from hlstudy.cohorts.study import load_study

    return load_study(paths, args.cohort, allow_mixed=args.allow_mixed)


def print_json(payload: object, state=None) -> None:
    """``payload`` as strict JSON on stdout (NaN and infinities as null; marked MODIFIED DATASET
    when the dataset is)."""
    from hlstudy.results import strict_json

    if state is not None and state.modified and isinstance(payload, dict):
        payload = {"dataset": "MODIFIED DATASET", **payload}
    json.dump(strict_json(payload), sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


def print_written(paths: list[Path]) -> None:
    """``wrote PATH`` for each file written."""
    for path in paths:
        print(f"wrote {path}")


# ---------------------------------------------------------------- option types
def input_path(text: str) -> str:
    """argparse type: a file or folder to read (non-empty; whether it exists is the reader's
    to say, with the file's name)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path")
    return text


def output_path(text: str) -> str:
    """argparse type: a folder to write into (non-empty; never inside the inputs, which the
    output folder checks)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path")
    return text


def non_empty(text: str) -> str:
    """argparse type: any text but an empty one."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty name")
    return text


def name_list(text: str) -> str:
    """argparse type: one or more comma-separated names (``ldlj,sparc``)."""
    if not [t for t in text.split(",") if t.strip()]:
        raise argparse.ArgumentTypeError("no name given")
    return text


MAX_COUNT = 1_000_000  # draws, simulations, raters: beyond this a typo, not a plan
MAX_SEED = 2**63 - 1


def _whole(text: str, minimum: int, maximum: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if not minimum <= value <= maximum:
        raise argparse.ArgumentTypeError(f"must be between {minimum} and {maximum}, got {value}")
    return value


def file_name_part(text: str) -> str:
    """argparse type: a name that can start a file name (letters, digits, . _ -; up to 64)."""
    from hlstudy.cohorts.folders import NAME_PATTERN

    if not NAME_PATTERN.match(text):
        raise argparse.ArgumentTypeError(f"{text[:40]!r}: use 1-64 letters, digits, '.', '_' or '-', starting "
                                         "with a letter or digit")
    return text


def positive_int(text: str) -> int:
    """argparse type: a count, 1 to :data:`MAX_COUNT`."""
    return _whole(text, 1, MAX_COUNT)


def non_negative_int(text: str) -> int:
    """argparse type: a count or seed, 0 to :data:`MAX_COUNT` (seeds: 0 to 2^63 - 1)."""
    return _whole(text, 0, MAX_COUNT)


def rater_count(text: str) -> int:
    """argparse type: a number of raters, 2 to 100,000."""
    return _whole(text, 2, 100_000)


def seed_int(text: str) -> int:
    """argparse type: a random seed, 0 to 2^63 - 1."""
    return _whole(text, 0, MAX_SEED)


def finite_float(text: str) -> float:
    """argparse type: a finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def number_list(text: str) -> tuple[float, ...]:
    """argparse type: comma-separated finite numbers (``-99,999``).

    >>> number_list("-99, 999")
    (-99.0, 999.0)
    """
    parts = [p.strip() for p in text.split(",") if p.strip()]
    if not parts:
        raise argparse.ArgumentTypeError("no number given")
    return tuple(finite_float(p) for p in parts)


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    value = finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be greater than 0, got {text}")
    return value


def points(text: str) -> float:
    """argparse type: a score difference in points, -100 to 100 (the score runs 0-100)."""
    value = finite_float(text)
    if not -100 <= value <= 100:
        raise argparse.ArgumentTypeError(f"must be between -100 and 100 score points, got {text}")
    return value


def window_seconds(text: str) -> float:
    """argparse type: a filter window, more than 0 and at most 5 s."""
    value = positive_float(text)
    if value > 5:
        raise argparse.ArgumentTypeError(f"must be at most 5 s, got {text}")
    return value


def probability(text: str) -> float:
    """argparse type: a number strictly between 0 and 1."""
    value = finite_float(text)
    if not 0 < value < 1:
        raise argparse.ArgumentTypeError(f"must be between 0 and 1, got {text}")
    return value


def rater_counts(text: str) -> list[int]:
    """argparse type: comma-separated rater counts, each at least 2 (``10,21,42``)."""
    try:
        counts = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a comma-separated list of whole numbers: {text!r}") from None
    if not counts or any(c < 2 or c > 100_000 for c in counts):
        raise argparse.ArgumentTypeError(f"rater counts must be between 2 and 100000, got {text!r}")
    return counts


# ---------------------------------------------------------------- option groups
def add_cohort_options(p: argparse.ArgumentParser, json_option: bool = True) -> None:
    """The options shared by every command that analyses cohorts."""
    p.add_argument("--cohort", action="append", type=non_empty, metavar="NAME",
                   help="cohort to include (repeatable; default: every real cohort, else the simulated one)")
    p.add_argument("--allow-mixed", action="store_true", help="allow simulated and real cohorts together")
    if json_option:
        p.add_argument("--json", action="store_true", help="print the results as JSON")


def add_output_options(p: argparse.ArgumentParser, default: str | None = None) -> None:
    """``--out`` and ``--overwrite`` (``default`` None: without ``--out`` the command prints)."""
    where = (f"default: {default}" if default else "without it the tables are printed, no file is written")
    p.add_argument("--out", metavar="DIR", type=output_path,
                   help=f"write the tables and figures to this folder ({where}; never inside ratings/, "
                        "questionnaires/ or demonstrations/)")
    p.add_argument("--overwrite", action="store_true", help="replace files there that hlstudy did not write")


def add_dataset_option(p: argparse.ArgumentParser) -> None:
    """``--allow-modified-data``."""
    p.add_argument("--allow-modified-data", action="store_true",
                   help="analyse a dataset that differs from the published one (outputs say MODIFIED DATASET)")
