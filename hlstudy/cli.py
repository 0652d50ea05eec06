"""The ``hlstudy`` command line: one subcommand per capability, ``--help`` on each.

One error boundary (:func:`main`): a user error is one line on stderr and exit status 2;
Ctrl-C says "interrupted" and exits 130 (every file is written atomically, so nothing is
left half-written); a closed pipe (``| head``) exits quietly with 141; an unexpected error
prints a one-line summary, exit 1, and its traceback only with ``--debug`` (or
``HLSTUDY_DEBUG=1``).  Every command that reads ``demonstrations/`` verifies it against the
manifest first; every command that writes goes through :class:`hlstudy.outputs.OutputFolder`.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from hlstudy.errors import HlstudyError
from hlstudy.paths import ProjectPaths

Handler = Callable[[argparse.Namespace, ProjectPaths], int]
EXIT_USER_ERROR = 2
EXIT_INTERNAL_ERROR = 1
EXIT_INTERRUPTED = 130
EXIT_BROKEN_PIPE = 141


def _paths(args: argparse.Namespace) -> ProjectPaths:
    root = args.root or os.environ.get("HLSTUDY_ROOT") or Path.cwd()
    return ProjectPaths.at(root, args.data_dir or os.environ.get("HLSTUDY_DATA_DIR") or None)


def _dataset(args: argparse.Namespace, paths: ProjectPaths):
    """The dataset's state, verified before anything is computed from it."""
    from hlstudy.data.fetch import dataset_state

    return dataset_state(paths, getattr(args, "allow_modified_data", False))


def _folder(args: argparse.Namespace, paths: ProjectPaths, dataset=None, out: str | Path | None = None):
    """Where a command writes: ``--out`` (default ``figures/``), never into the inputs."""
    from hlstudy.outputs import project_output_folder

    return project_output_folder(paths, out if out is not None else args.out, overwrite=args.overwrite,
                                 modified_dataset=bool(dataset and dataset.modified))


def output_path(text: str) -> str:
    """argparse type: a non-empty path."""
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


def _print_json(payload: object, dataset=None) -> None:
    if dataset is not None and dataset.modified and isinstance(payload, dict):
        payload = {"dataset": "MODIFIED DATASET", **payload}
    json.dump(payload, sys.stdout, indent=2, allow_nan=True)
    sys.stdout.write("\n")


def _print_written(paths: list[Path]) -> None:
    for path in paths:
        print(f"wrote {path}")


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

    _dataset(args, paths)
    quirks = find_time_quirks(load_demonstrations(paths.human))
    print(quirks.to_string(index=False) if len(quirks) else "no time quirks")
    return 0


