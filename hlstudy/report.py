"""``hlstudy report``: run every analysis step that the available data supports, then write
``figures/report.md`` and ``figures/report.html``.

Each step writes its outputs into the figures folder.  A failing step is reported by name
with its reason; the other steps still run, and the exit status is non-zero.  Every step
that reads ratings analyses the same cohorts (``--cohort``, ``--allow-mixed``; by default
every real cohort when one exists, else the simulated one).

Incremental runs: a step's *fingerprint* is the SHA-256 of the package's source code, the
step's name, the cohort selection and the bytes of every input file it reads (the dataset,
the selected cohorts' folders, the codebook).  ``figures/.report-cache.json`` keeps each step's fingerprint and the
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
from dataclasses import dataclass, field
from pathlib import Path

from hlstudy.atomic import write_bytes_atomic
from hlstudy.cohorts.folders import CohortSelection
from hlstudy.data.fetch import DatasetState, dataset_state
from hlstudy.errors import HlstudyError
from hlstudy.hashing import sha256_file
from hlstudy.outputs import OutputFolder, project_output_folder
from hlstudy.paths import ProjectPaths

CACHE_FILE = ".report-cache.json"
REPORT_FILES = ("report.md", "report.html")


@dataclass
class ReportContext:
    """What every step of one report run shares: the folders, the output folder (where
    every file is written, see :class:`hlstudy.outputs.OutputFolder`), the dataset's state
    and the cohort selection (the same for every step; see
    :func:`hlstudy.cohorts.folders.select_cohorts`)."""

    paths: ProjectPaths
    out: Path
    selection: CohortSelection | None
    selection_error: str = ""
    folder: OutputFolder | None = None
    dataset: DatasetState = field(default_factory=DatasetState)
    _study: object | None = None

    def __post_init__(self) -> None:
        if self.folder is None:
            self.folder = OutputFolder(self.out)

    def study(self):
        """The selected cohorts' ratings and questionnaires (loaded once per run)."""
        from hlstudy.cohorts import load_study

        if self.selection is None:
            raise HlstudyError(self.selection_error or "no cohorts")
        if self._study is None:
            self._study = load_study(self.paths, list(self.selection.names), self.selection.allow_mixed)
        return self._study


@dataclass
class RunRecord:
    """What one report run did: per step its outputs and notes, which failed (and why),
    which were skipped with unchanged inputs."""

    steps: tuple
    command: list[str]
    outputs: dict[str, list[str]] = field(default_factory=dict)
    notes: dict[str, list[str]] = field(default_factory=dict)
    failed: dict[str, str] = field(default_factory=dict)
    skipped: set[str] = field(default_factory=set)

    @property
    def ran(self) -> set[str]:
        """Steps of this run that produced (or kept) their outputs."""
        return self.included - set(self.failed)

    @property
    def included(self) -> set[str]:
        """Every step of this run, failed or not."""
        return {s.name for s in self.steps}


@dataclass
class StepOutput:
    """The files a step wrote and what it wants the reader to know (skipped outputs, ...)."""

    files: list[Path]
    notes: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class Step:
    """One report step: ``run(ctx)`` returns a :class:`StepOutput` (or a list of files);
    ``inputs(ctx)`` the files and folders it reads, and strings for settings that change
    its result (the cohort selection)."""

    name: str
    description: str
    run: Callable[[ReportContext], StepOutput | list[Path]]
    inputs: Callable[[ReportContext], list[Path | str]]


# ---------------------------------------------------------------- steps
def _step_tables(ctx: ReportContext) -> list[Path]:
    from hlstudy.data.summary import write_dataset_tables

    return write_dataset_tables(ctx.paths.human, ctx.paths.generated, ctx.folder)


def _questionnaire_note(study) -> list[str]:
    if study.without_questionnaire and len(study.likert):
        return [f"no questionnaire in cohort(s) {', '.join(study.without_questionnaire)}: Tables III-IV use the "
                "other cohorts' answers"]
    if not len(study.likert):
        return [f"no questionnaire in {', '.join(study.cohorts)}: questionnaire tables, tests and Likert figure "
                "skipped"]
    return []


