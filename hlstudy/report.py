"""``hlstudy report``: run every analysis step that the available data supports, then write
``figures/report.md`` and ``figures/report.html``.

Each step writes its outputs into the figures folder.  A failing step is reported by name
with its reason; the other steps still run, and the exit status is non-zero.

Incremental runs: a step's *fingerprint* is the SHA-256 of the package's source code, the
step's name and the bytes of every input file it reads (the dataset, the cohorts, the
questionnaires).  ``figures/.report-cache.json`` keeps each step's fingerprint and the
SHA-256 of each file it wrote; a step whose fingerprint is unchanged and whose outputs are
all present and unmodified is skipped (and says so).  ``--force`` redoes everything.

The report text holds no times and no dates, so two runs over the same inputs give the same
bytes; timings are printed on the terminal (and measured by ``benchmarks/bench_report.py``).
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from hlstudy.errors import HlstudyError
from hlstudy.paths import ProjectPaths

CACHE_FILE = ".report-cache.json"


@dataclass(frozen=True)
class Step:
    """One report step: ``run(paths, out)`` returns the files it wrote; ``inputs(paths)``
    the files and folders it reads."""

    name: str
    description: str
    run: Callable[[ProjectPaths, Path], list[Path]]
    inputs: Callable[[ProjectPaths], list[Path]]


# ---------------------------------------------------------------- steps
def _step_tables(paths: ProjectPaths, out: Path) -> list[Path]:
    from hlstudy.data.summary import write_dataset_tables

    return write_dataset_tables(paths.human, paths.generated, out)


def _step_ratings(paths: ProjectPaths, out: Path) -> list[Path]:
    from hlstudy.cohorts import load_study
    from hlstudy.cohorts.describe import describe_tables
    from hlstudy.tables import write_tables

    study = load_study(paths)
    questionnaire = study.questionnaire_summary()
    return write_tables(describe_tables(study.ratings, questionnaire, study.simulated, list(study.cohorts)), out)


def _step_model(paths: ProjectPaths, out: Path) -> list[Path]:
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
    from hlstudy.data import load_generated
    from hlstudy.learning import default_jobs, learn_characters, write_learned
    from hlstudy.learning.compare import compare_sets, comparison_summary, comparison_tables
    from hlstudy.tables import write_tables

    learned = learn_characters(paths.human, jobs=default_jobs(), progress=sys.stderr.isatty())
    written = write_learned(learned, out / "learned")
    table = compare_sets(load_generated(out / "learned"), load_generated(paths.generated))
    summary = comparison_summary(table)
    written += write_tables(comparison_tables(table, summary), out)
    choices = [{**item.choices(), "em": item.em_report()} for item in learned]
    target = out / "learner.json"
    target.write_text(json.dumps({"summary": summary, "choices": choices}, indent=2) + "\n")
    return [*written, target]


POWER_RATERS = [10, 21, 42]
POWER_CASE_DIFF = 3.0
POWER_FEATURE = "ldlj"
POWER_FEATURE_EFFECT = 3.0


def _step_power(paths: ProjectPaths, out: Path) -> list[Path]:
    from hlstudy.figures.scores import power_figure
    from hlstudy.figures.style import save_figure
    from hlstudy.models.power import plan_power

    plans = [plan_power(paths, POWER_RATERS, POWER_CASE_DIFF, "case", progress=sys.stderr.isatty()),
             plan_power(paths, POWER_RATERS, POWER_FEATURE_EFFECT, "feature", feature=POWER_FEATURE,
                        progress=sys.stderr.isatty())]
    written: list[Path] = []
    for plan, name in zip(plans, ("power_case", "power_feature"), strict=True):
        written += plan.write(out, name, figure=False)  # one figure below shows both plans
    simulated = any(p.simulated for p in plans)
    written += save_figure(power_figure({p.label: p.table for p in plans}, simulated), out, "power")
    target = out / "power.json"
    target.write_text(json.dumps([p.as_json() for p in plans], indent=2) + "\n")
    return [*written, target]


def _step_figures(paths: ProjectPaths, out: Path) -> list[Path]:
    from hlstudy.figures import FIGURES, render_figure

    written: list[Path] = []
    for name in FIGURES:
        written += render_figure(name, paths, out)
    return written


def _step_paper(paths: ProjectPaths, out: Path) -> list[Path]:
    from hlstudy.cohorts import load_study
    from hlstudy.data.summary import dataset_summaries
    from hlstudy.paper import paper_comparison

    study = load_study(paths)
    questionnaire = study.questionnaire_summary()
    frame = paper_comparison(dataset_summaries(paths.human, paths.generated), study.ratings, questionnaire,
                             study.simulated)
    target = out / "paper_comparison.csv"
    frame.to_csv(target, index=False)
    return [target]


def _dataset(paths: ProjectPaths) -> list[Path]:
    return [paths.human, paths.generated]


def _cohorts(paths: ProjectPaths) -> list[Path]:
    return [paths.ratings, paths.questionnaires]


STEPS: tuple[Step, ...] = (
    Step("tables", "Tables I and II from the demonstration and generated files", _step_tables, _dataset),
    Step("ratings", "descriptive results of the rating cohorts and questionnaires", _step_ratings, _cohorts),
    Step("model", "crossed mixed model with Satterthwaite inference, logit sensitivity, ICC", _step_model,
         _cohorts),
    Step("features", "kinematic and force features of generated and human trajectories", _step_features,
         _dataset),
    Step("link", "features against ratings: crossed models, BH, Spearman, forest and scatter", _step_link,
         lambda p: [*_dataset(p), *_cohorts(p)]),
    Step("learner", "retrain the GMM+GMR learner on all 52 characters and compare with the published files",
         _step_learner, _dataset),
    Step("power", "simulation-based power of the next cohort (case difference, feature effect)", _step_power,
         lambda p: [*_dataset(p), *_cohorts(p)]),
    Step("figures", "the paper's figures (Fig. 3-6), Likert bars and scores per case", _step_figures,
         lambda p: [*_dataset(p), *_cohorts(p)]),
    Step("paper", "every number of the paper's results beside the reproduced value", _step_paper,
         lambda p: [*_dataset(p), *_cohorts(p)]),
)


# ---------------------------------------------------------------- fingerprints
def _files_under(path: Path) -> list[Path]:
    if path.is_file():
        return [path]
    if path.is_dir():
        return sorted(p for p in path.rglob("*") if p.is_file() and "__pycache__" not in p.parts)
    return []


def sha256_file(path: Path) -> str:
    """SHA-256 of a file's bytes (hex)."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def code_fingerprint() -> str:
    """SHA-256 over the package's own source files (a code change redoes every step)."""
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in _files_under(root):
        if path.suffix in (".py", ".sha256", ".toml"):
            digest.update(str(path.relative_to(root)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


def step_fingerprint(step: Step, paths: ProjectPaths, code: str) -> str:
    """SHA-256 of the code, the step's name and every input file (names and bytes).

    >>> len(step_fingerprint(STEPS[0], ProjectPaths.at("."), "code"))  # doctest: +SKIP
    64
    """
    digest = hashlib.sha256(f"{code}\n{step.name}\n".encode())
    for root in map(Path, step.inputs(paths)):
        for path in _files_under(root):
            # Names relative to the input folder, so a clone elsewhere has the same fingerprint.
            name = root.name if path == root else f"{root.name}/{path.relative_to(root)}"
            digest.update(f"{name}\n".encode())
            digest.update(sha256_file(path).encode())
    return digest.hexdigest()


def _load_cache(out: Path) -> dict:
    try:
        return json.loads((out / CACHE_FILE).read_text())
    except (OSError, json.JSONDecodeError):
        return {}


def _outputs_intact(entry: dict, out: Path) -> bool:
    files = entry.get("outputs", {})
    return bool(files) and all((out / name).is_file() and sha256_file(out / name) == digest
                               for name, digest in files.items())


# ---------------------------------------------------------------- running
def run_report(paths: ProjectPaths, out: Path | None = None, force: bool = False,
               steps: tuple[Step, ...] = STEPS, argv: list[str] | None = None) -> int:
    """Run ``steps`` in order (skipping unchanged ones), then write the report; 0 if all succeeded.

    >>> run_report(ProjectPaths.at("."))  # doctest: +SKIP
    0
    """
    out = out or paths.figures
    out.mkdir(parents=True, exist_ok=True)
    cache = {} if force else _load_cache(out)
    code = code_fingerprint()
    failed: dict[str, str] = {}
    outputs: dict[str, list[str]] = {}
    for number, step in enumerate(steps, start=1):
        started = time.perf_counter()
        print(f"[{number}/{len(steps)}] {step.name}: {step.description} ...", flush=True)
        try:
            fingerprint = step_fingerprint(step, paths, code)
            entry = cache.get(step.name, {})
            if entry.get("fingerprint") == fingerprint and _outputs_intact(entry, out):
                outputs[step.name] = sorted(entry["outputs"])
                print(f"    skipped: inputs unchanged ({len(entry['outputs'])} files up to date)", flush=True)
                continue
            written = step.run(paths, out)
        except Exception as exc:  # noqa: BLE001 - a failing step must not stop the others
            failed[step.name] = f"{type(exc).__name__}: {exc}"
            cache.pop(step.name, None)
            print(f"    FAILED {step.name}: {exc}", file=sys.stderr, flush=True)
            if not isinstance(exc, HlstudyError):
                traceback.print_exc(file=sys.stderr)
            continue
        names = sorted({str(Path(p).resolve().relative_to(out.resolve())) for p in written})
        cache[step.name] = {"fingerprint": fingerprint, "outputs": {n: sha256_file(out / n) for n in names}}
        outputs[step.name] = names
        print(f"    done in {time.perf_counter() - started:.2f} s, {len(names)} files", flush=True)
    (out / CACHE_FILE).write_text(json.dumps(cache, indent=1, sort_keys=True) + "\n")
    from hlstudy.report_document import write_report

    command = argv if argv is not None else ["hlstudy", *sys.argv[1:]]
    for path in write_report(paths, out, steps, outputs, failed, command):
        print(f"wrote {path}")
    if failed:
        print(f"report: {len(failed)} step(s) failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    print(f"report: all {len(steps)} steps done; outputs in {out}")
    return 0