# ---------------------------------------------------------------- tables
def cmd_tables(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.data import load_demonstrations, load_generated
    from hlstudy.data.summary import dataset_summaries
    from hlstudy.report.steps.tables import dataset_tables
    from hlstudy.tables import write_tables

    dataset = _dataset(args, paths)
    folder = None if args.json else _folder(args, paths, dataset)
    generated = load_generated(Path(args.generated) if args.generated else paths.generated)
    summaries = dataset_summaries(load_demonstrations(paths.human), generated)
    if folder is None:
        _print_json(summaries, dataset)
        return 0
    _print_written(write_tables(dataset_tables(summaries), folder))
    return 0


# ---------------------------------------------------------------- cohorts
def cmd_cohort_add(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.cohorts.intake import add_cohort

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


def _study(args: argparse.Namespace, paths: ProjectPaths):
    from hlstudy.cohorts import load_study

    return load_study(paths, args.cohort, allow_mixed=args.allow_mixed)


def cmd_ratings_describe(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.report.steps.ratings import describe_json, describe_tables
    from hlstudy.tables import write_tables

    folder = None if args.json else _folder(args, paths)  # an unusable --out fails before any work
    study = _study(args, paths)
    questionnaire = study.questionnaire_summary()
    if folder is None:
        _print_json(describe_json(study.ratings, questionnaire))
        return 0
    _print_written(write_tables(describe_tables(study.ratings, questionnaire), folder))
    return 0


# ---------------------------------------------------------------- models
def _read_covariates(path: str | Path):
    """A per-character covariate CSV (a character column and numeric columns)."""
    import pandas as pd

    from hlstudy.errors import InputFileError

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


def cmd_model(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.models import attach_covariates, fit_rating_model
    from hlstudy.models.reliability import rater_icc
    from hlstudy.report.steps.model import model_json, model_tables
    from hlstudy.tables import write_tables

    if args.terms and not args.covariates:
        raise HlstudyError("--terms names covariate columns: pass them with --covariates FILE")
    folder = None if args.json else _folder(args, paths)
    ratings = _study(args, paths).ratings
    terms = ["case"] + (["cohort"] if ratings["cohort"].nunique() > 1 else [])
    if args.interaction:
        terms.append("case:cohort")
    if args.covariates:
        ratings = attach_covariates(ratings, _read_covariates(args.covariates), source=args.covariates)
        terms += [t for t in (args.terms or "").split(",") if t]
    if args.family == "ordbeta":
        from hlstudy.models import mixed_model
        from hlstudy.report.steps.model import ordbeta_tables

        if args.bootstrap:
            raise HlstudyError("--bootstrap is a test of the Gaussian model: leave it out with --family ordbeta")
        model = mixed_model(ratings, dv="score", fixed=terms, groups=("rater_key", "char_id"), family="ordbeta")
        if folder is None:
            _print_json(model.as_dict())
            return 0
        _print_written(write_tables(ordbeta_tables(model), folder))
        return 0
    result = fit_rating_model(ratings, terms, bootstrap=args.bootstrap, seed=args.seed,
                              char_by_cohort=args.char_by_cohort)
    icc = rater_icc(ratings)
    if folder is None:
        _print_json(model_json(result, icc))
        return 0
    _print_written(write_tables(model_tables(result, icc), folder))
    return 0


def cmd_likert(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.cohorts.describe import MODEL_TABLES, questionnaire_model

    study = _study(args, paths)
    likert = study.likert
    if not len(likert):
        raise HlstudyError(f"no questionnaire answers in {', '.join(study.cohorts)}: nothing to model")
    table = MODEL_TABLES[args.table]
    if table is not None and not (likert["table"] == table).any():
        raise HlstudyError(f"no answers to the items of Table {args.table} in {', '.join(study.cohorts)}")
    model = questionnaire_model(likert, args.table, study.codebook or None, nagq=args.nagq)
    if args.json:
        _print_json({"table": args.table, **model.as_dict()})
    else:
        print(model.summary())
    return 0


def cmd_stimuli(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.data import load_generated
    from hlstudy.parallel import default_jobs
    from hlstudy.stimuli import stimulus_set

    dataset = None if args.from_dir else _dataset(args, paths)
    folder = _folder(args, paths, dataset, args.out or paths.root / "stimuli")
    generated = load_generated(Path(args.from_dir) if args.from_dir else paths.generated)
    files, legend_png, about = stimulus_set(generated, fmt=args.format, size_px=args.size, fps=args.fps,
                                            jobs=default_jobs(), progress=sys.stderr.isatty())
    earlier = _listed_files(folder, "stimuli.json")
    for char, data in files.items():
        folder.write_bytes(about["characters"][char]["file"], data)
    folder.write_bytes("legend.png", legend_png)
    folder.write_json("stimuli.json", about)
    _remove_stale(folder, earlier, set(about["files"]), "stimulus set")
    print(f"wrote {len(files)} stimuli, the force legend and stimuli.json into {folder.path}")
    return 0


def cmd_experiment_build(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy import __version__
    from hlstudy.cohorts.questionnaires import read_codebook
    from hlstudy.errors import InputFileError
    from hlstudy.experiment.build import (
        Texts,
        default_consent,
        experiment_files,
        questionnaire_pages,
        unedited_placeholders,
    )
    from hlstudy.experiment.jspsych import jspsych_files
    from hlstudy.experiment.stimulus_folder import read_stimulus_folder

    codebook = read_codebook(Path(args.codebook) if args.codebook else paths.codebook)
    if args.consent:
        try:
            consent = Path(args.consent).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise InputFileError(Path(args.consent), f"cannot read the consent text: {exc}") from None
        if not consent.strip():
            raise InputFileError(Path(args.consent), "the consent text is empty (start from `hlstudy experiment "
                                                     "consent`)")
    else:
        consent = default_consent()
    dataset = None if args.stimuli else _dataset(args, paths)
    folder = _folder(args, paths, dataset, args.out or paths.root / "experiment")
    jspsych = jspsych_files(source=Path(args.jspsych_from) if args.jspsych_from else None)
    if args.stimuli:
        stimuli, about = read_stimulus_folder(args.stimuli)
    else:
        from hlstudy.data import load_generated
        from hlstudy.parallel import default_jobs
        from hlstudy.stimuli import stimulus_set

        by_character, legend_png, about = stimulus_set(load_generated(paths.generated), jobs=default_jobs(),
                                                       progress=sys.stderr.isatty())
        stimuli = {about["characters"][c]["file"]: data for c, data in by_character.items()}
        stimuli["legend.png"] = legend_png
    files = experiment_files(stimuli, about, codebook, jspsych, texts=Texts(consent=consent),
                             practice=args.practice, name=args.name, wait_for_drawing=args.wait_for_drawing,
                             version=__version__)
    earlier = _listed_files(folder, "experiment.json")
    for name, data in files.items():
        folder.write_bytes(name, data)
    _remove_stale(folder, earlier, set(files), "build")
    n_characters = len(about["characters"])
    print(f"wrote the experiment into {folder.path}: {n_characters} characters ({about['format'].upper()}), "
          f"{args.practice} practice trial(s), {sum(len(p['items']) for p in questionnaire_pages(codebook))} "
          "questionnaire items, jsPsych from the npm registry (pinned, integrity checked)")
    read_with = json.loads(files["experiment.json"])["read_with"]  # the slider range is the build's
    print(f"open {folder.path / 'index.html'}?participant=P01 or host the folder (HOW-TO-RUN.md); read the data "
          f"with: {read_with}")
    left = unedited_placeholders(consent)
    if left:
        print(f"note: the consent text still has {len(left)} template placeholder(s) such as {left[0]}: copy "
              "hlstudy's template (hlstudy experiment consent > consent.html), edit it, and build with "
              "--consent consent.html", file=sys.stderr)
    return 0


def _listed_files(folder, listing: str) -> set[str]:
    """What an earlier run wrote into this folder, as its own listing (``experiment.json``,
    ``stimuli.json``: a ``files`` list) says, if hlstudy wrote that listing and nobody changed it."""
    try:
        listed = json.loads((folder.path / listing).read_text(encoding="utf-8")).get("files", [])
    except (OSError, UnicodeDecodeError, ValueError, AttributeError):
        return set()
    return {name for name in listed if isinstance(name, str)} if folder.owns(listing) else set()


def _remove_stale(folder, earlier: set[str], written: set[str], what: str) -> None:
    stale = [name for name in sorted(earlier - written) if folder.remove(name)]
    if stale:
        print(f"removed {len(stale)} file(s) of the earlier {what} that this one does not have (e.g. {stale[0]})")


def cmd_experiment_consent(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.experiment.build import default_consent

    sys.stdout.write(default_consent())
    return 0


def cmd_power(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.data import load_generated
    from hlstudy.kinematics.features import FEATURE_DICTIONARY
    from hlstudy.models.power import power_analysis
    from hlstudy.report.steps.power import feature_covariate, write_power

    if args.feature and args.feature_effect is None:
        raise HlstudyError("--feature names the feature whose effect --feature-effect POINTS sets: pass both")
    if args.feature and args.feature not in FEATURE_DICTIONARY:
        raise HlstudyError(f"unknown feature {args.feature!r}; see features_dictionary.csv")
    kind, effect = ("feature", args.feature_effect) if args.feature_effect is not None else ("case", args.case_diff)
    dataset = _dataset(args, paths) if kind == "feature" else None
    folder = None if args.json else _folder(args, paths, dataset)
    ratings = _study(args, paths).ratings
    covariate = feature_covariate(load_generated(paths.generated), args.feature) if args.feature else None
    result = power_analysis(ratings, n_raters=args.raters, effect=effect, kind=kind, covariate=covariate,
                            feature=args.feature, n_sims=args.sims, alpha=args.alpha, seed=args.seed,
                            progress=sys.stderr.isatty())
    if folder is None:
        _print_json(result.as_json(), dataset)
        return 0
    _print_written(write_power(result, folder))
    return 0


# ---------------------------------------------------------------- features and link
def cmd_features(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.data import load_demonstrations, load_generated
    from hlstudy.report.steps.features import compute_features, write_feature_tables

    if args.human and args.generated_dir:
        raise HlstudyError("--generated-dir names generated trajectories; --human computes the human ones")
    dataset = _dataset(args, paths)
    folder = _folder(args, paths, dataset)
    generated = None if args.human else load_generated(Path(args.generated_dir or paths.generated))
    tables = compute_features(load_demonstrations(paths.human), generated, args.window, include_human=args.human,
                              progress=sys.stderr.isatty())
    written, _ = write_feature_tables(tables, folder, args.window)
    _print_written(written)
    return 0


def cmd_link(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.data import load_demonstrations, load_generated
    from hlstudy.kinematics.features import feature_tables, generated_feature_table
    from hlstudy.link import link_features
    from hlstudy.parallel import default_jobs
    from hlstudy.report.steps.link import link_json, write_link_outputs

    dataset = _dataset(args, paths)
    folder = None if args.json else _folder(args, paths, dataset)
    ratings = _study(args, paths).ratings
    generated = load_generated(Path(args.generated_dir or paths.generated))  # a bad folder fails before any work
    human, _ = feature_tables(load_demonstrations(paths.human), jobs=default_jobs())
    features, _ = generated_feature_table(generated, human)
    result = link_features(ratings, features, draws=args.draws, jobs=default_jobs())
    if folder is None:
        _print_json(link_json(result), dataset)
        return 0
    _print_written(write_link_outputs(result, folder)[0])
    return 0


# ---------------------------------------------------------------- learner
def cmd_learn(args: argparse.Namespace, paths: ProjectPaths) -> int:
    import time

    from hlstudy.characters import CHAR_IDS, parse_character
    from hlstudy.data import load_demonstrations
    from hlstudy.learning import LearnerConfig, choices_json, choose_demonstrations, default_jobs, learn_characters
    from hlstudy.report.steps.learner import write_learned

    dataset = _dataset(args, paths)
    config = LearnerConfig(seed=args.seed, init=args.init, clock=args.clock)
    char_ids = list(CHAR_IDS) if args.all else [parse_character(args.char)]
    demonstrations = load_demonstrations(paths.human, characters=char_ids)
    if args.json:
        payload = []
        for char_id, frame in demonstrations.groupby("char_id", observed=True, sort=True):
            selected, avg, training, n_strokes = choose_demonstrations(frame, config)
            payload.append(choices_json(str(char_id), selected, avg, n_strokes, training))
        _print_json(payload[0] if not args.all else payload, dataset)
        return 0
    folder = _folder(args, paths, dataset, args.out or paths.figures / "learned")
    started = time.perf_counter()
    learned = learn_characters(demonstrations, char_ids, config=config, progress=sys.stderr.isatty(),
                               jobs=args.jobs or default_jobs())
    written = write_learned(learned, folder)
    print(f"learned {len(learned)} character(s) in {time.perf_counter() - started:.1f} s; "
          f"wrote {len(written)} files into {folder.path}")
    return 0


# ---------------------------------------------------------------- figures
def cmd_figure(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.report.steps.figures import FIGURES, FigureRequest, render_figure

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
    dataset = _dataset(args, paths) if FIGURES[args.name].reads_dataset else None
    folder = _folder(args, paths, dataset)
    request = FigureRequest(char_id=args.char, cohorts=args.cohort, participant=args.participant,
                            repetition=args.repetition, allow_mixed=args.allow_mixed)
    _print_written(render_figure(args.name, paths, folder, request))
    return 0


# ---------------------------------------------------------------- report
def cmd_report(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.report import run_report

    return run_report(paths, out=Path(args.out) if args.out else None, force=args.force, cohorts=args.cohort,
                      allow_mixed=args.allow_mixed, overwrite=args.overwrite,
                      allow_modified_data=args.allow_modified_data)


# ---------------------------------------------------------------- option types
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


# ---------------------------------------------------------------- the parser
class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``hlstudy model: error: ... (see hlstudy model --help)``)."""

    def error(self, message: str):  # noqa: D102 - argparse's hook
        self.exit(EXIT_USER_ERROR, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _add_cohort_options(p: argparse.ArgumentParser, json_option: bool = True) -> None:
    """The options shared by every command that analyses cohorts."""
    p.add_argument("--cohort", action="append", type=non_empty, metavar="NAME",
                   help="cohort to include (repeatable; default: every real cohort, else the simulated one)")
    p.add_argument("--allow-mixed", action="store_true", help="allow simulated and real cohorts together")
    if json_option:
        p.add_argument("--json", action="store_true", help="print the results as JSON")


def _add_output_options(p: argparse.ArgumentParser, default: str = "ROOT/figures") -> None:
    p.add_argument("--out", metavar="DIR", type=output_path,
                   help=f"output folder (default: {default}; never inside ratings/, questionnaires/ or "
                        "demonstrations/)")
    p.add_argument("--overwrite", action="store_true", help="replace files there that hlstudy did not write")


def _add_dataset_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--allow-modified-data", action="store_true",
                   help="analyse a dataset that differs from the published one (outputs say MODIFIED DATASET)")


class _Commands:
    """Adds subcommands with a help text and an example each."""

    def __init__(self, sub) -> None:
        self.sub = sub

    def add(self, name: str, handler: Handler, help_: str, example: str, parent=None) -> argparse.ArgumentParser:
        p = (parent or self.sub).add_parser(name, help=help_, description=help_, epilog=f"Example: {example}",
                                            formatter_class=argparse.RawDescriptionHelpFormatter)
        p.set_defaults(handler=handler)
        return p

    def group(self, name: str, help_: str, description: str, example: str):
        """A command with actions of its own (``hlstudy data fetch``): returns their subparsers."""
        p = self.sub.add_parser(name, help=help_, description=description, epilog=f"Example: {example}")
        return p.add_subparsers(dest=f"{name}_command", required=True, metavar="ACTION")


def _data_commands(c: _Commands) -> None:
    data = c.group("data", "get and check the demonstration dataset", "Get and check the public demonstration "
                   "dataset.", "hlstudy data fetch --from ../shared/data/demonstrations")
    p = c.add("fetch", cmd_data_fetch, "download the pinned dataset (or copy it with --from) and verify every checksum",
              "hlstudy data fetch --from ../shared/data/demonstrations", data)
    p.add_argument("--from", dest="source", metavar="DIR", type=output_path,
                   help="copy from a local folder with human/ and generated/ (default: $HLSTUDY_DATA_FROM, else "
                        "download)")
    p.add_argument("--force", action="store_true", help="fetch again even if already verified")
    c.add("verify", cmd_data_verify, "check the dataset folder against MANIFEST.sha256", "hlstudy data verify", data)
    p = c.add("quirks", cmd_data_quirks, "list trajectories with time resets or a non-zero start",
              "hlstudy data quirks", data)
    _add_dataset_option(p)
    p = c.add("tables", cmd_tables, "Tables I and II (and paper-vs-files comparisons) from the raw files",
              "hlstudy tables --json")
    p.add_argument("--json", action="store_true", help="print the summaries as JSON instead")
    _add_output_options(p)
    _add_dataset_option(p)
    p.add_argument("--generated", metavar="DIR", type=output_path,
                   help="folder of generated RL_*.csv files (e.g. a retrained set)")


def _cohort_commands(c: _Commands) -> None:
    from hlstudy.cohorts.simulate import SIMULATED_COHORT, SimulationParameters

    simulation = SimulationParameters()
    cohort = c.group("cohort", "add and list rater cohorts", "Add and list rater cohorts (ratings/<cohort>/).",
                     "hlstudy cohort add export.csv --name lab-b --raw-min 0 --raw-max 100")
    p = c.add("add", cmd_cohort_add, "read a platform's rating export, check it, then write ratings/NAME/ "
              "(nothing written on error)", "hlstudy cohort add export.csv --name paris-2027 --raw-min 0 --raw-max 1 "
              "--questionnaire answers.csv", cohort)
    p.add_argument("source", metavar="SRC", type=output_path,
                   help="rating export: a file (.csv .tsv .txt .json .xlsx) or a folder of per-participant files")
    p.add_argument("--name", required=True, help="cohort name (folder name: letters, digits, . _ -)")
    p.add_argument("--raw-min", type=float, required=True, help="slider value at the left end ('original font')")
    p.add_argument("--raw-max", type=float, required=True, help="slider value at the right end ('human writing')")
    p.add_argument("--format", default="auto", choices=("auto", "long", "wide", "qualtrics", "jspsych", "psychopy",
                                                         "gforms"),
                   help="export format (default auto: detected, and said which)")
    p.add_argument("--map", metavar="FILE", type=output_path,
                   help="CSV column,character (or stimulus,character) naming what the export calls each character")
    p.add_argument("--questionnaire", metavar="FILE", type=output_path, help="questionnaire answers in a separate file")
    p.add_argument("--questionnaire-map", metavar="FILE", type=output_path,
                   help="CSV column,item mapping export columns onto the codebook's items")
    p.add_argument("--sheet", type=non_empty, metavar="NAME", help="sheet of an .xlsx file (default: the first)")
    p.add_argument("--rater-column", type=non_empty, metavar="COL", help="the column that identifies raters")
    p.add_argument("--value-column", type=non_empty, metavar="COL", help="the column that holds the slider values")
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
    c.add("list", cmd_cohort_list, "list cohorts with counts and whether they are simulated", "hlstudy cohort list",
          cohort)
    p = c.add("simulate", cmd_simulate, "write a SIMULATED cohort from the calibrated, seeded generative model",
              "hlstudy simulate --name simulated-paper --replace")
    p.add_argument("--name", default=SIMULATED_COHORT, help=f"cohort name (default: {SIMULATED_COHORT})")
    p.add_argument("--raters", type=rater_count, default=simulation.n_raters,
                   help=f"number of raters (2-100000; default {simulation.n_raters})")
    p.add_argument("--seed", type=seed_int, help="random seed (default: the committed cohort's)")
    p.add_argument("--replace", action="store_true", help="overwrite an existing cohort")
    ratings = c.group("ratings", "descriptive results of the ratings", "Descriptive results of ratings and "
                      "questionnaires.", "hlstudy ratings describe --json")
    p = c.add("describe", cmd_ratings_describe, "overall, per-rater, per-case, per-character statistics; Tables III "
              "and IV", "hlstudy ratings describe --cohort simulated-paper --json", ratings)
    _add_cohort_options(p)
    _add_output_options(p)


def _model_commands(c: _Commands) -> None:
    from hlstudy.models import BOOTSTRAP_LRT_SEED, FAMILIES
    from hlstudy.models.power import ALPHA, DEFAULT_CASE_DIFFERENCE, DEFAULT_RATERS, N_SIMS, POWER_SEED

    p = c.add("model", cmd_model, "crossed mixed model score ~ case + (1|rater) + (1|character), REML, Satterthwaite "
              "df", "hlstudy model --covariates features.csv --terms ldlj --json")
    _add_cohort_options(p)
    _add_output_options(p)
    p.add_argument("--covariates", metavar="FILE", type=output_path,
                   help="CSV of per-character covariates (a character column)")
    p.add_argument("--terms", metavar="NAME[,NAME]", type=name_list, help="covariate columns to add as fixed effects")
    p.add_argument("--interaction", action="store_true", help="add case:cohort")
    p.add_argument("--char-by-cohort", action=argparse.BooleanOptionalAction, default=None,
                   help="add (1 | character:cohort) (default: whenever cohort or case:cohort is tested, i.e. "
                        "with several cohorts)")
    p.add_argument("--family", choices=FAMILIES, default="gaussian",
                   help="gaussian (default: REML, Satterthwaite) or ordbeta (ordered beta model of the bounded "
                        "slider, its piles at 0 and 100; effects also in points)")
    p.add_argument("--bootstrap", type=non_negative_int, default=0, metavar="N",
                   help="parametric-bootstrap LRT with N draws")
    p.add_argument("--seed", type=seed_int, default=BOOTSTRAP_LRT_SEED,
                   help=f"bootstrap seed (default {BOOTSTRAP_LRT_SEED})")
    p = c.add("likert", cmd_likert, "cumulative link mixed model of the Likert items, answer ~ item + (1|rater) "
              "(ordinal::clmm)", "hlstudy likert --table III --json")
    _add_cohort_options(p)
    p.add_argument("--table", choices=("III", "IV", "all"), default="all",
                   help="Table III's items (influencing factors), Table IV's (collaboration) or all (default)")
    p.add_argument("--nagq", type=positive_int, default=1, metavar="N",
                   help="1: Laplace approximation (default, clmm's); N > 1: adaptive Gauss-Hermite with N nodes")
    p = c.add("power", cmd_power, "simulation-based power of the next cohort from the fitted crossed model",
              "hlstudy power --raters 10,21,42 --case-diff 3 --sims 500")
    _add_cohort_options(p)
    _add_output_options(p)
    _add_dataset_option(p)
    raters = ",".join(str(n) for n in DEFAULT_RATERS)
    p.add_argument("--raters", type=rater_counts, default=raters, help=f"rater counts to plan for (default {raters})")
    effect = p.add_mutually_exclusive_group()
    effect.add_argument("--case-diff", type=points, default=DEFAULT_CASE_DIFFERENCE, metavar="POINTS",
                        help=f"uppercase - lowercase difference to detect (default {DEFAULT_CASE_DIFFERENCE:g} points)")
    effect.add_argument("--feature-effect", type=points, metavar="POINTS",
                        help="per-SD effect of a character feature to detect (points)")
    p.add_argument("--feature", type=non_empty, metavar="NAME",
                   help="feature whose values the effect multiplies (default: a seeded normal covariate)")
    p.add_argument("--sims", type=positive_int, default=N_SIMS,
                   help=f"simulated cohorts per rater count (default {N_SIMS})")
    p.add_argument("--alpha", type=probability, default=ALPHA, help=f"significance level (default {ALPHA:g})")
    p.add_argument("--seed", type=seed_int, default=POWER_SEED, help=f"random seed (default {POWER_SEED})")


def _trajectory_commands(c: _Commands) -> None:
    from hlstudy.kinematics.derivatives import DEFAULT_WINDOW_S
    from hlstudy.learning import LearnerConfig
    from hlstudy.link import BOOTSTRAP_DRAWS

    p = c.add("features", cmd_features, "kinematic and force features per trajectory (and per stroke), with a "
              "column dictionary", "hlstudy features --human --out results/")
    kind = p.add_mutually_exclusive_group()
    kind.add_argument("--generated", action="store_true", help="the 52 generated trajectories (default)")
    kind.add_argument("--human", action="store_true", help="the 3,142 human demonstrations")
    p.add_argument("--generated-dir", metavar="DIR", type=output_path,
                   help="folder of RL_*.csv files (e.g. a retrained set)")
    p.add_argument("--window", type=window_seconds, default=DEFAULT_WINDOW_S, metavar="S",
                   help=f"Savitzky-Golay window in seconds (default {DEFAULT_WINDOW_S:g})")
    _add_output_options(p)
    _add_dataset_option(p)
    p = c.add("link", cmd_link, "which features explain the ratings: crossed model per feature, BH, Spearman with "
              "bootstrap CI", "hlstudy link --cohort simulated-paper --json")
    _add_cohort_options(p)
    _add_output_options(p)
    _add_dataset_option(p)
    p.add_argument("--generated-dir", metavar="DIR", type=output_path,
                   help="folder of RL_*.csv files (default: the published set)")
    p.add_argument("--draws", type=positive_int, default=BOOTSTRAP_DRAWS,
                   help=f"bootstrap draws for the Spearman CI (default {BOOTSTRAP_DRAWS})")
    from hlstudy.stimuli import DEFAULT_FPS, DEFAULT_SIZE_PX, FORMATS

    p = c.add("stimuli", cmd_stimuli, "one animation per character of the robot drawing it, trace width and "
              "opacity following the force (the raters' stimuli)", "hlstudy stimuli --out stimuli/ --format gif")
    p.add_argument("--from", dest="from_dir", metavar="DIR", type=output_path,
                   help="folder of trajectories in the published CSV format (default: the 52 published ones)")
    p.add_argument("--format", choices=FORMATS, default="gif", help="gif (default, needs nothing more), mp4 or "
                                                                    "webm (need ffmpeg)")
    p.add_argument("--size", type=positive_int, default=DEFAULT_SIZE_PX, metavar="PX",
                   help=f"square canvas in pixels (default {DEFAULT_SIZE_PX})")
    p.add_argument("--fps", type=positive_int, default=DEFAULT_FPS, help=f"frames per second (default {DEFAULT_FPS})")
    _add_output_options(p, default="ROOT/stimuli")
    _add_dataset_option(p)
    defaults = LearnerConfig()
    p = c.add("learn", cmd_learn, "retrain the GMM+GMR learner: 100 Hz trajectories in the published CSV format",
              "hlstudy learn --all --out retrained/ && hlstudy tables --generated retrained/")
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--char", type=non_empty, metavar="ID",
                       help="one character (any spelling: E_Uppercase, e_lower)")
    which.add_argument("--all", action="store_true", help="all 52 characters")
    p.add_argument("--seed", type=seed_int, default=defaults.seed,
                   help=f"random seed (used by --init kmeans; default {defaults.seed})")
    p.add_argument("--init", choices=("time", "kmeans"), default=defaults.init,
                   help=f"EM start: time-binned (deterministic) or seeded k-means restarts (default {defaults.init})")
    p.add_argument("--clock", choices=("authors", "joined"), default=defaults.clock,
                   help="time of a record with a clock reset: t - min(t) as the authors' code, or the joined clock "
                        f"(default {defaults.clock})")
    p.add_argument("--jobs", type=positive_int, help="worker processes (default: the CPUs this process may use)")
    p.add_argument("--json", action="store_true", help="print the selection and training set; write nothing")
    _add_output_options(p, default="ROOT/figures/learned")
    _add_dataset_option(p)


def _experiment_commands(c: _Commands) -> None:
    from hlstudy.experiment.build import DEFAULT_NAME, DEFAULT_PRACTICE

    experiment = c.group("experiment", "build the browser rating experiment for a new cohort",
                         "Build the browser rating experiment (jsPsych 8) whose data `hlstudy cohort add` reads.",
                         "hlstudy experiment build --stimuli stimuli/ --out experiment/")
    p = c.add("build", cmd_experiment_build, "write a self-contained jsPsych 8 experiment folder: consent, "
              "instructions, practice, every character once in a per-participant order with the paper's slider, "
              "then the codebook's Likert items", "hlstudy experiment build --stimuli stimuli/ --out experiment/ "
              "--consent consent.html", experiment)
    p.add_argument("--stimuli", metavar="DIR", type=output_path,
                   help="a folder written by `hlstudy stimuli` (default: make GIFs of the 52 published trajectories)")
    p.add_argument("--codebook", metavar="FILE", type=output_path,
                   help="questionnaire codebook with prompts and answer labels (default: questionnaires/codebook.toml)")
    p.add_argument("--consent", metavar="FILE", type=output_path,
                   help="information and consent text (HTML; start from `hlstudy experiment consent`)")
    p.add_argument("--practice", type=non_negative_int, default=DEFAULT_PRACTICE, metavar="N",
                   help=f"familiarisation trials before the ratings (default {DEFAULT_PRACTICE}; not analysed)")
    p.add_argument("--wait-for-drawing", action=argparse.BooleanOptionalAction, default=True,
                   help="Continue waits until the drawing has played to its end (default) as well as for the "
                        "slider to be moved")
    p.add_argument("--name", default=DEFAULT_NAME, type=file_name_part,
                   help=f"experiment name, the start of each data file's name (default {DEFAULT_NAME})")
    p.add_argument("--jspsych-from", metavar="DIR", type=output_path,
                   help="folder with the pinned jsPsych .tgz files (default: the npm registry, then a cache)")
    _add_output_options(p, default="ROOT/experiment")
    _add_dataset_option(p)
    c.add("consent", cmd_experiment_consent, "print the information and consent template to edit",
          "hlstudy experiment consent > consent.html", experiment)


def _output_commands(c: _Commands) -> None:
    from hlstudy.paper import FIG3_PARTICIPANT, FIG3_REPETITION

    p = c.add("figure", cmd_figure, "draw one paper figure as PDF and PNG (--list shows them)",
              "hlstudy figure generated --char E_Uppercase --out figures/")
    p.add_argument("name", nargs="?", metavar="NAME", help="figure name (see --list)")
    p.add_argument("--list", action="store_true", help="list the figures and what they show")
    p.add_argument("--char", type=non_empty, metavar="ID",
                   help="character for trajectory figures (any spelling: E_Uppercase, "
                                                "e_lower)")
    _add_cohort_options(p, json_option=False)
    p.add_argument("--participant", type=positive_int, default=FIG3_PARTICIPANT,
                   help=f"demonstration figure: participant (default {FIG3_PARTICIPANT}, as Fig. 3)")
    p.add_argument("--repetition", type=positive_int, default=FIG3_REPETITION,
                   help=f"demonstration figure: repetition (default {FIG3_REPETITION}, as Fig. 3)")
    _add_output_options(p)
    _add_dataset_option(p)
    p = c.add("report", cmd_report, "regenerate every table and figure into figures/", "hlstudy report --force")
    _add_output_options(p)
    _add_dataset_option(p)
    p.add_argument("--force", action="store_true", help="redo every step")
    p.add_argument("--cohort", action="append", type=non_empty, metavar="NAME",
                   help="cohort to analyse (repeatable; default: every real cohort, else the simulated one)")
    p.add_argument("--allow-mixed", action="store_true", help="combine simulated and real cohorts")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand (also used to document them)."""
    parser = _Parser(prog="hlstudy", description="Analyse a human-likeness study of robot handwriting, end to end.",
                     epilog="Example: hlstudy data fetch --from ../shared/data/demonstrations && hlstudy report")
    parser.add_argument("--root", help="project folder (default: $HLSTUDY_ROOT or the cwd)")
    parser.add_argument("--data-dir", help="dataset folder (default: ROOT/demonstrations)")
    parser.add_argument("--debug", action="store_true", help="show the traceback of an unexpected error "
                                                             "(also HLSTUDY_DEBUG=1)")
    commands = _Commands(parser.add_subparsers(dest="command", required=True, metavar="COMMAND"))
    for add_group in (_data_commands, _cohort_commands, _model_commands, _trajectory_commands,
                      _experiment_commands, _output_commands):
        add_group(commands)
    return parser


def _subparser(parser: argparse.ArgumentParser, args: argparse.Namespace) -> argparse.ArgumentParser:
    """The parser of the subcommand that ``args`` came from (for its error message)."""
    current = parser
    while True:
        actions = [a for a in current._actions if isinstance(a, argparse._SubParsersAction)]
        if not actions or getattr(args, actions[0].dest, None) is None:
            return current
        current = actions[0].choices[getattr(args, actions[0].dest)]


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text if len(text) <= 2000 else text[:1997] + "..."


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``hlstudy`` console script (the error boundary of the module docstring).

    >>> main(["cohort", "add", "missing.csv", "--name", "x", "--raw-min", "0", "--raw-max", "1"])
    2
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if getattr(args, "json", False) and getattr(args, "out", None):
            _subparser(parser, args).error("--json prints the results, --out writes them: choose one")
    except SystemExit as exit_:  # --help, or a usage error already printed on one line
        return int(exit_.code or 0)
    debug = args.debug or os.environ.get("HLSTUDY_DEBUG", "") not in ("", "0")
    try:
        return int(args.handler(args, _paths(args)))
    except HlstudyError as exc:
        print(f"hlstudy: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("hlstudy: interrupted (every file is written whole or not at all)", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # The reader went away (| head): say nothing, and keep Python from complaining at exit.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    except OSError as exc:
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        print(f"hlstudy: error: {where}{exc.strerror or _one_line(exc)}", file=sys.stderr)
        return EXIT_USER_ERROR
    except Exception as exc:  # noqa: BLE001 - the one place that turns a bug into a summary
        if debug:
            import traceback

            traceback.print_exc(file=sys.stderr)
        hint = "" if debug else " (run with --debug for the traceback)"
        print(f"hlstudy: internal error: {type(exc).__name__}: {_one_line(exc)}{hint}; please report it",
              file=sys.stderr)
        return EXIT_INTERNAL_ERROR


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
