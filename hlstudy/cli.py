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


# ---------------------------------------------------------------- cohorts
def cmd_cohort_add(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.cohorts.folders import add_cohort

    report = add_cohort(paths, args.source, args.name, args.raw_min, args.raw_max,
                        questionnaire=args.questionnaire, replace=args.replace, clip=args.clip,
                        drop_personal=args.drop_personal, simulated=args.simulated, lab=args.lab, site=args.site,
                        date=args.date, notes=args.notes, fmt=args.format, character_map=args.map,
                        questionnaire_map=args.questionnaire_map, sheet=args.sheet, rater_column=args.rater_column,
                        value_column=args.value_column, declare_real=args.declare_real or "")
    print(report.describe())
    for warning in report.warnings:
        print(f"hlstudy: warning: {warning}", file=sys.stderr)
    return 0


def cmd_cohort_list(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.cohorts.folders import cohort_overview

    overview, problems = cohort_overview(paths)
    if overview.empty:
        print(f"no cohorts under {paths.ratings}")
    else:
        overview["simulated"] = overview["simulated"].map({True: "SIMULATED", False: "real"})
        overview["questionnaire"] = overview["questionnaire"].map({True: "yes", False: "no"})
        print(overview.to_string(index=False))
    for problem in problems:
        print(f"not read: {problem}", file=sys.stderr)
    return 0


def cmd_simulate(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from dataclasses import replace

    from hlstudy.cohorts.simulate import SimulationParameters, write_simulated_cohort

    params = SimulationParameters()
    params = replace(params, n_raters=args.raters, seed=args.seed if args.seed is not None else params.seed)
    for path in write_simulated_cohort(paths, args.name, params, replace_existing=args.replace):
        print(f"wrote {path}")
    print(f"SIMULATED cohort {args.name!r}: {params.n_raters} raters, seed {params.seed}")
    return 0


def cmd_ratings_describe(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.cohorts import load_study
    from hlstudy.cohorts.describe import describe_json, describe_tables
    from hlstudy.tables import write_tables

    study = load_study(paths, args.cohort, allow_mixed=args.allow_mixed)
    questionnaire = study.questionnaire_summary()
    if args.json:
        _print_json(describe_json(study.ratings, questionnaire, study.simulated))
        return 0
    for path in write_tables(describe_tables(study.ratings, questionnaire, study.simulated,
                                             list(study.cohorts)), Path(args.out or paths.figures)):
        print(f"wrote {path}")
    return 0


# ---------------------------------------------------------------- models
def cmd_model(args: argparse.Namespace, paths: ProjectPaths) -> int:
    import pandas as pd

    from hlstudy.cohorts import load_study
    from hlstudy.models import attach_covariates, fit_rating_model, model_json, model_tables
    from hlstudy.models.reliability import rater_icc
    from hlstudy.tables import write_tables

    study = load_study(paths, args.cohort, allow_mixed=args.allow_mixed)
    ratings = study.ratings
    terms = ["case"] + (["cohort"] if ratings["cohort"].nunique() > 1 else [])
    if args.interaction:
        terms.append("case:cohort")
    if args.covariates:
        ratings = attach_covariates(ratings, pd.read_csv(args.covariates), source=args.covariates)
        terms += [t for t in (args.terms or "").split(",") if t]
    result = fit_rating_model(ratings, terms, simulated=study.simulated, bootstrap=args.bootstrap, seed=args.seed)
    icc = rater_icc(ratings)
    if args.json:
        _print_json(model_json(result, icc))
        return 0
    for path in write_tables(model_tables(result, icc, list(study.cohorts)), Path(args.out or paths.figures)):
        print(f"wrote {path}")
    return 0


# ---------------------------------------------------------------- features and link
def cmd_features(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.kinematics.features import write_feature_tables

    which = ("human",) if args.human else ("generated",)
    out = Path(args.out) if args.out else paths.figures / f"features_{which[0]}.csv"
    written = write_feature_tables(paths.human, Path(args.generated_dir or paths.generated), out.parent, which,
                                   window_s=args.window, progress=sys.stderr.isatty())
    main_file = out.parent / f"features_{which[0]}.csv"
    if out != main_file:
        main_file.replace(out)
        written = [out if p == main_file else p for p in written]
    for path in written:
        print(f"wrote {path}")
    return 0


def cmd_link(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.link import link_json, link_study, write_link_outputs

    result, per_char = link_study(paths, args.cohort, args.allow_mixed, args.generated_dir, draws=args.draws)
    if args.json:
        _print_json(link_json(result))
        return 0
    for path in write_link_outputs(result, per_char, Path(args.out or paths.figures)):
        print(f"wrote {path}")
    return 0


# ---------------------------------------------------------------- learner
def cmd_learn(args: argparse.Namespace, paths: ProjectPaths) -> int:
    import time

    from hlstudy.characters import CHAR_IDS, parse_character
    from hlstudy.data.demonstrations import read_demonstration_file
    from hlstudy.learning import (
        LearnerConfig,
        choices_json,
        choose_demonstrations,
        default_jobs,
        learn_characters,
        write_learned,
    )

    config = LearnerConfig(seed=args.seed, init=args.init)
    char_ids = list(CHAR_IDS) if args.all else [parse_character(args.char)]
    if args.json:
        payload = []
        for char_id in char_ids:
            selected, avg, training, n_strokes = choose_demonstrations(
                read_demonstration_file(paths.human_file(char_id)), config)
            payload.append(choices_json(char_id, selected, avg, n_strokes, training))
        _print_json(payload[0] if not args.all else payload)
        return 0
    started = time.perf_counter()
    learned = learn_characters(paths.human, char_ids, config, progress=sys.stderr.isatty(),
                               jobs=args.jobs or default_jobs())
    out = Path(args.out or paths.figures / "learned")
    written = write_learned(learned, out)
    print(f"learned {len(learned)} character(s) in {time.perf_counter() - started:.1f} s; "
          f"wrote {len(written)} files into {out}")
    return 0


# ---------------------------------------------------------------- power
def cmd_power(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.models.power import plan_power

    raters = [int(v) for v in args.raters.split(",") if v.strip()]
    if any(r < 2 for r in raters):
        raise HlstudyError(f"--raters needs counts of at least 2, got {args.raters!r}")
    kind, effect = ("feature", args.feature_effect) if args.feature_effect is not None else ("case", args.case_diff)
    plan = plan_power(paths, raters, effect, kind, feature=args.feature, n_sims=args.sims, alpha=args.alpha,
                      seed=args.seed, cohorts=args.cohort, allow_mixed=args.allow_mixed,
                      progress=sys.stderr.isatty())
    if args.json:
        _print_json(plan.as_json())
        return 0
    for path in plan.write(Path(args.out or paths.figures)):
        print(f"wrote {path}")
    return 0


# ---------------------------------------------------------------- figures
def cmd_figure(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.figures import FIGURES, FigureRequest, render_figure

    if args.list or not args.name:
        width = max(len(n) for n in FIGURES)
        for spec in FIGURES.values():
            char = f" (default --char {spec.default_char})" if spec.default_char else ""
            print(f"{spec.name:<{width}}  {spec.description}{char}")
        return 0
    request = FigureRequest(char_id=args.char, cohorts=args.cohort, participant=args.participant,
                            repetition=args.repetition, allow_mixed=args.allow_mixed)
    for path in render_figure(args.name, paths, Path(args.out or paths.figures), request):
        print(f"wrote {path}")
    return 0


# ---------------------------------------------------------------- report
def cmd_report(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.report import run_report

    return run_report(paths, out=Path(args.out) if args.out else None, force=args.force, cohorts=args.cohort,
                      allow_mixed=args.allow_mixed)


def _add_cohort_options(p: argparse.ArgumentParser) -> None:
    """The options shared by every command that analyses cohorts."""
    p.add_argument("--cohort", action="append", metavar="NAME",
                   help="cohort to include (repeatable; default: every real cohort, else the simulated one)")
    p.add_argument("--allow-mixed", action="store_true", help="allow simulated and real cohorts together")
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.add_argument("--out", metavar="DIR", help="output folder (default: ROOT/figures)")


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

    def group(name: str, help_: str, description: str, example: str):
        """A command with actions of its own (``hlstudy data fetch``): returns their subparsers."""
        p = sub.add_parser(name, help=help_, description=description, epilog=f"Example: {example}")
        return p.add_subparsers(dest=f"{name}_command", required=True, metavar="ACTION")

    data_sub = group(
        "data", "get and check the demonstration dataset", "Get and check the public demonstration dataset.",
                      "hlstudy data fetch --from ../shared/data/demonstrations")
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

    cohort_sub = group(
        "cohort", "add and list rater cohorts", "Add and list rater cohorts (ratings/<cohort>/).",
                      "hlstudy cohort add export.csv --name lab-b --raw-min 0 --raw-max 100")
    p = add("add", cmd_cohort_add,
            "validate a rating export, then copy it into ratings/NAME/ (nothing written on error)",
            "hlstudy cohort add export.csv --name paris-2027 --raw-min 0 --raw-max 1 "
            "--questionnaire answers.csv", cohort_sub)
    p.add_argument("source", metavar="SRC",
                   help="rating export: a file (.csv .tsv .txt .json .xlsx) or a folder of per-participant files")
    p.add_argument("--name", required=True, help="cohort name (folder name: letters, digits, . _ -)")
    p.add_argument("--raw-min", type=float, required=True, help="slider value at the left end ('original font')")
    p.add_argument("--raw-max", type=float, required=True, help="slider value at the right end ('human writing')")
    p.add_argument("--format", default="auto", choices=("auto", "long", "wide", "qualtrics", "jspsych", "psychopy",
                                                         "gforms"),
                   help="export format (default auto: detected, and said which)")
    p.add_argument("--map", metavar="FILE",
                   help="CSV column,character (or stimulus,character) naming what the export calls each character")
    p.add_argument("--questionnaire", metavar="FILE", help="questionnaire answers in a separate file")
    p.add_argument("--questionnaire-map", metavar="FILE", help="CSV column,item mapping export columns onto the "
                                                                "codebook's items")
    p.add_argument("--sheet", metavar="NAME", help="sheet of an .xlsx file (default: the first)")
    p.add_argument("--rater-column", metavar="COL", help="the column that identifies raters")
    p.add_argument("--value-column", metavar="COL", help="the column that holds the slider values")
    p.add_argument("--replace", action="store_true", help="replace an existing cohort (all of it)")
    p.add_argument("--clip", action="store_true", help="clip out-of-range values (count reported)")
    p.add_argument("--drop-personal", action="store_true",
                   help="leave personal data out (columns and values); personal rater ids become R001, R002, ...")
    flags = p.add_mutually_exclusive_group()
    flags.add_argument("--simulated", action="store_true",
                       help="the file holds simulated ratings (flagged SIMULATED in every output)")
    flags.add_argument("--declare-real", metavar="REASON",
                       help="add as real data although it resembles the simulator's output (stated in reports)")
    for flag in ("lab", "site", "date", "notes"):
        p.add_argument(f"--{flag}", default="", help=f"cohort.toml {flag}")
    add("list", cmd_cohort_list, "list cohorts with counts and whether they are simulated",
        "hlstudy cohort list", cohort_sub)

    p = add("simulate", cmd_simulate,
            "write a SIMULATED cohort from the calibrated, seeded generative model",
            "hlstudy simulate --name simulated-paper --replace")
    p.add_argument("--name", default="simulated-paper", help="cohort name (default: simulated-paper)")
    p.add_argument("--raters", type=int, default=21, help="number of raters (default 21)")
    p.add_argument("--seed", type=int, help="random seed (default: the committed cohort's)")
    p.add_argument("--replace", action="store_true", help="overwrite an existing cohort")

    ratings_sub = group(
        "ratings", "descriptive results of the ratings", "Descriptive results of ratings and questionnaires.",
                      "hlstudy ratings describe --json")
    p = add("describe", cmd_ratings_describe,
            "overall, per-rater, per-case, per-character statistics; Tables III and IV",
            "hlstudy ratings describe --cohort simulated-paper --json", ratings_sub)
    _add_cohort_options(p)

    p = add("model", cmd_model,
            "crossed mixed model score ~ case + (1|rater) + (1|character), REML, Satterthwaite df",
            "hlstudy model --covariates features.csv --terms ldlj --json")
    _add_cohort_options(p)
    p.add_argument("--covariates", metavar="FILE", help="CSV of per-character covariates (a character column)")
    p.add_argument("--terms", metavar="NAME[,NAME]", help="covariate columns to add as fixed effects")
    p.add_argument("--interaction", action="store_true", help="add case:cohort")
    p.add_argument("--bootstrap", type=int, default=0, metavar="N", help="parametric-bootstrap LRT with N draws")
    p.add_argument("--seed", type=int, default=1, help="bootstrap seed (default 1)")

    p = add("features", cmd_features,
            "kinematic and force features per trajectory (and per stroke), with a column dictionary",
            "hlstudy features --human --out figures/features_human.csv")
    kind = p.add_mutually_exclusive_group()
    kind.add_argument("--generated", action="store_true", help="the 52 generated trajectories (default)")
    kind.add_argument("--human", action="store_true", help="the 3,142 human demonstrations")
    p.add_argument("--generated-dir", metavar="DIR", help="folder of RL_*.csv files (e.g. a retrained set)")
    p.add_argument("--window", type=float, default=0.21, metavar="S",
                   help="Savitzky-Golay window in seconds (default 0.21)")
    p.add_argument("--out", metavar="FILE", help="CSV to write (default: ROOT/figures/features_<kind>.csv)")

    p = add("link", cmd_link,
            "which features explain the ratings: crossed model per feature, BH, Spearman with bootstrap CI",
            "hlstudy link --cohort simulated-paper --json")
    _add_cohort_options(p)
    p.add_argument("--generated-dir", metavar="DIR", help="folder of RL_*.csv files (default: the published set)")
    p.add_argument("--draws", type=int, default=2000, help="bootstrap draws for the Spearman CI (default 2000)")

    p = add("learn", cmd_learn,
            "retrain the GMM+GMR learner: 100 Hz trajectories in the published CSV format",
            "hlstudy learn --all --out retrained/ && hlstudy tables --generated retrained/")
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--char", metavar="ID", help="one character (any spelling: E_Uppercase, e_lower)")
    which.add_argument("--all", action="store_true", help="all 52 characters")
    p.add_argument("--seed", type=int, default=0, help="random seed (used by --init kmeans; default 0)")
    p.add_argument("--init", choices=("time", "kmeans"), default="time",
                   help="EM start: time-binned (deterministic, default) or seeded k-means restarts")
    p.add_argument("--jobs", type=int, help="worker processes (default: the CPUs this process may use)")
    p.add_argument("--json", action="store_true", help="print the selection and training set; write nothing")
    p.add_argument("--out", metavar="DIR", help="output folder (default: ROOT/figures/learned)")

    p = add("power", cmd_power,
            "simulation-based power of the next cohort from the fitted crossed model",
            "hlstudy power --raters 10,21,42 --case-diff 3 --sims 500")
    _add_cohort_options(p)
    p.add_argument("--raters", default="10,21,42", help="rater counts to plan for (default 10,21,42)")
    effect = p.add_mutually_exclusive_group()
    effect.add_argument("--case-diff", type=float, default=3.0, metavar="POINTS",
                        help="uppercase - lowercase difference to detect (default 3 points)")
    effect.add_argument("--feature-effect", type=float, metavar="POINTS",
                        help="per-SD effect of a character feature to detect (points)")
    p.add_argument("--feature", metavar="NAME",
                   help="feature whose values the effect multiplies (default: a seeded normal covariate)")
    p.add_argument("--sims", type=int, default=200, help="simulated cohorts per rater count (default 200)")
    p.add_argument("--alpha", type=float, default=0.05, help="significance level (default 0.05)")
    p.add_argument("--seed", type=int, default=20261215, help="random seed (default 20261215)")

    p = add("figure", cmd_figure, "draw one paper figure as PDF and PNG (--list shows them)",
            "hlstudy figure generated --char E_Uppercase --out figures/")
    p.add_argument("name", nargs="?", metavar="NAME", help="figure name (see --list)")
    p.add_argument("--list", action="store_true", help="list the figures and what they show")
    p.add_argument("--char", metavar="ID", help="character for trajectory figures (any spelling: E_Uppercase, e_lower)")
    p.add_argument("--cohort", action="append", metavar="NAME",
                   help="cohort to include (repeatable; default: every real cohort, else the simulated one)")
    p.add_argument("--allow-mixed", action="store_true", help="allow simulated and real cohorts together")
    p.add_argument("--participant", type=int, default=2, help="demonstration figure: participant (default 2)")
    p.add_argument("--repetition", type=int, default=2, help="demonstration figure: repetition (default 2)")
    p.add_argument("--out", metavar="DIR", help="output folder (default: ROOT/figures)")

    p = add("report", cmd_report, "regenerate every table and figure into figures/",
            "hlstudy report --force")
    p.add_argument("--out", metavar="DIR", help="output folder (default: ROOT/figures)")
    p.add_argument("--force", action="store_true", help="redo every step")
    p.add_argument("--cohort", action="append", metavar="NAME",
                   help="cohort to analyse (repeatable; default: every real cohort, else the simulated one)")
    p.add_argument("--allow-mixed", action="store_true", help="combine simulated and real cohorts")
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
