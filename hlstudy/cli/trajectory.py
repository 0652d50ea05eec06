"""``hlstudy features``, ``hlstudy link``, ``hlstudy stimuli`` and ``hlstudy learn``: what the
trajectories are, how they relate to the ratings, how they look to a rater, and the learner
that makes them."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hlstudy.cli.options import (
    add_cohort_options,
    add_dataset_option,
    add_output_options,
    dataset,
    input_path,
    non_empty,
    non_negative_int,
    output_folder,
    positive_int,
    print_json,
    print_tables,
    print_written,
    requested_folder,
    seed_int,
    study,
    window_seconds,
)
from hlstudy.cli.registry import Commands
from hlstudy.display import counted
from hlstudy.errors import HlstudyError
from hlstudy.paths import ProjectPaths

#: The commands of this module and their one-line help (read by :mod:`hlstudy.cli.registry`).
COMMANDS = {
    "features": "kinematic and force features per trajectory (and per stroke), with a column dictionary",
    "link": "which features explain the ratings: crossed model per feature, BH, Spearman with bootstrap CI",
    "stimuli": "one animation per character of the robot drawing it, trace width and opacity "
                 "following the force (the raters' stimuli)",
    "learn": "retrain the GMM+GMR learner: 100 Hz trajectories in the published CSV format",
}


def add_features(c: Commands) -> None:
    from hlstudy.kinematics.derivatives import DEFAULT_WINDOW_S

    p = c.add("features", features, "hlstudy features --human --out results/")
    kind = p.add_mutually_exclusive_group()
    kind.add_argument("--generated", action="store_true", help="the 52 generated trajectories (default)")
    kind.add_argument("--human", action="store_true", help="the 3,142 human demonstrations")
    p.add_argument("--generated-dir", metavar="DIR", type=input_path,
                   help="folder of RL_*.csv files (e.g. a retrained set)")
    p.add_argument("--window", type=window_seconds, default=DEFAULT_WINDOW_S, metavar="S",
                   help=f"Savitzky-Golay window in seconds (default {DEFAULT_WINDOW_S:g})")
    add_output_options(p)
    add_dataset_option(p)


def features(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.data import load_demonstrations, load_generated
    from hlstudy.products.features import compute_features, write_feature_tables

    if args.human and args.generated_dir:
        raise HlstudyError("--generated-dir names generated trajectories; --human computes the human ones")
    state = dataset(args, paths)
    folder = requested_folder(args, paths, state)
    generated = None if args.human else load_generated(Path(args.generated_dir or paths.generated))
    tables = compute_features(load_demonstrations(paths.human), generated, args.window, include_human=args.human)
    if folder is None:  # the per-trajectory table as CSV on stdout (pipe it, or pass --out DIR for every file)
        for traj, _strokes in tables.values():
            sys.stdout.write(traj.to_csv(index=False, float_format="%.10g"))
        return 0
    written, _ = write_feature_tables(tables, folder, args.window)
    print_written(written)
    return 0


def add_link(c: Commands) -> None:
    from hlstudy.analyses.link import BOOTSTRAP_DRAWS

    p = c.add("link", link, "hlstudy link --cohort simulated-paper --json")
    add_cohort_options(p)
    add_output_options(p)
    add_dataset_option(p)
    p.add_argument("--generated-dir", metavar="DIR", type=input_path,
                   help="folder of RL_*.csv files (default: the published set)")
    p.add_argument("--draws", type=positive_int, default=BOOTSTRAP_DRAWS,
                   help=f"bootstrap draws for the Spearman CI (default {BOOTSTRAP_DRAWS})")


def link(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.data import load_demonstrations, load_generated
    from hlstudy.parallel import default_jobs
    from hlstudy.products.link import link_ratings, write_link_outputs

    state = dataset(args, paths)
    folder = requested_folder(args, paths, state)
    ratings = study(args, paths).ratings
    generated = load_generated(Path(args.generated_dir or paths.generated))  # a bad folder fails before any work
    result = link_ratings(ratings, generated, load_demonstrations(paths.human), draws=args.draws, jobs=default_jobs())
    if args.json:
        print_json(result.to_dict(), state)
        return 0
    if folder is None:
        from hlstudy.products.link import link_tables

        print_tables(link_tables(result))
        return 0
    print_written(write_link_outputs(result, folder, jobs=default_jobs())[0])
    return 0


def add_stimuli(c: Commands) -> None:
    from hlstudy.stimuli import DEFAULT_FPS, DEFAULT_PRACTICE, DEFAULT_SIZE_PX, FORMATS

    p = c.add("stimuli", stimuli, "hlstudy stimuli --out stimuli/ --format gif")
    p.add_argument("--from", dest="from_dir", metavar="DIR", type=input_path,
                   help="folder of trajectories in the published CSV format (default: the 52 published ones)")
    p.add_argument("--format", choices=FORMATS, default="gif", help="gif (default, needs nothing more), mp4 or "
                                                                    "webm (need ffmpeg)")
    p.add_argument("--size", type=positive_int, default=DEFAULT_SIZE_PX, metavar="PX",
                   help=f"square canvas in pixels (default {DEFAULT_SIZE_PX})")
    p.add_argument("--fps", type=positive_int, default=DEFAULT_FPS, help=f"frames per second (default {DEFAULT_FPS})")
    p.add_argument("--practice", type=non_negative_int, default=DEFAULT_PRACTICE, metavar="N",
                   help=f"practice stimuli for the experiment's familiarisation trials: N human demonstrations the "
                        f"robot draws, never rated (default {DEFAULT_PRACTICE})")
    p.add_argument("--human", action="store_true",
                   help="also one human demonstration per character (a seeded draw balanced over the demonstrators), "
                        "drawn the same way, for `hlstudy experiment build --task forced-choice`")
    add_output_options(p, default="ROOT/stimuli")
    add_dataset_option(p)


def stimuli(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.data import load_demonstrations, load_generated
    from hlstudy.parallel import default_jobs
    from hlstudy.stimuli import human_trajectories, practice_trajectories, write_stimuli

    # the published dataset is verified where it is read: the generated set, or the human
    # demonstrations of the practice stimuli
    state = None if args.from_dir and not args.practice and not args.human else dataset(args, paths)
    folder = output_folder(args, paths, state, args.out or paths.root / "stimuli")
    generated = load_generated(Path(args.from_dir) if args.from_dir else paths.generated)
    demonstrations = load_demonstrations(paths.human) if args.practice or args.human else None
    practice = practice_trajectories(demonstrations, args.practice) if args.practice else None
    human = (human_trajectories(demonstrations, sorted(generated["char_id"].astype(str).unique()), practice=practice)
             if args.human else None)
    count, removed = write_stimuli(generated, folder, fmt=args.format, size_px=args.size, fps=args.fps,
                                   jobs=default_jobs(), progress=sys.stderr.isatty(), practice=practice, human=human)
    if removed:
        print(f"removed {counted(len(removed), 'file')} of the earlier stimulus set that this one does not have "
              f"(e.g. {removed[0]})")
    extra = f", {counted(len(human['stimulus_id'].unique()), 'human stimulus', 'human stimuli')}" if args.human else ""
    print(f"wrote {count} stimuli{extra}, {args.practice} practice stimuli (never rated), the force legend and "
          f"stimuli.json into {folder.path}")
    return 0


def add_learn(c: Commands) -> None:
    from hlstudy.learning import LearnerConfig

    defaults = LearnerConfig()
    p = c.add("learn", learn, "hlstudy learn --all --out retrained/ && hlstudy tables --generated retrained/")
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
    add_output_options(p, default="ROOT/figures/learned")
    add_dataset_option(p)


def learn(args: argparse.Namespace, paths: ProjectPaths) -> int:
    import time

    from hlstudy.characters import CHAR_IDS, parse_character
    from hlstudy.data import load_demonstrations
    from hlstudy.learning import LearnerConfig, choose_demonstrations, learn_characters
    from hlstudy.parallel import default_jobs
    from hlstudy.products.learner import write_learned

    state = dataset(args, paths)
    config = LearnerConfig(seed=args.seed, init=args.init, clock=args.clock)
    char_ids = list(CHAR_IDS) if args.all else [parse_character(args.char)]
    demonstrations = load_demonstrations(paths.human, characters=char_ids)
    if args.json:
        payload = [choose_demonstrations(frame, config).to_dict()
                   for _, frame in demonstrations.groupby("char_id", observed=True, sort=True)]
        print_json(payload[0] if not args.all else payload, state)
        return 0
    folder = output_folder(args, paths, state, args.out or paths.figures / "learned")
    started = time.perf_counter()
    learned = learn_characters(demonstrations, char_ids, config=config, progress=sys.stderr.isatty(),
                               jobs=args.jobs or default_jobs())
    written = write_learned(learned, folder)
    print(f"learned {counted(len(learned), 'character')} in {time.perf_counter() - started:.1f} s; "
          f"wrote {counted(len(written), 'file')} into {folder.path}")
    return 0


PARSERS = {"features": add_features, "link": add_link, "stimuli": add_stimuli, "learn": add_learn}
