"""``hlstudy experiment build | consent``: the browser rating experiment for a new cohort."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from hlstudy.cli.options import (
    add_dataset_option,
    add_output_options,
    dataset,
    file_name_part,
    input_path,
    invoked_command,
    non_negative_int,
    output_folder,
)
from hlstudy.cli.registry import Commands
from hlstudy.display import counted
from hlstudy.paths import ProjectPaths

#: The commands of this module and their one-line help (read by :mod:`hlstudy.cli.registry`).
COMMANDS = {
    "experiment": "build the browser rating experiment for a new cohort",
}


def add_experiment(c: Commands) -> None:
    from hlstudy.experiment.build import DEFAULT_NAMES, TASKS

    experiment = c.group("experiment", "Build the browser rating experiment (jsPsych 8) whose data `hlstudy cohort "
                         "add` reads.", "hlstudy experiment build --stimuli stimuli/ --out experiment/")
    p = c.add("build", build, "hlstudy experiment build --stimuli stimuli/ --out experiment/ --consent consent.html",
              "write a self-contained jsPsych 8 experiment folder: consent, instructions, practice, every character "
              "once in a per-participant order with the paper's slider, then the codebook's Likert items", experiment)
    p.add_argument("--task", choices=TASKS, default="rating",
                   help="rating: the paper's slider (default); forced-choice: 'Was this written by a human or by a "
                        "robot?' on each robot drawing and one human demonstration per character drawn the same way")
    p.add_argument("--confidence", action="store_true",
                   help="with --task forced-choice: a 'How sure are you?' slider (guessing to certain) after each "
                        "answer")
    p.add_argument("--stimuli", metavar="DIR", type=input_path,
                   help="a folder written by `hlstudy stimuli` (default: make GIFs of the 52 published trajectories)")
    p.add_argument("--codebook", metavar="FILE", type=input_path,
                   help="questionnaire codebook with prompts and answer labels (default: questionnaires/codebook.toml)")
    p.add_argument("--consent", metavar="FILE", type=input_path,
                   help="information and consent text (HTML; start from `hlstudy experiment consent`)")
    p.add_argument("--practice", type=non_negative_int, default=None, metavar="N",
                   help="familiarisation trials before the ratings, on the stimulus set's practice stimuli (never "
                        "rated; default: all it has, 2 from `hlstudy stimuli`); not analysed")
    p.add_argument("--wait-for-drawing", action=argparse.BooleanOptionalAction, default=True,
                   help="Continue waits until the drawing has played to its end (default) as well as for the "
                        "slider to be moved")
    p.add_argument("--name", type=file_name_part,
                   help=f"experiment name, the start of each data file's name (default {DEFAULT_NAMES['rating']}; "
                        f"{DEFAULT_NAMES['forced-choice']})")
    p.add_argument("--jspsych-from", metavar="DIR", type=input_path,
                   help="folder with the pinned jsPsych .tgz files (default: the npm registry, then a cache)")
    add_output_options(p, default="ROOT/experiment")
    add_dataset_option(p)
    c.add("consent", consent, "hlstudy experiment consent > consent.html",
          "print the information and consent template to edit", experiment)


def build(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy import __version__
    from hlstudy.cohorts.questionnaires import read_codebook
    from hlstudy.errors import HlstudyError
    from hlstudy.experiment.build import (
        DEFAULT_NAMES,
        Texts,
        experiment_files,
        questionnaire_pages,
        read_consent,
        unedited_placeholders,
    )
    from hlstudy.experiment.jspsych import jspsych_files
    from hlstudy.experiment.stimulus_folder import read_stimulus_folder

    if args.confidence and args.task != "forced-choice":
        raise HlstudyError("--confidence is the forced choice's slider: add --task forced-choice (the rating task's "
                           "slider is the rating)")
    name = args.name or DEFAULT_NAMES[args.task]
    codebook = read_codebook(Path(args.codebook) if args.codebook else paths.codebook)
    consent_text = read_consent(args.consent)
    state = None if args.stimuli else dataset(args, paths)
    folder = output_folder(args, paths, state, args.out or paths.root / "experiment",
                           inputs=(args.stimuli,) if args.stimuli else ())
    jspsych = jspsych_files(source=Path(args.jspsych_from) if args.jspsych_from else None)
    if args.stimuli:
        stimuli, about = read_stimulus_folder(args.stimuli)
    else:
        from hlstudy.data import load_demonstrations, load_generated
        from hlstudy.parallel import default_jobs
        from hlstudy.stimuli import DEFAULT_PRACTICE, human_trajectories, practice_trajectories, stimulus_set

        demonstrations = load_demonstrations(paths.human)
        practice = practice_trajectories(demonstrations, DEFAULT_PRACTICE)
        human = human_trajectories(demonstrations, practice=practice) if args.task == "forced-choice" else None
        stimuli, about = stimulus_set(load_generated(paths.generated), jobs=default_jobs(),
                                      progress=sys.stderr.isatty(), practice=practice, human=human)
    files = experiment_files(stimuli, about, codebook, jspsych, texts=Texts(consent=consent_text),
                             practice=args.practice, name=name, wait_for_drawing=args.wait_for_drawing,
                             version=__version__, task=args.task, confidence=args.confidence)
    removed = folder.replace_set(files, "experiment.json")
    if removed:
        print(f"removed {counted(len(removed), 'file')} of the earlier build that this one does not have (e.g. "
              f"{removed[0]})")
    n_characters = len(about["characters"])
    judged = (f"{len(json.loads(files['experiment.json'])['stimuli_ids'])} drawings to judge human or robot ("
              f"{n_characters} robot, the rest human demonstrations drawn the same way"
              + (", each with a confidence slider" if args.confidence else "") + ")"
              if args.task == "forced-choice" else f"{n_characters} characters")
    print(f"wrote the experiment into {folder.path}: {judged} ({about['format'].upper()}), "
          f"{counted(len(json.loads(files['experiment.json'])['practice']), 'practice trial')} (on stimuli "
          f"never rated), "
          f"{sum(len(p['items']) for p in questionnaire_pages(codebook))} "
          "questionnaire items, jsPsych from the npm registry (pinned, integrity checked)")
    read_with = json.loads(files["experiment.json"])["read_with"].replace("hlstudy", invoked_command(), 1)
    print(f"open {folder.path / 'index.html'}?participant=P01 or host the folder (HOW-TO-RUN.md); read the data "
          f"with: {read_with}  (DATA: the folder of the participants' CSV files; NEW-COHORT: a name of yours)")
    left = unedited_placeholders(consent_text)
    if left:
        print(f"note: the consent text still has {counted(len(left), 'template placeholder')} such as {left[0]}: copy "
              "hlstudy's template (hlstudy experiment consent > consent.html), edit it, and build with "
              "--consent consent.html", file=sys.stderr)
    return 0


def consent(args: argparse.Namespace, paths: ProjectPaths) -> int:
    from hlstudy.experiment.build import default_consent

    sys.stdout.write(default_consent())
    return 0


PARSERS = {"experiment": add_experiment}
