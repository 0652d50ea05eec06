"""Running the report: every step the data supports, in order, then the report itself."""

from __future__ import annotations

import shutil
import sys
import time
import traceback
from pathlib import Path

from hlstudy.atomic import commit_folder, exclusive_run, remove_leftovers, staged_copy
from hlstudy.cohorts.folders import CohortSelection
from hlstudy.data.fetch import dataset_state
from hlstudy.errors import HlstudyError, debugging, os_error_text
from hlstudy.hashing import sha256_file
from hlstudy.library_warnings import collected_warnings, warning_notes
from hlstudy.outputs import OutputError, project_output_folder
from hlstudy.paths import ProjectPaths
from hlstudy.report.cache import code_fingerprint, load_cache, outputs_intact, save_cache, step_fingerprint
from hlstudy.report.context import ReportContext, RunRecord, Step, StepOutput, blocks_from_json, blocks_to_json
from hlstudy.report.document import write_report
from hlstudy.report.plan import STEPS

REPORT_FILES = ("report.md", "report.html")


def _selection(paths: ProjectPaths, cohorts: list[str] | None, allow_mixed: bool) -> tuple[CohortSelection | None, str]:
    from hlstudy.cohorts.folders import select_cohorts

    try:
        return select_cohorts(paths, cohorts, allow_mixed), ""
    except HlstudyError as exc:
        if cohorts:
            raise  # the user named cohorts that cannot be used: nothing to run
        return None, str(exc)


def _kept(entry: dict, step: Step, fingerprint: str, out: Path, force: bool) -> bool:
    """True if the cached run of ``step`` still stands (same fingerprint, outputs intact)."""
    return (not force and entry.get("fingerprint") == fingerprint and "section" in entry
            and outputs_intact(entry, out))


def _report_folder(paths: ProjectPaths, out: Path) -> Path:
    """The folder the report replaces as a whole: never the project, nor one holding its inputs."""
    out = out.resolve() if out.is_symlink() else out.absolute()
    if out.exists() and not out.is_dir():
        raise OutputError(f"{out} is a file, not a folder: the report writes a folder of outputs; give --out a "
                          "folder's name")
    for folder in (paths.ratings, paths.questionnaires, paths.demonstrations):
        folder = folder.absolute()
        if out.is_relative_to(folder) or folder.is_relative_to(out):
            raise OutputError(f"{out} holds the project's inputs ({folder.name}/): the report replaces its output "
                              "folder as a whole, so --out must be a folder of its own (e.g. figures/ or results/)")
    for folder in (paths.root, Path.home()):
        if folder.absolute().is_relative_to(out):
            raise OutputError(f"{out} holds the project's inputs (it holds {folder.absolute()}): the report replaces "
                              "its output folder as a whole, so --out must be a folder of its own (e.g. figures/)")
    return out


def run_report(paths: ProjectPaths, out: Path | None = None, force: bool = False,
               steps: tuple[Step, ...] = STEPS, argv: list[str] | None = None, cohorts: list[str] | None = None,
               allow_mixed: bool = False, overwrite: bool = False, allow_modified_data: bool = False) -> int:
    """Run ``steps`` in order (skipping unchanged ones), then write the report; 0 if all succeeded.

    ``cohorts`` / ``allow_mixed`` choose the rating cohorts, the same for every step
    (default: every real cohort when one exists, else the simulated one).  The dataset is
    verified first (``allow_modified_data`` analyses a changed one, marked).  Outputs that
    no step of this run owns - those of a step that failed now, or of earlier runs - are
    removed; files hlstudy did not write are never touched.

    The run builds its outputs in a hidden copy of the folder and swaps it in at the end
    (one ``renameat2`` exchange), so after a kill the folder is wholly the old run or wholly
    the new one; a second report on the same folder meanwhile refuses (a lock).

    >>> import tempfile
    >>> from hlstudy.report.steps import ratings
    >>> run_report(ProjectPaths.discover(), Path(tempfile.mkdtemp()), steps=(ratings.STEP,), argv=["doctest"])
    [1/1] ratings: ...
    0
    """
    target = _report_folder(paths, Path(out) if out else paths.figures)
    dataset = dataset_state(paths, allow_modified_data)  # a changed dataset is refused before anything is staged
    lock = target.parent / f".{target.name}.hlstudy-report.lock"
    with exclusive_run(lock, f"{target} (another `hlstudy report`)"):
        remove_leftovers(target.parent)
        staged = staged_copy(target)
        try:
            code = _run_staged(paths, staged, target, dataset, force, steps, argv, cohorts, allow_mixed, overwrite)
            commit_folder(staged, target)
        finally:
            if staged.exists():
                shutil.rmtree(staged, ignore_errors=True)
    if code == 0:
        print(f"report: all {len(steps)} steps done; outputs in {target}")
    return code


