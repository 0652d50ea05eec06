"""``hlstudy cohort add | list``, ``hlstudy simulate`` and ``hlstudy ratings describe``: rater
cohorts in, their descriptive results out."""

from __future__ import annotations

import argparse
import sys

from hlstudy.cli.options import (
    add_cohort_options,
    add_output_options,
    finite_float,
    input_path,
    non_empty,
    non_negative_int,
    number_list,
    output_path,
    positive_int,
    print_json,
    print_tables,
    print_written,
    rater_count,
    requested_folder,
    seed_int,
    study,
)
from hlstudy.cli.registry import Commands
from hlstudy.paths import ProjectPaths

EXPORT_FORMATS = ("auto", "long", "wide", "qualtrics", "jspsych", "psychopy", "gforms")


#: The commands of this module and their one-line help (read by :mod:`hlstudy.cli.registry`).
COMMANDS = {
    "cohort": "add, list, remove and rename rater cohorts",
    "simulate": "write a SIMULATED cohort from the calibrated, seeded generative model",
    "ratings": "descriptive results of the ratings",
    "forced-choice": "human or robot? a forced-choice cohort's shares judged human, glmer of the source, d', "
                     "features",
}


def add_cohort(c: Commands) -> None:
    cohort = c.group("cohort", "Add, list, remove and rename rater cohorts (ratings/<cohort>/).",
                     "hlstudy cohort add export.csv --name lab-b --raw-min 0 --raw-max 100")
    p = c.add("add", add, "hlstudy cohort add export.csv --name paris-2027 --raw-min 0 --raw-max 1 "
              "--questionnaire answers.csv", "read a platform's rating export, check it, then write ratings/NAME/ "
              "(nothing written on error)", cohort)
    p.add_argument("source", metavar="SRC", type=input_path,
                   help="rating export: a file (.csv .tsv .txt .json .xlsx) or a folder of per-participant files")
    p.add_argument("--name", required=True, help="cohort name (folder name: letters, digits, . _ -)")
    p.add_argument("--task", choices=TASKS, default="rating",
                   help="rating: slider ratings (default); forced-choice: human-or-robot answers (the data of "
                        "`hlstudy experiment build --task forced-choice`, or a long table rater, stimulus, source, "
                        "answer[, confidence]), stored as a cohort of that kind")
    p.add_argument("--raw-min", type=finite_float,
                   help="slider value at the left end ('original font'; with --task forced-choice the confidence "
                        "scale's 'guessing' end); needed unless the export records the range (jsPsych "
                        "slider_min/slider_max, PsychoPy ticks), which wins")
    p.add_argument("--raw-max", type=finite_float, help="slider value at the right end ('human writing'; 'certain')")
    p.add_argument("--allow-duplicate", action="store_true",
                   help="add although another cohort holds the same export or the same raters' ratings "
                        "(refused by default: they would be counted twice)")
    p.add_argument("--min-trials", type=non_negative_int, default=0, metavar="N",
                   help="leave out raters with fewer than N ratings (default 0: keep all; incomplete raters are "
                        "named either way)")
    p.add_argument("--format", default="auto", choices=EXPORT_FORMATS,
                   help="export format (default auto: detected, and said which)")
    p.add_argument("--map", metavar="FILE", type=input_path,
                   help="CSV column,character (or stimulus,character) naming what the export calls each character")
    p.add_argument("--questionnaire", metavar="FILE", type=input_path, help="questionnaire answers in a separate file")
    p.add_argument("--questionnaire-map", metavar="FILE", type=input_path,
                   help="CSV column,item mapping export columns onto the codebook's items")
    p.add_argument("--sheet", type=non_empty, metavar="NAME", help="sheet of an .xlsx file (default: the first)")
    p.add_argument("--rater-column", type=non_empty, metavar="COL", help="the column that identifies raters")
    p.add_argument("--value-column", type=non_empty, metavar="COL", help="the column that holds the slider values")
    p.add_argument("--replace", action="store_true", help="replace an existing cohort (all of it)")
    p.add_argument("--clip", action="store_true",
                   help="clip values just outside the slider range (within 10%% of its width; count reported)")
    p.add_argument("--missing-codes", type=number_list, default=(), metavar="V[,V]",
                   help="values that mean no answer (e.g. -99,999 from SPSS): read as missing, counted")
    p.add_argument("--confirm-range", action="store_true",
                   help="add although every value lies within [0, 1] under a slider range of 10 or more")
    p.add_argument("--key-out", metavar="FILE", type=output_path,
                   help="with --drop-personal: write the pseudonym key (original_id,pseudonym) to this new file, "
                        "outside the project")
    p.add_argument("--drop-personal", action="store_true",
                   help="leave personal data out (columns and values); personal rater ids become R001, R002, ...")
    flags = p.add_mutually_exclusive_group()
    flags.add_argument("--simulated", action="store_true",
                       help="the file holds simulated ratings (flagged SIMULATED in every output)")
    flags.add_argument("--declare-real", metavar="REASON",
                       help="add as real data although it resembles the simulator's output (stated in reports)")
    p.add_argument("--invalid-answers", choices=("refuse", "missing"), default="refuse",
                   help="a demographic answer outside the codebook's range or options: refuse the export (default) "
                        "or keep it as missing (counted)")
    p.add_argument("--max-mb", type=positive_int, default=256, metavar="MB",
                   help="largest file (an .xlsx: unpacked) to read, in MB (default 256)")
    p.add_argument("--max-cells", type=positive_int, default=5_000_000, metavar="N",
                   help="most cells of a sheet to read (default 5000000)")
    p.add_argument("--max-columns", type=positive_int, default=10_000, metavar="N",
                   help="most columns of a header to read (default 10000)")
    for flag in ("lab", "site", "date", "notes"):
        p.add_argument(f"--{flag}", default="", help=f"cohort.toml {flag}")
    c.add("list", list_cohorts, "hlstudy cohort list", "list cohorts with counts and whether they are simulated",
          cohort)
    p = c.add("remove", remove, "hlstudy cohort remove lab-c-2072",
              "remove a cohort (in one step; kept under ratings/.removed/ for `cohort restore`; asks on a terminal)",
              cohort)
    p.add_argument("name", metavar="NAME", help="the cohort to remove")
    p.add_argument("--purge", action="store_true", help="delete it for good, with its kept copies (no restore)")
    p.add_argument("--yes", action="store_true", help="do not ask (for scripts; without a terminal it is needed)")
    p = c.add("restore", restore, "hlstudy cohort restore lab-c-2072",
              "bring back the last removed copy of a cohort (ratings/.removed/NAME-<time>/)", cohort)
    p.add_argument("name", metavar="NAME", help="the cohort to restore")
    p = c.add("rename", rename, "hlstudy cohort rename lab-c-2072 lab-c-2027",
              "rename a cohort (its folder and its cohort.toml, in one step)", cohort)
    p.add_argument("name", metavar="NAME", help="the cohort's name now")
    p.add_argument("new_name", metavar="NEW", help="its new name")


