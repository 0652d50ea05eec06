"""``hlstudy report``: run every analysis step that the available data supports.

Each step writes its outputs into the figures folder.  A failing step is reported by name
with its reason; the other steps still run, and the exit status is non-zero.
"""

from __future__ import annotations

import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from hlstudy.errors import HlstudyError
from hlstudy.paths import ProjectPaths


@dataclass(frozen=True)
class Step:
    """One report step: ``run(paths, out)`` returns the list of files it wrote."""

    name: str
    description: str
    run: Callable[[ProjectPaths, Path], list[Path]]


def _step_tables(paths: ProjectPaths, out: Path) -> list[Path]:
    from hlstudy.data.summary import write_dataset_tables

    return write_dataset_tables(paths.human, paths.generated, out)


def _step_ratings(paths: ProjectPaths, out: Path) -> list[Path]:
    from hlstudy.cohorts import load_study
    from hlstudy.cohorts.describe import describe_questionnaire, describe_tables
    from hlstudy.tables import write_tables

    study = load_study(paths)
    questionnaire = describe_questionnaire(study.likert, study.codebook) if len(study.likert) else None
    return write_tables(describe_tables(study.ratings, questionnaire, study.simulated, list(study.cohorts)), out)


def _step_model(paths: ProjectPaths, out: Path) -> list[Path]:
    import json

    from hlstudy.cohorts import load_study
    from hlstudy.models import fit_rating_model, model_json, model_tables
    from hlstudy.models.reliability import rater_icc
    from hlstudy.tables import write_tables

    study = load_study(paths)
    result = fit_rating_model(study.ratings, simulated=study.simulated)
    icc = rater_icc(study.ratings)
    written = write_tables(model_tables(result, icc, list(study.cohorts)), out)
    target = out / "model.json"
    target.write_text(json.dumps(model_json(result, icc), indent=2) + "\n")
    return [*written, target]


def _step_features(paths: ProjectPaths, out: Path) -> list[Path]:
    from hlstudy.kinematics.features import write_feature_tables

    return write_feature_tables(paths.human, paths.generated, out)


def _step_link(paths: ProjectPaths, out: Path) -> list[Path]:
    from hlstudy.link import link_study, write_link_outputs

    result, per_char = link_study(paths)
    return write_link_outputs(result, per_char, out)


def _step_learner(paths: ProjectPaths, out: Path) -> list[Path]:
    import json
    import os

    from hlstudy.data import load_generated
    from hlstudy.learning import learn_characters, write_learned
    from hlstudy.learning.compare import compare_sets, comparison_summary, comparison_tables
    from hlstudy.tables import write_tables

    jobs = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
    learned = learn_characters(paths.human, jobs=jobs, progress=sys.stderr.isatty())
    written = write_learned(learned, out / "learned")
    retrained = load_generated(out / "learned")
    table = compare_sets(retrained, load_generated(paths.generated))
    summary = comparison_summary(table)
    written += write_tables(comparison_tables(table, summary), out)
    target = out / "learner.json"
    choices = [{**item.choices(), "em": item.em_report()} for item in learned]
    target.write_text(json.dumps({"summary": summary, "choices": choices}, indent=2) + "\n")
    return [*written, target]


def _step_figures(paths: ProjectPaths, out: Path) -> list[Path]:
    from hlstudy.figures import FIGURES, render_figure

    written: list[Path] = []
    for name in FIGURES:
        written += render_figure(name, paths, out)
    return written


STEPS: tuple[Step, ...] = (
    Step("tables", "Tables I and II from the demonstration and generated files", _step_tables),
    Step("ratings", "descriptive results of the rating cohorts and questionnaires", _step_ratings),
    Step("model", "crossed mixed model with Satterthwaite inference, logit sensitivity, ICC", _step_model),
    Step("features", "kinematic and force features of generated and human trajectories", _step_features),
    Step("link", "features against ratings: crossed models, BH, Spearman, forest and scatter", _step_link),
    Step("learner", "retrain the GMM+GMR learner on all 52 characters and compare with the published files",
         _step_learner),
    Step("figures", "the paper's figures (Fig. 3-6), Likert bars and scores per case", _step_figures),
)


def run_report(paths: ProjectPaths, out: Path | None = None, force: bool = False,
               steps: tuple[Step, ...] = STEPS) -> int:
    """Run ``steps`` in order; returns 0 if all succeeded, 1 otherwise.

    >>> run_report(ProjectPaths.at("."))  # doctest: +SKIP
    0
    """
    out = out or paths.figures
    out.mkdir(parents=True, exist_ok=True)
    failed: list[str] = []
    for number, step in enumerate(steps, start=1):
        started = time.perf_counter()
        print(f"[{number}/{len(steps)}] {step.name}: {step.description} ...", flush=True)
        try:
            written = step.run(paths, out)
        except Exception as exc:  # noqa: BLE001 - a failing step must not stop the others
            failed.append(step.name)
            print(f"    FAILED {step.name}: {exc}", file=sys.stderr, flush=True)
            if not isinstance(exc, HlstudyError):
                traceback.print_exc(file=sys.stderr)
            continue
        print(f"    done in {time.perf_counter() - started:.2f} s, {len(written)} files",
              flush=True)
    if failed:
        print(f"report: {len(failed)} step(s) failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    print(f"report: all {len(steps)} steps done; outputs in {out}")
    return 0
