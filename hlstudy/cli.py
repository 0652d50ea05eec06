"""The ``hlstudy`` command line: one subcommand per capability, ``--help`` on each."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from hlstudy.errors import HlstudyError
from hlstudy.paths import ProjectPaths

Handler = Callable[[argparse.Namespace, ProjectPaths], int]


def _paths(args: argparse.Namespace) -> ProjectPaths:
    root = args.root or os.environ.get("HLSTUDY_ROOT") or Path.cwd()
    return ProjectPaths.at(root, args.data_dir or os.environ.get("HLSTUDY_DATA_DIR") or None)


def _print_json(payload: object) -> None:
    json.dump(payload, sys.stdout, indent=2, allow_nan=True)
    sys.stdout.write("\n")


# ---------------------------------------------------------------- data
def cmd_data_fetch(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.data.fetch import fetch_dataset

    print(fetch_dataset(paths.demonstrations, source_dir=args.source, force=args.force))
    return 0


def cmd_data_verify(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.data.fetch import verify_dataset

    result = verify_dataset(paths.demonstrations)
    print(f"{paths.demonstrations}: {result.describe()}")
    return 0 if result.ok else 1


def cmd_data_quirks(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.data.demonstrations import find_time_quirks, load_demonstrations

    quirks = find_time_quirks(load_demonstrations(paths.human))
    print(quirks.to_string(index=False) if len(quirks) else "no time quirks")
    return 0


# ---------------------------------------------------------------- tables
def cmd_tables(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.data.summary import dataset_summaries, write_dataset_tables

    generated = Path(args.generated) if args.generated else paths.generated
    if args.json:
        _print_json(dataset_summaries(paths.human, generated))
        return 0
    for path in write_dataset_tables(paths.human, generated, Path(args.out or paths.figures)):
        print(f"wrote {path}")
    return 0


# ---------------------------------------------------------------- report
def cmd_report(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.report import run_report

    return run_report(paths, out=Path(args.out) if args.out else None, force=args.force)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand (also used to document them)."""
    parser = argparse.ArgumentParser(
        prog="hlstudy",
        description="Analyse a human-likeness study of robot handwriting, end to end.",
        epilog="Example: hlstudy data fetch --from ../shared/data/demonstrations && hlstudy report",
    )
    parser.add_argument("--root", help="project folder (default: $HLSTUDY_ROOT or the cwd)")
    parser.add_argument("--data-dir", help="dataset folder (default: ROOT/demonstrations)")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def add(name: str, handler: Handler, help_: str, example: str, parent=sub):
        p = parent.add_parser(name, help=help_, description=help_,
                              epilog=f"Example: {example}",
                              formatter_class=argparse.RawDescriptionHelpFormatter)
        p.set_defaults(handler=handler)
        return p

    data = sub.add_parser("data", help="get and check the demonstration dataset",
                          description="Get and check the public demonstration dataset.",
                          epilog="Example: hlstudy data fetch --from ../shared/data/demonstrations")
    data_sub = data.add_subparsers(dest="data_command", required=True, metavar="ACTION")
    p = add("fetch", cmd_data_fetch,
            "download the pinned dataset (or copy it with --from) and verify every checksum",
            "hlstudy data fetch --from ../shared/data/demonstrations", data_sub)
    p.add_argument("--from", dest="source", metavar="DIR",
                   help="copy from a local folder with human/ and generated/ "
                        "(default: $HLSTUDY_DATA_FROM, else download)")
    p.add_argument("--force", action="store_true", help="fetch again even if already verified")
    add("verify", cmd_data_verify, "check the dataset folder against MANIFEST.sha256",
        "hlstudy data verify", data_sub)
    add("quirks", cmd_data_quirks, "list trajectories with time resets or a non-zero start",
        "hlstudy data quirks", data_sub)

    p = add("tables", cmd_tables,
            "Tables I and II (and paper-vs-files comparisons) from the raw files",
            "hlstudy tables --json")
    p.add_argument("--json", action="store_true", help="print the summaries as JSON instead")
    p.add_argument("--out", metavar="DIR", help="output folder (default: ROOT/figures)")
    p.add_argument("--generated", metavar="DIR",
                   help="folder of generated RL_*.csv files (e.g. a retrained set)")

    p = add("report", cmd_report, "regenerate every table and figure into figures/",
            "hlstudy report --force")
    p.add_argument("--out", metavar="DIR", help="output folder (default: ROOT/figures)")
    p.add_argument("--force", action="store_true", help="redo every step")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``hlstudy`` console script.

    >>> main(["tables", "--json"])  # doctest: +SKIP
    0
    """
    args = build_parser().parse_args(argv)
    try:
        return int(args.handler(args, _paths(args)))
    except HlstudyError as exc:
        print(f"hlstudy: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