def _step_ratings(ctx: ReportContext) -> StepOutput:
    from hlstudy.cohorts.describe import describe_tables, participants_table
    from hlstudy.tables import write_tables

    study = ctx.study()
    questionnaire = study.questionnaire_summary()
    tables = describe_tables(study.ratings, questionnaire, study.simulated, list(study.cohorts))
    tables.append(participants_table(study))
    return StepOutput(write_tables(tables, ctx.folder), _questionnaire_note(study))


def _step_model(ctx: ReportContext) -> list[Path]:
    from hlstudy.models import fit_rating_model, model_json, model_tables
    from hlstudy.models.reliability import rater_icc
    from hlstudy.tables import write_tables

    study = ctx.study()
    result = fit_rating_model(study.ratings, simulated=study.simulated)
    icc = rater_icc(study.ratings)
    written = write_tables(model_tables(result, icc, list(study.cohorts)), ctx.folder)
    return [*written, ctx.folder.write_json("model.json", model_json(result, icc))]


def _step_features(ctx: ReportContext) -> list[Path]:
    from hlstudy.kinematics.features import write_feature_tables

    return write_feature_tables(ctx.paths.human, ctx.paths.generated, ctx.folder)


def _step_link(ctx: ReportContext) -> list[Path]:
    from hlstudy.link import link_study, write_link_outputs

    study = ctx.study()
    result, per_char = link_study(ctx.paths, list(study.cohorts), ctx.selection.allow_mixed)
    return write_link_outputs(result, per_char, ctx.folder)


def _step_learner(ctx: ReportContext) -> list[Path]:
    from hlstudy.data import load_generated
    from hlstudy.learning import default_jobs, learn_characters, write_learned
    from hlstudy.learning.compare import compare_sets, comparison_summary, comparison_tables
    from hlstudy.tables import write_tables

    paths, folder = ctx.paths, ctx.folder
    learned = learn_characters(paths.human, jobs=default_jobs(), progress=sys.stderr.isatty())
    written = write_learned(learned, folder.subfolder("learned"))
    table = compare_sets(load_generated(folder.path / "learned"), load_generated(paths.generated))
    summary = comparison_summary(table)
    written += write_tables(comparison_tables(table, summary), folder)
    choices = [{**item.choices(), "em": item.em_report()} for item in learned]
    return [*written, folder.write_json("learner.json", {"summary": summary, "choices": choices})]


POWER_RATERS = [10, 21, 42]
POWER_CASE_DIFF = 3.0
POWER_FEATURE = "ldlj"
POWER_FEATURE_EFFECT = 3.0


def _step_power(ctx: ReportContext) -> list[Path]:
    from hlstudy.figures.scores import power_figure
    from hlstudy.figures.style import save_figure
    from hlstudy.models.power import plan_power

    study = ctx.study()
    common = {"cohorts": list(study.cohorts), "allow_mixed": ctx.selection.allow_mixed,
              "progress": sys.stderr.isatty()}
    plans = [plan_power(ctx.paths, POWER_RATERS, POWER_CASE_DIFF, "case", **common),
             plan_power(ctx.paths, POWER_RATERS, POWER_FEATURE_EFFECT, "feature", feature=POWER_FEATURE, **common)]
    written: list[Path] = []
    for plan, name in zip(plans, ("power_case", "power_feature"), strict=True):
        written += plan.write(ctx.folder, name, figure=False)  # one figure below shows both plans
    simulated = any(p.simulated for p in plans)
    written += save_figure(power_figure({p.label: p.table for p in plans}, simulated), ctx.folder, "power")
    return [*written, ctx.folder.write_json("power.json", [p.as_json() for p in plans])]


def _step_figures(ctx: ReportContext) -> StepOutput:
    from hlstudy.figures import FIGURES, FigureRequest, render_figure

    study = ctx.study()
    request = FigureRequest(cohorts=list(study.cohorts), allow_mixed=ctx.selection.allow_mixed)
    written: list[Path] = []
    notes = []
    for name, spec in FIGURES.items():
        if spec.needs_questionnaire and not len(study.likert):
            notes.append(f"figure {name!r} skipped: no questionnaire in {', '.join(study.cohorts)}")
            continue
        written += render_figure(name, ctx.paths, ctx.folder, request)
    return StepOutput(written, notes)


