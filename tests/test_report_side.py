"""`hlstudy report` runs its side steps (``Step.side``) in a second process beside the others
(issue 27): the same files as in turn, failures named, a dying or killed process handled."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

import hlstudy.report.runner as runner
from conftest import copy_shipped
from hlstudy.parallel import Beside
from hlstudy.paths import ProjectPaths
from hlstudy.report import STEPS, Step, StepOutput, run_report

ARGV = ["hlstudy", "report"]
TABLES, RATINGS = (next(s for s in STEPS if s.name == name) for name in ("tables", "ratings"))


@pytest.fixture(scope="module")
def project(dataset_dir, tmp_path_factory) -> ProjectPaths:
    root = tmp_path_factory.mktemp("project")
    copy_shipped(root)
    return ProjectPaths.at(root, dataset_dir)


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _pid_step(name: str, side: bool, pids: Path) -> Step:
    """A step that writes one file and notes (outside the outputs) which process ran it."""

    def run(ctx):
        with open(pids, "a") as handle:
            handle.write(f"{name} {os.getpid()}\n")
        return StepOutput([ctx.folder.write_text(f"{name}.txt", f"{name}\n")])

    return Step(name, f"the {name} step", run, lambda ctx: [], side=side)


def _ran_in(pids: Path) -> dict[str, int]:
    return {line.split()[0]: int(line.split()[1]) for line in pids.read_text().splitlines()}


@pytest.mark.slow
def test_side_steps_run_in_a_second_process_and_give_the_files_of_a_run_in_turn(project, tmp_path, monkeypatch):
    pids = tmp_path / "pids.txt"
    steps = (TABLES, _pid_step("here", False, pids), RATINGS, _pid_step("beside", True, pids))
    monkeypatch.setattr(runner, "can_run_beside", lambda: False)
    assert run_report(project, tmp_path / "in_turn", steps=steps, argv=ARGV) == 0
    assert set(_ran_in(pids).values()) == {os.getpid()}
    pids.unlink()
    monkeypatch.setattr(runner, "can_run_beside", lambda: True)
    assert run_report(project, tmp_path / "beside", steps=steps, argv=ARGV) == 0
    ran = _ran_in(pids)
    assert ran["here"] == os.getpid() and ran["beside"] != os.getpid()
    in_turn, beside = _files(tmp_path / "in_turn"), _files(tmp_path / "beside")
    assert sorted(in_turn) == sorted(beside)
    assert [name for name in in_turn if in_turn[name] != beside[name]] == []  # report.md included


def test_a_failing_side_step_is_named_and_every_other_step_still_runs(project, tmp_path, monkeypatch, capsys):
    def broken(ctx):
        raise ValueError("planted failure beside")

    monkeypatch.setattr(runner, "can_run_beside", lambda: True)
    steps = (Step("broken", "always fails", broken, lambda ctx: [], side=True), TABLES,
             _pid_step("here", False, tmp_path / "pids.txt"), RATINGS)
    out = tmp_path / "out"
    assert run_report(project, out, steps=steps, argv=ARGV) == 1
    captured = capsys.readouterr()
    assert "FAILED broken: planted failure beside" in captured.err
    assert "tables done in" in captured.out and "ratings done in" in captured.out
    assert (out / "table_1_demonstrations.csv").is_file() and (out / "here.txt").is_file()
    assert (out / "ratings_overall.csv").is_file()
    text = (out / "report.md").read_text()
    assert "1 step FAILED: broken" in text and "FAILED: ValueError: planted failure beside" in text


def test_a_side_step_that_cannot_write_ends_the_run_and_leaves_no_folder(project, tmp_path, monkeypatch):
    def disk_full(ctx):
        raise OSError(28, "No space left on device", str(ctx.out / "x.csv"))

    monkeypatch.setattr(runner, "can_run_beside", lambda: True)
    steps = (Step("full", "hits a full disk", disk_full, lambda ctx: [], side=True),
             _pid_step("here", False, tmp_path / "pids.txt"))
    out = tmp_path / "out"
    with pytest.raises(OSError, match="No space left on device"):
        run_report(project, out, steps=steps, argv=ARGV)
    assert not out.exists()  # the staged run was thrown away, as for a step of this process


def test_a_side_process_that_dies_fails_its_steps_and_the_others_stand(project, tmp_path, monkeypatch, capsys):
    def dies(ctx):
        os._exit(3)

    monkeypatch.setattr(runner, "can_run_beside", lambda: True)
    steps = (Step("dies", "ends its process", dies, lambda ctx: [], side=True), TABLES,
             _pid_step("here", False, tmp_path / "pids.txt"))
    out = tmp_path / "out"
    assert run_report(project, out, steps=steps, argv=ARGV) == 1
    captured = capsys.readouterr()
    assert "the side process ended unexpectedly (exit code 3)" in captured.err
    text = (out / "report.md").read_text()
    assert "2 steps FAILED: dies, tables" in text
    assert (out / "here.txt").is_file()


def test_the_child_reports_what_it_raised_and_its_messages_come_in_order():
    def child(send, n):
        for i in range(n):
            send(("value", i))
        raise RuntimeError("planted")

    got: list[tuple] = []
    with Beside(child, (50,), got.append) as side:
        side.wait()
    assert [m[1] for m in got[:50]] == list(range(50))
    assert got[50][0] == "crashed" and "RuntimeError: planted" in got[50][1] and len(got) == 51


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the kernel's parent-death signal is Linux's")
def test_a_killed_parent_takes_its_side_process_with_it(tmp_path):
    pid_file = tmp_path / "child.pid"
    script = textwrap.dedent(f"""
        import os, signal, time
        from hlstudy.parallel import Beside

        def child(send, path):
            open(path, "w").write(str(os.getpid()))
            time.sleep(120)

        side = Beside(child, ({str(pid_file)!r},), lambda message: None)
        while not os.path.exists({str(pid_file)!r}) or not open({str(pid_file)!r}).read():
            time.sleep(0.01)
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    result = subprocess.run([sys.executable, "-c", script], timeout=120)
    assert result.returncode == -9
    child = int(pid_file.read_text())
    deadline = time.monotonic() + 10
    while Path(f"/proc/{child}").exists() and time.monotonic() < deadline:
        # a zombie until init reaps it: gone once its state says so
        state = Path(f"/proc/{child}/stat").read_text().split()[2] if Path(f"/proc/{child}/stat").exists() else "X"
        if state in ("Z", "X"):
            break
        time.sleep(0.05)
    state = Path(f"/proc/{child}/stat").read_text().split()[2] if Path(f"/proc/{child}/stat").exists() else "X"
    assert state in ("Z", "X"), f"the side process {child} outlived its parent (state {state})"


