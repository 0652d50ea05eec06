"""``hlstudy figure`` and ``hlstudy report``: one paper figure, or every table and figure with
the provenance report."""

from __future__ import annotations

import argparse
from pathlib import Path

from hlstudy.cli.options import (
    add_cohort_options,
    add_dataset_option,
    add_output_options,
    dataset,
    non_empty,
    output_folder,
    positive_int,
    print_written,
)
from hlstudy.cli.registry import Commands
from hlstudy.errors import HlstudyError
from hlstudy.paths import ProjectPaths

#: The commands of this module and their one-line help (read by :mod:`hlstudy.cli.registry`).
COMMANDS = {
    "figure": "draw one paper figure as PDF and PNG (--list shows them)",
    "report": "regenerate every table and figure into figures/",
}


def add_figure(c: Commands) -> None:
    from hlstudy.paper import FIG3_PARTICIPANT, FIG3_REPETITION

    p = c.add("figure", figure, "hlstudy figure generated --char E_Uppercase --out figures/")
    p.add_argument("name", nargs="?", metavar="NAME", help="figure name (see --list)")
    p.add_argument("--list", action="store_true", help="list the figures and what they show")
    p.add_argument("--char", type=non_empty, metavar="ID",
                   help="character for trajectory figures (any spelling: E_Uppercase, e_lower)")
    add_cohort_options(p, json_option=False)
    p.add_argument("--participant", type=positive_int, default=FIG3_PARTICIPANT,
                   help=f"demonstration figure: participant (default {FIG3_PARTICIPANT}, as Fig. 3)")
    p.add_argument("--repetition", type=positive_int, default=FIG3_REPETITION,
                   help=f"demonstration figure: repetition (default {FIG3_REPETITION}, as Fig. 3)")
    add_output_options(p, default="none: required")
    add_dataset_option(p)


def figure(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.products.figures import FIGURES, FigureRequest, render_figure

    if (args.name is None) == (not args.list):
        raise HlstudyError(f"name one figure, or pass --list; the figures: {', '.join(FIGURES)}")
    defaults = {"char": None, "cohort": None, "out": None, "participant": FigureRequest.participant,
                "repetition": FigureRequest.repetition, "allow_mixed": False, "overwrite": False,
                "allow_modified_data": False}
    if args.list and any(getattr(args, k) != v for k, v in defaults.items()):
        raise HlstudyError("--list lists the figures and takes no other option")
    if args.list:
        width = max(len(n) for n in FIGURES)
        for spec in FIGURES.values():
            char = f" (default --char {spec.default_char})" if spec.default_char else ""
            print(f"{spec.name:<{width}}  {spec.description}{char}")
        return 0
    if args.name not in FIGURES:
        raise HlstudyError(f"unknown figure {args.name!r}; choose one of {', '.join(FIGURES)}")
    state = dataset(args, paths) if FIGURES[args.name].reads_dataset else None
    if not args.out:
        raise HlstudyError(f"name the folder for the figure with --out DIR (e.g. --out figures/{args.name}/): "
                           "figures/ itself holds the report's outputs, written by `hlstudy report` only")
    folder = output_folder(args, paths, state)
    request = FigureRequest(char_id=args.char, cohorts=args.cohort, participant=args.participant,
                            repetition=args.repetition, allow_mixed=args.allow_mixed)
    print_written(render_figure(args.name, paths, folder, request))
    return 0


def add_report(c: Commands) -> None:
    p = c.add("report", report, "hlstudy report --force")
    add_output_options(p, default="ROOT/figures, replaced as a whole")
    add_dataset_option(p)
    p.add_argument("--force", action="store_true", help="redo every step")
    p.add_argument("--cohort", action="append", type=non_empty, metavar="NAME",
                   help="cohort to analyse (repeatable; default: every real cohort, else the simulated one)")
    p.add_argument("--allow-mixed", action="store_true", help="combine simulated and real cohorts")


def report(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.report import run_report  # the one command that runs the report

    return run_report(paths, out=Path(args.out) if args.out else None, force=args.force, cohorts=args.cohort,
                      allow_mixed=args.allow_mixed, overwrite=args.overwrite,
                      allow_modified_data=args.allow_modified_data)


PARSERS = {"figure": add_figure, "report": add_report}