def _step_paper(ctx: ReportContext) -> list[Path]:
    from hlstudy.data.summary import dataset_summaries
    from hlstudy.paper import paper_comparison

    study = ctx.study()
    questionnaire = study.questionnaire_summary()
    frame = paper_comparison(dataset_summaries(ctx.paths.human, ctx.paths.generated), study.ratings, questionnaire,
                             study.simulated)
    return [ctx.folder.write_csv("paper_comparison.csv", frame, index=False)]


def _dataset(ctx: ReportContext) -> list[Path | str]:
    return [ctx.paths.human, ctx.paths.generated]


def _cohorts(ctx: ReportContext) -> list[Path | str]:
    if ctx.selection is None:
        return [f"no cohorts: {ctx.selection_error}"]
    names = ", ".join(ctx.selection.names)
    return [f"cohorts: {names}; allow_mixed: {ctx.selection.allow_mixed}", ctx.paths.codebook,
            *[ctx.paths.ratings / n for n in ctx.selection.names]]


def _everything(ctx: ReportContext) -> list[Path | str]:
    return [*_dataset(ctx), *_cohorts(ctx)]


STEPS: tuple[Step, ...] = (
    Step("tables", "Tables I and II from the demonstration and generated files", _step_tables, _dataset),
    Step("ratings", "descriptive results of the rating cohorts and questionnaires, participants", _step_ratings,
         _cohorts),
    Step("model", "crossed mixed model with Satterthwaite inference, logit sensitivity, ICC", _step_model,
         _cohorts),
    Step("features", "kinematic and force features of generated and human trajectories", _step_features,
         _dataset),
    Step("link", "features against ratings: crossed models, BH, Spearman, forest and scatter", _step_link,
         _everything),
    Step("learner", "retrain the GMM+GMR learner on all 52 characters and compare with the published files",
         _step_learner, _dataset),
    Step("power", "simulation-based power of the next cohort (case difference, feature effect)", _step_power,
         _everything),
    Step("figures", "the paper's figures (Fig. 3-6), Likert bars and scores per case", _step_figures,
         _everything),
    Step("paper", "every number of the paper's results beside the reproduced value", _step_paper, _everything),
)


# ---------------------------------------------------------------- fingerprints
def _files_under(path: Path) -> list[Path]:
    if path.is_file():
        return [path]
    if path.is_dir():
        return sorted(p for p in path.rglob("*") if p.is_file() and "__pycache__" not in p.parts)
    return []


