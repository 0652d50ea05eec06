"""Running the report: every step the data supports, in order, then the report itself."""

from __future__ import annotations

import shutil
import sys
import threading
import time
import traceback
from pathlib import Path

from hlstudy.atomic import commit_folder, exclusive_run, remove_leftovers, staged_copy
from hlstudy.cohorts.folders import CohortSelection
from hlstudy.containment import check_output_folder
from hlstudy.data.fetch import dataset_state
from hlstudy.display import counted
from hlstudy.errors import HlstudyError, debugging, os_error_text
from hlstudy.hashing import sha256_file
from hlstudy.library_warnings import collected_warnings, warning_notes
from hlstudy.outputs import MANIFEST, OutputError, merge_moved_entries, project_output_folder
from hlstudy.parallel import Beside, blas_threads, can_run_beside
from hlstudy.paths import ProjectPaths
from hlstudy.report.cache import code_fingerprint, load_cache, outputs_intact, save_cache, step_fingerprint
from hlstudy.report.context import ReportContext, RunRecord, Step, StepOutput, blocks_from_json, blocks_to_json
from hlstudy.report.document import write_report
from hlstudy.report.plan import STEPS

REPORT_FILES = ("report.md", "report.html")


def _selection(paths: ProjectPaths, cohorts: list[str] | None, allow_mixed: bool) -> tuple[CohortSelection | None, str]:
    from hlstudy.cohorts.folders import RATING, names_of_kind, select_cohorts

    cohorts = names_of_kind(paths, cohorts, RATING)  # forced-choice names are the forced-choice step's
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
    """The folder the report replaces as a whole (its real path): a folder of its own, never the
    project, a parent of it, its ``.git``, the package, nor one holding or inside its inputs."""
    if out.exists() and not out.is_dir():
        raise OutputError(f"{out} is a file, not a folder: the report writes a folder of outputs; give --out a "
                          "folder's name")
    return check_output_folder(out, project=paths.root,
                               inputs=(paths.ratings, paths.questionnaires, paths.demonstrations))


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
    with exclusive_run(lock, f"{target} (another `hlstudy report`)", say=_say):
        remove_leftovers(target.parent)
        remove_leftovers(paths.ratings)  # what a killed `cohort add` / `remove` left (its owner gone)
        staged, snapshot = staged_copy(target, merged=(MANIFEST,))
        try:
            # One BLAS thread everywhere (the workers have one too): a step's last digits then do
            # not depend on the machine's cores, nor on whether it ran beside the others.
            with blas_threads(1):
                code = _run_staged(paths, staged, target, dataset, force, steps, argv, cohorts, allow_mixed,
                                   overwrite)
            moved = commit_folder(staged, target, snapshot, merge_moved_entries)
            _say_moved(moved, target)
        finally:
            if staged.exists():
                shutil.rmtree(staged, ignore_errors=True)
    if code == 0:
        print(f"report: all {len(steps)} steps done; outputs in {target}")
    return code


def _say_moved(moved: list[tuple[str, str]], target: Path) -> None:
    """One line for what was saved into the report's folder during the run (kept, not lost)."""
    if not moved:
        return
    beside = [(a, b) for a, b in moved if a != b]
    _say(f"kept {counted(len(moved), 'file')} saved into {target} during the run (e.g. {moved[0][1]})")
    for old, new in beside:
        _say(f"note: the report wrote its own {old}; the one saved meanwhile is kept as {new}")


def _report_failure(step: Step, exc: Exception, say) -> None:
    """The lines of a failed step (``say(text, err)`` prints them)."""
    if isinstance(exc, OSError):
        say(f"    FAILED {step.name}: {os_error_text(exc)}", True)
        return
    say(f"    FAILED {step.name}: {exc}", True)
    if not isinstance(exc, HlstudyError):
        _report_bug(traceback.format_exc(), say)


def _report_bug(trace: str, say) -> None:
    """A bug's traceback with ``--debug``, else the line that says how to get it."""
    if debugging():
        say(trace.rstrip("\n"), True)
    else:
        say("    (a bug: run with --debug for the traceback, and please report it)", True)


_SAYING = threading.Lock()


def _say(text: str, err: bool = False) -> None:
    """One whole line on stdout (stderr with ``err``): the side process's lines come from
    another thread."""
    stream = sys.stderr if err else sys.stdout
    with _SAYING:
        stream.write(text + "\n")
        stream.flush()


