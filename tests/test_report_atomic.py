"""The report's folder changes as a whole (issue 26): a killed report leaves every file of
the old run or every file of the new one, a second report on the same folder refuses while
the first runs, and the folder the report swaps is never the project itself.  Before the
issue a killed ``make report`` left ``figures/`` mixed (new tables, old ``report.md``)."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from hlstudy.atomic import BusyError
from hlstudy.containment import ContainmentError
from hlstudy.paths import ProjectPaths
from hlstudy.report import run_report

#: End to end (a report run, a browser, a notebook kernel): `make test-fast` leaves it out.
pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
N_FILES = 12

# A report of one step that writes N_FILES files one after the other, each naming its run.
SCRIPT = textwrap.dedent(f"""
    import sys, time
    from pathlib import Path
    from hlstudy.paths import ProjectPaths
    from hlstudy.report import run_report
    from hlstudy.report.context import Step, StepOutput

    token, out, pause = sys.argv[1], Path(sys.argv[2]), float(sys.argv[3])

    def run(ctx):
        files = []
        for k in range({N_FILES}):
            files.append(ctx.folder.write_text(f"part_{{k:02d}}.txt", token + "\\n"))
            time.sleep(pause)
        return StepOutput(files, notes=[token])

    step = Step("parts", "files that name their run", run, lambda ctx: [token])
    sys.exit(run_report(ProjectPaths.at({str(REPO)!r}), out, steps=(step,), argv=["test"]))
""")


def _start(token: str, out: Path, pause: float) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", SCRIPT, token, str(out), str(pause)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _tokens(out: Path) -> set[str]:
    parts = sorted(out.glob("part_*.txt"))
    assert len(parts) == N_FILES, [p.name for p in parts]
    tokens = {p.read_text().strip() for p in parts}
    report = (out / "report.md").read_text()
    assert len(tokens) == 1 and next(iter(tokens)) in report, (tokens, report[:200])
    return tokens


def test_sigkill_at_several_moments_leaves_the_old_run_or_the_new(tmp_path):
    out = tmp_path / "figures"
    first = _start("old", out, 0.0)
    assert first.wait(timeout=120) == 0, first.stderr.read()
    started = time.perf_counter()
    timing = _start("timing", out, 0.04)
    assert timing.wait(timeout=120) == 0
    duration = time.perf_counter() - started
    seen = set()
    for k, fraction in enumerate((0.3, 0.5, 0.65, 0.8, 0.9, 0.95, 1.0)):
        token = f"new-{k}"
        before = _tokens(out)
        process = _start(token, out, 0.04)
        time.sleep(duration * fraction)
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=60)
        after = _tokens(out)  # complete and from one run
        assert after in (before, {token})
        seen.add("new" if after == {token} else "old")
    # A killed run's staging copy is hidden; the next run deletes it.
    finished = _start("last", out, 0.0)
    assert finished.wait(timeout=120) == 0
    assert _tokens(out) == {"last"}
    assert not [p for p in out.parent.iterdir() if p.name.startswith((".hlstudy-staging", ".hlstudy-trash"))]
    assert "old" in seen  # a kill mid-run kept the old run whole


def test_a_second_report_on_the_same_folder_refuses_while_the_first_runs(tmp_path, capsys):
    out = tmp_path / "figures"
    slow = _start("slow", out, 0.3)
    try:
        lock = tmp_path / ".figures.hlstudy-report.lock"
        deadline = time.time() + 60
        while not (lock.is_file() and "pid" in lock.read_text()) and time.time() < deadline:
            time.sleep(0.05)
        with pytest.raises(BusyError, match=r"is being written by hlstudy \(pid \d+, started .*\); wait for it"):
            run_report(ProjectPaths.discover(), out, steps=(), argv=["second"])
        from hlstudy.cli import main

        assert main(["--root", str(REPO), "report", "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert "another `hlstudy report`" in err and "Traceback" not in err and err.count("\n") == 1
    finally:
        assert slow.wait(timeout=120) == 0
    assert _tokens(out) == {"slow"}


@pytest.mark.parametrize("where", ["root", "parent of root", "ratings"])
def test_the_report_never_swaps_the_project_or_an_input_folder(where):
    paths = ProjectPaths.discover()
    out = {"root": paths.root, "parent of root": paths.root.parent, "ratings": paths.ratings}[where]
    with pytest.raises(ContainmentError, match="holds the project|which holds inputs"):
        run_report(paths, out, steps=(), argv=["test"])