def code_fingerprint() -> str:
    """SHA-256 over the package's own source files (a code change redoes every step)."""
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in _files_under(root):
        if path.suffix in (".py", ".sha256", ".toml"):
            digest.update(str(path.relative_to(root)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


def step_fingerprint(step: Step, ctx: ReportContext, code: str) -> str:
    """SHA-256 of the code, the step's name, its settings and every input file (names and bytes).

    >>> len(step_fingerprint(STEPS[0], ReportContext(ProjectPaths.at("."), Path("figures"), None), "code"))
    64
    """
    digest = hashlib.sha256(f"{code}\n{step.name}\n".encode())
    for item in step.inputs(ctx):
        if isinstance(item, str):
            digest.update(f"setting {item}\n".encode())
            continue
        root = Path(item)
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
def _selection(paths: ProjectPaths, cohorts: list[str] | None, allow_mixed: bool) -> tuple[CohortSelection | None, str]:
    from hlstudy.cohorts.folders import select_cohorts

    try:
        return select_cohorts(paths, cohorts, allow_mixed), ""
    except HlstudyError as exc:
        if cohorts:
            raise  # the user named cohorts that cannot be used: nothing to run
        return None, str(exc)


def run_report(paths: ProjectPaths, out: Path | None = None, force: bool = False,
               steps: tuple[Step, ...] = STEPS, argv: list[str] | None = None, cohorts: list[str] | None = None,
               allow_mixed: bool = False, overwrite: bool = False, allow_modified_data: bool = False) -> int:
    """Run ``steps`` in order (skipping unchanged ones), then write the report; 0 if all succeeded.

    ``cohorts`` / ``allow_mixed`` choose the rating cohorts, the same for every step
    (default: every real cohort when one exists, else the simulated one).  The dataset is
    verified first (``allow_modified_data`` analyses a changed one, marked).  Outputs that
    no step of this run owns - those of a step that failed now, or of earlier runs - are
    removed; files hlstudy did not write are never touched.

    >>> run_report(ProjectPaths.at("."))  # doctest: +SKIP
    0
    """
    out = Path(out) if out else paths.figures
    dataset = dataset_state(paths, allow_modified_data)
    previous = _load_cache(out)  # what earlier runs wrote: kept even with --force, to clean up
    adopted = {name: digest for entry in previous.values() for name, digest in entry.get("outputs", {}).items()}
    folder = project_output_folder(paths, out, overwrite=overwrite, modified_dataset=dataset.modified,
                                   adopt=adopted)
    selection, selection_error = _selection(paths, cohorts, allow_mixed)
    ctx = ReportContext(paths, out, selection, selection_error, folder, dataset)
    if selection is not None:
        if selection.note:
            print(f"cohorts: {', '.join(selection.names)} ({selection.note})", flush=True)
        for problem in selection.problems:
            print(f"hlstudy: warning: not read: {problem}", file=sys.stderr, flush=True)
    code = code_fingerprint() + ("\nmodified dataset" if dataset.modified else "")
    record = RunRecord(steps, argv if argv is not None else ["hlstudy", *sys.argv[1:]])
    cache: dict = {}
    for number, step in enumerate(steps, start=1):
        started = time.perf_counter()
        print(f"[{number}/{len(steps)}] {step.name}: {step.description} ...", flush=True)
        try:
            fingerprint = step_fingerprint(step, ctx, code)
            entry = previous.get(step.name, {})
            if not force and entry.get("fingerprint") == fingerprint and _outputs_intact(entry, out):
                cache[step.name] = entry
                record.outputs[step.name] = sorted(entry["outputs"])
                record.notes[step.name] = list(entry.get("notes", []))
                record.skipped.add(step.name)
                print(f"    skipped: inputs unchanged ({len(entry['outputs'])} files up to date)", flush=True)
                continue
            result = step.run(ctx)
        except Exception as exc:  # noqa: BLE001 - a failing step must not stop the others
            record.failed[step.name] = f"{type(exc).__name__}: {exc}"
            print(f"    FAILED {step.name}: {exc}", file=sys.stderr, flush=True)
            if not isinstance(exc, HlstudyError):
                traceback.print_exc(file=sys.stderr)
            continue
        if not isinstance(result, StepOutput):
            result = StepOutput(list(result))
        names = sorted({folder.relative(p) for p in result.files})
        cache[step.name] = {"fingerprint": fingerprint, "outputs": {n: sha256_file(out / n) for n in names},
                            "notes": result.notes}
        record.outputs[step.name] = names
        record.notes[step.name] = result.notes
        for note in result.notes:
            print(f"    note: {note}", flush=True)
        print(f"    done in {time.perf_counter() - started:.2f} s, {len(names)} files", flush=True)
    owned = {name for entry in cache.values() for name in entry["outputs"]}
    # Only what earlier report runs' steps wrote: a figure made with `hlstudy figure` stays.
    removed = [name for name in sorted(adopted) if name not in owned and name not in REPORT_FILES
               and folder.remove(name)]
    if removed:
        print(f"removed {len(removed)} output(s) that no step of this run owns (e.g. {removed[0]})", flush=True)
    write_bytes_atomic(out / CACHE_FILE, (json.dumps(cache, indent=1, sort_keys=True) + "\n").encode())
    from hlstudy.report_document import write_report

    for path in write_report(ctx, record):
        print(f"wrote {path}")
    if record.failed:
        print(f"report: {len(record.failed)} step(s) failed: {', '.join(record.failed)}", file=sys.stderr)
        return 1
    print(f"report: all {len(steps)} steps done; outputs in {out}")
    return 0