def _in_session(session: int) -> list[int]:
    """The live processes of a session (zombies left out)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[3]) == session and fields[0] != "Z":
            found.append(int(stat.parent.name))
    return found


def _as_from_a_terminal() -> None:
    """Ctrl-C as a terminal delivers it (not ignored, as in a background job)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)


# `hlstudy report` whose two steps, one beside the other, each wait on 40 items in two workers.
WAITING_REPORT = textwrap.dedent("""
    import sys, time
    import hlstudy.report as report
    import hlstudy.report.runner as runner
    from hlstudy.cli.main import main
    from hlstudy.parallel import map_in_order
    from hlstudy.report.context import Step, StepOutput

    def waits(ctx):
        map_in_order(time.sleep, [0.3] * 40, jobs=2)
        return StepOutput([])

    steps = (Step("here", "waits here", waits, lambda ctx: []),
             Step("beside", "waits beside", waits, lambda ctx: [], side=True))
    runner.can_run_beside = lambda: True
    real = report.run_report
    report.run_report = lambda paths, **options: real(paths, steps=steps, **options)
    sys.exit(main(["--root", sys.argv[1], "report", "--out", sys.argv[2]]))
""")


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_ctrl_c_with_both_processes_busy_ends_everything_at_once_in_one_line(tmp_path):
    """Before, the workers went on with the queued items and an idle one printed a traceback."""
    import signal

    out = tmp_path / "figures"
    process = subprocess.Popen([sys.executable, "-c", WAITING_REPORT, str(Path(__file__).resolve().parents[1]),
                                str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True, preexec_fn=_as_from_a_terminal)
    seen = set()
    for line in process.stdout:
        seen |= {name for name in ("[1/2] here:", "[2/2] beside (beside):") if line.startswith(name)}
        if len(seen) == 2:
            break
    time.sleep(0.5)
    assert len(_in_session(process.pid)) >= 6  # this command, its side process, two workers each
    os.killpg(process.pid, signal.SIGINT)
    interrupted = time.monotonic()
    assert process.wait(timeout=60) == 130
    assert time.monotonic() - interrupted < 3  # the 2 x 30-odd items not started are dropped
    assert process.stderr.read().splitlines() == ["hlstudy: interrupted (every file is written whole or not at all)"]
    deadline = time.monotonic() + 10
    while _in_session(process.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _in_session(process.pid) == []
    left = [p.name for p in tmp_path.iterdir() if not p.name.endswith(".hlstudy-report.lock")]  # the lock stays
    assert not out.exists() and left == []  # no staging copy left either