def _run_step(ctx: ReportContext, number: int, total: int, step: Step, say=_say, beside: bool = False
              ) -> StepOutput | str:
    """Run one step: its output (with the warnings it raised as notes), or why it failed.
    An OSError (disk full, a folder in the way) is raised: no later step could write either.
    ``beside``: it runs in the second process, so its lines are marked (they interleave)."""
    started = time.perf_counter()
    say(f"[{number}/{total}] {step.name}{' (beside)' if beside else ''}: {step.description} ...", False)
    try:
        with collected_warnings() as caught:
            result = step.run(ctx)
    except Exception as exc:  # noqa: BLE001 - a failing step must not stop the others
        _report_failure(step, exc, say)
        if isinstance(exc, OSError):
            # The user's to fix: one line with the path at the error boundary (exit 2), no traceback.
            raise
        return f"{type(exc).__name__}: {exc}"
    if not isinstance(result, StepOutput):
        result = StepOutput(list(result))
    result.notes = list(result.notes) + warning_notes(caught)
    for note in result.notes:
        say(f"    note ({step.name}): {note}", False)
    say(f"    {step.name} done in {time.perf_counter() - started:.2f} s, {counted(len(set(result.files)), 'file')}",
        False)
    return result


def _side_lane(send, ctx: ReportContext, planned: list[tuple[int, Step]], total: int) -> None:
    """The side steps, in order, in the second process: each one's lines and outcome go to
    the parent through ``send``."""
    ctx.progress = False  # one progress bar on the terminal: the parent's
    say = lambda text, err=False: send(("say", text, err))  # noqa: E731
    for number, step in planned:
        try:
            outcome = _run_step(ctx, number, total, step, say, beside=True)
        except OSError as exc:
            send(("oserror", step.name, exc))
            return
        send(("step", step.name, outcome))


def _run_steps(ctx: ReportContext, planned: list[tuple[int, Step]], total: int) -> dict[str, StepOutput | str]:
    """Run the planned steps: the side steps (``Step.side``) in a second process beside the
    others when there are both and the machine has the cores; else all in order here."""
    outcomes: dict[str, StepOutput | str] = {}
    side = [(n, s) for n, s in planned if s.side]
    main = [(n, s) for n, s in planned if not s.side]
    if not side or not main or not can_run_beside():
        for number, step in planned:
            outcomes[step.name] = _run_step(ctx, number, total, step)
        return outcomes
    _load_shared(ctx)
    raised: list[OSError] = []
    interrupted: list[str] = []

    def hear(message: tuple) -> None:
        kind = message[0]
        if kind == "say":
            _say(message[1], message[2])
        elif kind == "step":
            outcomes[message[1]] = message[2]
        elif kind == "oserror":
            raised.append(message[2])
        elif kind == "interrupted" or (kind == "died" and (message[1] or 0) < 0):
            # ended by a signal: an interruption (exit 130, the old report kept), never "a bug"
            interrupted.append("the side process was interrupted" if kind == "interrupted"
                               else f"the side process was ended by signal {-message[1]}")
        else:  # "crashed" (traceback text) or "died" (exit code): the side steps not done fail
            detail = message[1].strip().splitlines()[-1] if kind == "crashed" else f"exit code {message[1]}"
            _say(f"    the side process ended unexpectedly ({detail})", True)
            if kind == "crashed":
                _report_bug(message[1], _say)

    _say(f"steps {', '.join(str(n) for n, _ in side)} run beside the others in a second process: their lines "
         "are marked (beside) and come between the others'")
    with Beside(_side_lane, (ctx, side, total), hear) as lane:
        for number, step in main:
            outcomes[step.name] = _run_step(ctx, number, total, step)
        lane.wait()
    if interrupted:
        from hlstudy.parallel import WorkerInterrupted

        raise WorkerInterrupted(interrupted[0])
    if raised:
        raise raised[0]
    for _, step in side:
        outcomes.setdefault(step.name, f"RuntimeError: the {step.name} step ended with its process")
    return outcomes


def _load_shared(ctx: ReportContext) -> None:
    """What steps on both sides read, loaded once before the side process parts (a loading
    error is left for the steps, which meet it again and fail as they would alone)."""
    for load in (ctx.demonstrations, ctx.generated, ctx.study):
        try:
            load()
        except Exception:  # noqa: BLE001, S112 - see the docstring
            continue


