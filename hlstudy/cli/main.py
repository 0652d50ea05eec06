"""The ``hlstudy`` console script: the parser (built lazily from :mod:`~hlstudy.cli.registry`)
and the one error boundary.

A user error is one line on stderr and exit status 2; Ctrl-C says "interrupted" and exits
130 (every file is written atomically, so nothing is left half-written); a closed pipe
(``| head``) exits quietly with 141; an unexpected error prints a one-line summary, exit 1,
and its traceback only with ``--debug`` (or ``HLSTUDY_DEBUG=1``).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from hlstudy.cli.options import EXIT_USER_ERROR, Parser, project_paths
from hlstudy.cli.registry import COMMANDS, GLOBAL_OPTIONS_WITH_VALUES, Commands, register
from hlstudy.errors import HlstudyError, debugging, os_error_text
from hlstudy.library_warnings import collected_warnings, warning_notes

EXIT_INTERNAL_ERROR = 1
EXIT_INTERRUPTED = 130
EXIT_BROKEN_PIPE = 141


def _requested(argv: Sequence[str]) -> str | None:
    """The command named on the command line (None for ``hlstudy --help`` or a typo)."""
    skip = False
    for word in argv:
        if skip:
            skip = False
        elif word in GLOBAL_OPTIONS_WITH_VALUES:
            skip = True
        elif not word.startswith("-"):
            return word if word in COMMANDS else None
    return None


#: Options whose value is a list of numbers that may start with a minus (``--missing-codes -99,999``).
NUMBER_LIST_OPTIONS = ("--missing-codes",)


def _numbers_as_values(argv: list[str]) -> list[str]:
    """``--missing-codes -99,999`` as ``--missing-codes=-99,999``: argparse takes a word that
    starts with ``-`` and is not one plain number for an option of its own.

    >>> _numbers_as_values(["cohort", "add", "x.csv", "--missing-codes", "-99,999"])[-1]
    '--missing-codes=-99,999'
    """
    import re

    out: list[str] = []
    for word in argv:
        if out and out[-1] in NUMBER_LIST_OPTIONS and re.fullmatch(r"-[0-9.eE+\-, ]+", word):
            out[-1] = f"{out[-1]}={word}"
        else:
            out.append(word)
    return out


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser.  With ``argv``, only the command it names gets its options (its
    module is imported, no other); without, every command does (to document them all).

    >>> sorted(build_parser().parse_args(["data", "verify"]).__dict__)[:3]
    ['command', 'data_command', 'data_dir']
    """
    parser = Parser(prog="hlstudy", description="Analyse a human-likeness study of robot handwriting, end to end.",
                    epilog="Example: hlstudy data fetch --from ../shared/data/demonstrations && hlstudy report")
    parser.add_argument("--root", help="project folder (default: $HLSTUDY_ROOT or the cwd)")
    parser.add_argument("--data-dir", help="dataset folder (default: ROOT/demonstrations)")
    parser.add_argument("--debug", action="store_true", help="show the traceback of an unexpected error "
                                                             "(also HLSTUDY_DEBUG=1)")
    commands = Commands(parser.add_subparsers(dest="command", required=True, metavar="COMMAND"))
    wanted = None if argv is None else _requested(argv)
    for name in COMMANDS:
        if argv is None or name == wanted:
            register(name, commands)
        else:
            commands.stub(name)
    return parser


def _subparser(parser: argparse.ArgumentParser, args: argparse.Namespace) -> argparse.ArgumentParser:
    """The parser of the subcommand that ``args`` came from (for its error message)."""
    current = parser
    while True:
        actions = [a for a in current._actions if isinstance(a, argparse._SubParsersAction)]
        if not actions or getattr(args, actions[0].dest, None) is None:
            return current
        current = actions[0].choices[getattr(args, actions[0].dest)]


def _without_personal_names(exc: BaseException, text: str) -> str:
    """``text`` with the name of the file it is about replaced when the name is personal (a
    participant's e-mail or name in a file name is never printed)."""
    path = getattr(exc, "path", None)
    if not path:
        return text
    from hlstudy.cohorts.personal import redact_name

    name = Path(str(path)).name
    safe = redact_name(name)
    return text.replace(name, safe) if safe != name else text


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text if len(text) <= 2000 else text[:1997] + "..."


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``hlstudy`` console script (the error boundary of the module docstring).

    >>> main(["cohort", "add", "missing.csv", "--name", "x", "--raw-min", "0", "--raw-max", "1"])
    2
    """
    argv = _numbers_as_values(list(sys.argv[1:] if argv is None else argv))
    parser = build_parser(argv)
    try:
        args = parser.parse_args(argv)
        if getattr(args, "json", False) and getattr(args, "out", None):
            _subparser(parser, args).error("--json prints the results, --out writes them: choose one")
    except SystemExit as exit_:  # --help, or a usage error already printed on one line
        return int(exit_.code or 0)
    if args.debug:  # the report's steps, and anything below, ask errors.debugging()
        os.environ["HLSTUDY_DEBUG"] = "1"
    debug = debugging()
    try:
        if debug:
            return int(args.handler(args, project_paths(args)))
        with collected_warnings() as caught:
            try:
                return int(args.handler(args, project_paths(args)))
            finally:
                for note in warning_notes(caught):
                    print(f"hlstudy: note: {note}", file=sys.stderr)
    except HlstudyError as exc:
        print(f"hlstudy: error: {_without_personal_names(exc, _one_line(exc))}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt as exc:
        why = f" ({exc})" if str(exc) else ""  # a worker ended by a signal says so
        print(f"hlstudy: interrupted{why} (every file is written whole or not at all)", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # The reader went away (| head): say nothing, and keep Python from complaining at exit.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    except OSError as exc:
        print(f"hlstudy: error: {os_error_text(exc)}", file=sys.stderr)
        return EXIT_USER_ERROR
    except RecursionError:  # a crafted input nested beyond any reader's reach
        print("hlstudy: error: an input is nested too deeply to read", file=sys.stderr)
        return EXIT_USER_ERROR
    except Exception as exc:  # noqa: BLE001 - the one place that turns a bug into a summary
        if debug:
            import traceback

            traceback.print_exc(file=sys.stderr)
        hint = "" if debug else " (run with --debug for the traceback)"
        print(f"hlstudy: internal error: {type(exc).__name__}: {_one_line(exc)}{hint}; please report it",
              file=sys.stderr)
        return EXIT_INTERNAL_ERROR