def remove(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.cohorts.manage import removal_question, remove_cohort
    from hlstudy.errors import HlstudyError

    if not args.yes:
        question = removal_question(paths, args.name, args.purge)
        if not sys.stdin.isatty():
            raise HlstudyError(f"{question.rstrip('? ')}: pass --yes to remove it without a terminal to ask on")
        answer = input(f"{question} [y/N] ").strip().lower()
        if answer not in ("y", "yes"):
            print(f"kept cohort {args.name!r}: nothing was removed")
            return 0
    print(remove_cohort(paths, args.name, purge=args.purge).summary())
    return 0


def restore(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.cohorts.manage import restore_cohort

    print(restore_cohort(paths, args.name).summary())
    return 0


def rename(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.cohorts.manage import rename_cohort

    print(rename_cohort(paths, args.name, args.new_name).summary())
    return 0


#: What ``cohort add --task`` takes: the paper's slider ratings, or a human-or-robot study.
TASKS = ("rating", "forced-choice")
#: Options of ``cohort add`` that only a rating export has (refused with --task forced-choice).
RATING_ONLY = {"format": "auto", "map": None, "questionnaire": None, "questionnaire_map": None, "value_column": None,
               "clip": False, "missing_codes": (), "confirm_range": False, "min_trials": 0}


def add(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.cohorts.formats import ReadOptions
    from hlstudy.cohorts.formats.text import ReadLimits
    from hlstudy.cohorts.intake import Metadata, add_cohort

    limits = ReadLimits(max_bytes=args.max_mb * 2**20, max_cells=args.max_cells, max_columns=args.max_columns)
    if args.task == "forced-choice":
        return _add_forced_choice(args, paths, limits)
    reading = ReadOptions(character_map=args.map, questionnaire_map=args.questionnaire_map, sheet=args.sheet,
                          rater_column=args.rater_column, value_column=args.value_column, format=args.format,
                          limits=limits)
    report = add_cohort(paths, args.source, args.name, args.raw_min, args.raw_max, questionnaire=args.questionnaire,
                        reading=reading, metadata=Metadata(args.lab, args.site, args.date, args.notes),
                        replace=args.replace, clip=args.clip, drop_personal=args.drop_personal,
                        simulated=args.simulated, declare_real=args.declare_real or "",
                        invalid_answers=args.invalid_answers, allow_duplicate=args.allow_duplicate,
                        min_trials=args.min_trials, missing_codes=args.missing_codes,
                        confirm_range=args.confirm_range, key_out=args.key_out)
    print(report.summary())
    for warning in report.warnings:
        print(f"hlstudy: warning: {warning}", file=sys.stderr)
    return 0


def _add_forced_choice(args: argparse.Namespace, paths: ProjectPaths, limits) -> int:
    from hlstudy.cohorts.forced_choice import add_forced_choice_cohort
    from hlstudy.cohorts.formats import ReadOptions
    from hlstudy.cohorts.intake import Metadata
    from hlstudy.errors import HlstudyError

    given = [f"--{k.replace('_', '-')}" for k, default in RATING_ONLY.items() if getattr(args, k) != default]
    if given:
        raise HlstudyError(f"{', '.join(given)}: not for --task forced-choice (these read slider ratings); a "
                           "forced-choice export has one answer per row or trial")
    report = add_forced_choice_cohort(paths, args.source, args.name, raw_min=args.raw_min, raw_max=args.raw_max,
                                      reading=ReadOptions(rater_column=args.rater_column, sheet=args.sheet,
                                                          limits=limits),
                                      metadata=Metadata(args.lab, args.site, args.date, args.notes),
                                      replace=args.replace, drop_personal=args.drop_personal,
                                      simulated=args.simulated, declare_real=args.declare_real or "",
                                      allow_duplicate=args.allow_duplicate, invalid_answers=args.invalid_answers,
                                      key_out=args.key_out)
    print(report.summary())
    for warning in report.warnings:
        print(f"hlstudy: warning: {warning}", file=sys.stderr)
    return 0


def list_cohorts(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.cohorts.overview import cohort_overview

    overview, problems = cohort_overview(paths)
    if overview.empty:
        print(f"no cohorts under {paths.ratings}")
    else:
        overview["simulated"] = overview["simulated"].map({True: "SIMULATED", False: "real"})
        overview["questionnaire"] = overview["questionnaire"].map({True: "yes", False: "no"})
        if (overview["kind"] == "rating").all():  # the columns of a project without forced-choice cohorts
            overview = overview.drop(columns=["kind", "answers"])
        print(overview.to_string(index=False))
    for problem in problems:
        print(f"not read: {problem}", file=sys.stderr)
    from hlstudy.cohorts.manage import kept_copies

    kept = kept_copies(paths)
    if kept:
        print(f"removed, restorable with `hlstudy cohort restore NAME`: {', '.join(p.name for p in kept)}")
    return 0


def add_simulate(c: Commands) -> None:
    from hlstudy.cohorts.simulate import SIMULATED_COHORT, SimulationParameters
    from hlstudy.cohorts.simulate_forced_choice import SIMULATED_FORCED_CHOICE, ForcedChoiceParameters

    simulation = SimulationParameters()
    p = c.add("simulate", simulate, "hlstudy simulate --name simulated-paper --replace")
    p.add_argument("--task", choices=TASKS, default="rating",
                   help="rating: the slider cohort calibrated to the paper (default); forced-choice: a human-or-robot "
                        f"cohort ({SIMULATED_FORCED_CHOICE}, {ForcedChoiceParameters().n_raters} raters by default)")
    p.add_argument("--name", help=f"cohort name (default: {SIMULATED_COHORT}; {SIMULATED_FORCED_CHOICE})")
    p.add_argument("--raters", type=rater_count,
                   help=f"number of raters (2-100000; default {simulation.n_raters}, forced choice "
                        f"{ForcedChoiceParameters().n_raters})")
    p.add_argument("--seed", type=seed_int, help="random seed (default: the committed cohort's)")
    p.add_argument("--replace", action="store_true", help="overwrite an existing cohort")


def simulate(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from dataclasses import replace

    from hlstudy.cohorts.simulate import SIMULATED_COHORT, SimulationParameters, write_simulated_cohort
    from hlstudy.cohorts.simulate_forced_choice import (
        SIMULATED_FORCED_CHOICE,
        ForcedChoiceParameters,
        write_simulated_forced_choice,
    )
    from hlstudy.display import counted

    forced = args.task == "forced-choice"
    params = ForcedChoiceParameters() if forced else SimulationParameters()
    params = replace(params, n_raters=args.raters or params.n_raters,
                     seed=args.seed if args.seed is not None else params.seed)
    name = args.name or (SIMULATED_FORCED_CHOICE if forced else SIMULATED_COHORT)
    write = write_simulated_forced_choice if forced else write_simulated_cohort
    for path in write(paths, name, params, replace_existing=args.replace):
        print(f"wrote {path}")
    print(f"SIMULATED {'forced-choice ' if forced else ''}cohort {name!r}: {counted(params.n_raters, 'rater')}, "
          f"seed {params.seed}")
    return 0


def add_ratings(c: Commands) -> None:
    ratings = c.group("ratings", "Descriptive results of ratings and questionnaires.",
                      "hlstudy ratings describe --json")
    p = c.add("describe", describe, "hlstudy ratings describe --cohort simulated-paper --json",
              "overall, per-rater, per-case, per-character statistics; Tables III and IV", ratings)
    add_cohort_options(p)
    add_output_options(p)


def describe(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.analyses.describe import questionnaire_summary
    from hlstudy.products.ratings import describe_json, describe_tables
    from hlstudy.tables import write_tables

    folder = requested_folder(args, paths)  # an unusable --out fails before any work
    chosen = study(args, paths)
    questionnaire = questionnaire_summary(chosen)
    if args.json:
        print_json(describe_json(chosen.ratings, questionnaire))
        return 0
    tables = describe_tables(chosen.ratings, questionnaire)
    if folder is None:
        print_tables(tables)
        return 0
    print_written(write_tables(tables, folder))
    return 0


def add_forced_choice(c: Commands) -> None:
    from hlstudy.cli.options import add_dataset_option

    p = c.add("forced-choice", forced_choice, "hlstudy forced-choice --cohort simulated-forced-choice --out results/")
    add_cohort_options(p)
    add_output_options(p)
    add_dataset_option(p)


def forced_choice(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.cli.options import dataset
    from hlstudy.cohorts.forced_choice import load_forced_choice
    from hlstudy.data import load_generated
    from hlstudy.kinematics.features import feature_tables
    from hlstudy.products.forced_choice import (
        forced_choice_results,
        forced_choice_tables,
        write_forced_choice_outputs,
    )

    state = dataset(args, paths)
    folder = requested_folder(args, paths, state)
    answers = load_forced_choice(args.cohort, project=paths, allow_mixed=args.allow_mixed)
    result, link = forced_choice_results(answers, feature_tables(load_generated(paths.generated))[0])
    if args.json:
        from hlstudy.products.forced_choice import forced_choice_payload

        print_json(forced_choice_payload(result, link), state)
        return 0
    if folder is None:
        print_tables(forced_choice_tables(result, link))
        return 0
    print_written(write_forced_choice_outputs(result, link, folder)[0])
    return 0


PARSERS = {"cohort": add_cohort, "simulate": add_simulate, "ratings": add_ratings, "forced-choice": add_forced_choice}