def _run_staged(paths: ProjectPaths, out: Path, target: Path, dataset, force: bool, steps: tuple[Step, ...],
                argv: list[str] | None, cohorts: list[str] | None, allow_mixed: bool, overwrite: bool) -> int:
    """The report's steps writing into ``out`` (the staged copy of ``target``)."""
    previous = load_cache(out)  # what earlier runs wrote: kept even with --force, to clean up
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
            if _kept(entry, step, fingerprint, out, force):
                cache[step.name] = entry
                record.outputs[step.name] = sorted(entry["outputs"])
                record.notes[step.name] = list(entry.get("notes", []))
                if entry["section"]:
                    record.sections[step.name] = blocks_from_json(entry["section"])
                record.skipped.add(step.name)
                print(f"    skipped: inputs unchanged ({len(entry['outputs'])} files up to date)", flush=True)
                continue
            with collected_warnings() as caught:
                result = step.run(ctx)
        except Exception as exc:  # noqa: BLE001 - a failing step must not stop the others
            record.failed[step.name] = f"{type(exc).__name__}: {exc}"
            if isinstance(exc, OSError):
                # Disk full, a folder in the way: no later step can write either. The user's to fix:
                # one line with the path at the error boundary (exit 2), no traceback.
                print(f"    FAILED {step.name}: {os_error_text(exc)}", file=sys.stderr, flush=True)
                raise
            print(f"    FAILED {step.name}: {exc}", file=sys.stderr, flush=True)
            if not isinstance(exc, HlstudyError) and debugging():
                traceback.print_exc(file=sys.stderr)
            elif not isinstance(exc, HlstudyError):
                print("    (a bug: run with --debug for the traceback, and please report it)", file=sys.stderr)
            continue
        if not isinstance(result, StepOutput):
            result = StepOutput(list(result))
        result.notes = list(result.notes) + warning_notes(caught)
        names = sorted({folder.relative(p) for p in result.files})
        cache[step.name] = {"fingerprint": fingerprint, "outputs": {n: sha256_file(out / n) for n in names},
                            "notes": result.notes, "section": blocks_to_json(result.section)}
        record.outputs[step.name] = names
        record.notes[step.name] = result.notes
        if result.section:
            record.sections[step.name] = result.section
        for note in result.notes:
            print(f"    note: {note}", flush=True)
        print(f"    done in {time.perf_counter() - started:.2f} s, {len(names)} files", flush=True)
    owned = {name for entry in cache.values() for name in entry["outputs"]}
    # Only what earlier report runs' steps wrote: a figure made with `hlstudy figure` stays.
    removed = [name for name in sorted(adopted) if name not in owned and name not in REPORT_FILES
               and folder.remove(name)]
    if removed:
        print(f"removed {len(removed)} output(s) that no step of this run owns (e.g. {removed[0]})", flush=True)
    save_cache(out, cache)
    for path in write_report(ctx, record):
        print(f"wrote {target / Path(path).relative_to(out)}")
    if record.failed:
        print(f"report: {len(record.failed)} step(s) failed: {', '.join(record.failed)}", file=sys.stderr)
        return 1
    return 0