def _run_staged(paths: ProjectPaths, out: Path, target: Path, dataset, force: bool, steps: tuple[Step, ...],
                argv: list[str] | None, cohorts: list[str] | None, allow_mixed: bool, overwrite: bool) -> int:
    """The report's steps writing into ``out`` (the staged copy of ``target``)."""
    previous = load_cache(out)  # what earlier runs wrote: kept even with --force, to clean up
    adopted = {name: digest for entry in previous.values() for name, digest in entry.get("outputs", {}).items()}
    folder = project_output_folder(paths, out, overwrite=overwrite, modified_dataset=dataset.modified,
                                   adopt=adopted)
    from hlstudy.cohorts.folders import select_forced_choice

    selection, selection_error = _selection(paths, cohorts, allow_mixed)
    forced_choice, forced_choice_note = select_forced_choice(paths, cohorts, allow_mixed, selection)
    ctx = ReportContext(paths, out, selection, selection_error, folder, dataset, forced_choice=forced_choice,
                        forced_choice_note=forced_choice_note)
    if selection is not None:
        if selection.note:
            print(f"cohorts: {', '.join(selection.names)} ({selection.note})", flush=True)
        for problem in selection.problems:
            print(f"hlstudy: warning: not read: {problem}", file=sys.stderr, flush=True)
    code = code_fingerprint() + ("\nmodified dataset" if dataset.modified else "")
    record = RunRecord(steps, argv if argv is not None else ["hlstudy", *sys.argv[1:]])
    cache: dict = {}
    decided: dict[str, tuple[str, object]] = {}  # step -> ("kept", entry), ("failed", why) or ("run", fingerprint)
    for number, step in enumerate(steps, start=1):
        try:
            fingerprint = step_fingerprint(step, ctx, code)
        except Exception as exc:  # noqa: BLE001 - a step whose inputs cannot be read fails alone
            _say(f"[{number}/{len(steps)}] {step.name}: {step.description} ...")
            _report_failure(step, exc, _say)
            if isinstance(exc, OSError):
                raise
            decided[step.name] = ("failed", f"{type(exc).__name__}: {exc}")
            continue
        entry = previous.get(step.name, {})
        if _kept(entry, step, fingerprint, out, force):
            _say(f"[{number}/{len(steps)}] {step.name}: {step.description} ...")
            _say(f"    skipped: inputs unchanged ({counted(len(entry['outputs']), 'file')} up to date)")
            decided[step.name] = ("kept", entry)
        else:
            decided[step.name] = ("run", fingerprint)
    outcomes = _run_steps(ctx, [(number, step) for number, step in enumerate(steps, start=1)
                                if decided[step.name][0] == "run"], len(steps))
    for step in steps:  # the record in step order, wherever each step ran
        kind, detail = decided[step.name]
        if kind == "kept":
            cache[step.name] = detail
            record.outputs[step.name] = sorted(detail["outputs"])
            record.notes[step.name] = list(detail.get("notes", []))
            if detail["section"]:
                record.sections[step.name] = blocks_from_json(detail["section"])
            record.skipped.add(step.name)
            continue
        outcome = outcomes[step.name] if kind == "run" else detail
        if isinstance(outcome, str):
            record.failed[step.name] = outcome
            continue
        names = sorted({folder.relative(p) for p in outcome.files})
        cache[step.name] = {"fingerprint": detail, "outputs": {n: sha256_file(out / n) for n in names},
                            "notes": outcome.notes, "section": blocks_to_json(outcome.section)}
        record.outputs[step.name] = names
        record.notes[step.name] = outcome.notes
        if outcome.section:
            record.sections[step.name] = outcome.section
    owned = {name for entry in cache.values() for name in entry["outputs"]}
    # Only what earlier report runs' steps wrote: a figure made with `hlstudy figure` stays.
    removed = [name for name in sorted(adopted) if name not in owned and name not in REPORT_FILES
               and folder.remove(name)]
    if removed:
        print(f"removed {counted(len(removed), 'output')} that no step of this run owns (e.g. "
              f"{removed[0]})", flush=True)
    save_cache(out, cache)
    for path in write_report(ctx, record):
        print(f"wrote {target / Path(path).relative_to(out)}")
    if record.failed:
        print(f"report: {counted(len(record.failed), 'step')} failed: {', '.join(record.failed)}", file=sys.stderr)
        return 1
    return 0
