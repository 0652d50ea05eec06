"""Nothing outside its folder is ever touched, nothing a user saved is lost (issue 38, part 1).

Each case was tried on main at 1f31052 and went wrong there: a file saved into the report's
folder during a run was gone after the swap; ``--out ..`` copied the parent folder into itself;
crafted listings and manifests had files outside the folder deleted; a link at the lock file
had its target overwritten; a link inside the output folder was written through; a report
killed with SIGKILL left its workers holding the lock.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from conftest import copy_shipped
from hlstudy.cli import main
from hlstudy.containment import PACKAGE, ContainmentError, check_output_folder, contained_path, plain_name
from hlstudy.outputs import MANIFEST, OutputFolder
from hlstudy.paths import ProjectPaths
from hlstudy.report import run_report
from hlstudy.report.context import Step, StepOutput

REPO = Path(__file__).resolve().parents[1]
SHIPPED = Path(os.environ["HLSTUDY_ROOT"])

# A report of one step that writes 8 files, pausing between them; with "workers" it first
# runs 2 worker processes (map_in_order) that sleep; with a release file (argv[5]) it waits after the
# first file until that file exists (so a test acts during the run however loaded the machine is).
SCRIPT = textwrap.dedent(f"""
    import sys, time
    from pathlib import Path
    from hlstudy.parallel import map_in_order
    from hlstudy.paths import ProjectPaths
    from hlstudy.report import run_report
    from hlstudy.report.context import Step, StepOutput

    token, out, pause, mode = sys.argv[1], Path(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
    release = Path(sys.argv[5]) if len(sys.argv) > 5 else None

    def run(ctx):
        if mode == "workers":
            map_in_order(time.sleep, [30.0, 30.0], jobs=2)
        files = []
        for k in range(8):
            files.append(ctx.folder.write_text(f"part_{{k}}.txt", token + "\\n"))
            time.sleep(pause)
            deadline = time.time() + 120
            while k == 0 and release is not None and not release.exists() and time.time() < deadline:
                time.sleep(0.05)
        return StepOutput(files, notes=[token])

    step = Step("parts", "files that name their run", run, lambda ctx: [token])
    sys.exit(run_report(ProjectPaths.at({str(REPO)!r}), out, steps=(step,), argv=["test"]))
""")


def _start(token: str, out: Path, pause: float, mode: str = "plain", release: Path | None = None
           ) -> subprocess.Popen:
    extra = [str(release)] if release is not None else []
    return subprocess.Popen([sys.executable, "-c", SCRIPT, token, str(out), str(pause), mode, *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _finish(process: subprocess.Popen, timeout: float = 120) -> tuple[int, str, str]:
    """Exit status, stdout and stderr of a process once it ends (its pipes closed)."""
    out, err = process.communicate(timeout=timeout)
    return process.returncode, out, err


def _wait_for(condition, timeout: float = 60.0) -> None:
    deadline = time.time() + timeout
    while not condition():
        assert time.time() < deadline, "timed out"
        time.sleep(0.05)


def _staging(parent: Path) -> list[Path]:
    return [p for p in parent.iterdir() if p.name.startswith(".hlstudy-staging-")]


def _in_step(parent: Path) -> bool:
    """True once the run is inside its step (its staged copy complete, its first file written, paused
    for the release): a file the test changes then is a change made during the run, never one the
    staged copy picks up as it links the folder's files."""
    def said_new(staged: Path) -> bool:
        try:
            return (staged / "part_0.txt").read_text() == "new\n"
        except OSError:
            return False

    return any(said_new(staged) for staged in _staging(parent))


def _tree(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


# ------------------------------------------------------------------ the report's swap
@pytest.mark.slow
def test_files_saved_into_the_report_folder_during_a_run_survive_the_swap(tmp_path, capsys):
    out = tmp_path / "figures"
    assert _finish(_start("old", out, 0.0))[0] == 0
    release = tmp_path / "release"
    run = _start("new", out, 0.05, release=release)   # it waits for the files below, however long they take
    try:
        _wait_for(lambda: _in_step(tmp_path))
        (out / "my notes.txt").write_text("a user's own file")
        # an editor's save: a new file put in place of the output (an edit in place is refused below)
        (out / "edit.tmp").write_text("the user's edit of an output the report rewrites")
        (out / "edit.tmp").replace(out / "part_7.txt")
        (out / "drafts").mkdir()
        (out / "drafts" / "plan.md").write_text("plan")
        assert main(["--root", str(SHIPPED), "figure", "boxplot", "--out", str(out)]) == 0  # into the folder
        assert main(["--root", str(SHIPPED), "figure", "boxplot", "--out", str(out / "y")]) == 0  # a new subfolder
        capsys.readouterr()
        assert run.poll() is None, "the report ended before the files were saved"
    finally:
        release.touch()
        code, said, err = _finish(run)
    assert code == 0, err
    files = _tree(out)
    assert files["my notes.txt"] == b"a user's own file" and files["drafts/plan.md"] == b"plan"
    assert {"fig6_boxplot.pdf", "fig6_boxplot.png", "y/fig6_boxplot.pdf", "y/fig6_boxplot.png"} <= set(files)
    assert files["part_7.txt"] == b"new\n"  # the report's own, and the user's edit beside it
    assert files["part_7 (yours).txt"] == b"the user's edit of an output the report rewrites"
    assert "kept 6 files saved into" in said and "kept as part_7 (yours).txt" in said
    # hlstudy still knows the figure as its own: drawn again into the folder without --overwrite
    assert main(["--root", str(SHIPPED), "figure", "boxplot", "--out", str(out)]) == 0
    assert OutputFolder(out).owns("fig6_boxplot.png") and OutputFolder(out / "y").owns("fig6_boxplot.png")


@pytest.mark.slow
def test_a_file_deleted_during_a_run_stays_deleted_and_the_copy_shares_the_files(tmp_path):
    out = tmp_path / "figures"
    assert _finish(_start("old", out, 0.0))[0] == 0
    (out / "big.bin").write_bytes(os.urandom(1 << 16))
    inode = (out / "big.bin").stat().st_ino
    release = tmp_path / "release"
    run = _start("new", out, 0.05, release=release)
    try:
        _wait_for(lambda: _in_step(tmp_path))
        staged = _staging(tmp_path)[0]
        _wait_for(lambda: (staged / "big.bin").exists())
        assert (staged / "big.bin").stat().st_ino == inode  # a hard link, not a copy of the bytes
        (out / "report.html").unlink()
        (out / "part_1.txt").unlink()
    finally:
        release.touch()
        code, _, err = _finish(run)
    assert code == 0, err
    assert (out / "big.bin").stat().st_ino == inode and (out / "report.html").exists()  # written anew by the run
    assert (out / "part_1.txt").exists()  # deleted before the run wrote it again


@pytest.mark.slow
def test_an_output_edited_in_place_during_a_run_is_kept_and_the_step_says_so(tmp_path):
    out = tmp_path / "figures"
    assert _finish(_start("old", out, 0.0))[0] == 0
    release = tmp_path / "release"
    run = _start("new", out, 0.05, release=release)
    try:
        _wait_for(lambda: _in_step(tmp_path))
        with open(out / "part_6.txt", "a") as handle:  # the same file as the staged copy's
            handle.write("the user's line\n")
    finally:
        release.touch()
        code, _, err = _finish(run)
    assert code == 1 and "part_6.txt exists and was not written by hlstudy (or was changed since)" in err
    assert (out / "part_6.txt").read_text() == "old\nthe user's line\n"


# ------------------------------------------------------------------ --out
@pytest.fixture
def scratch_project(tmp_path) -> Path:
    project = copy_shipped(tmp_path / "project")
    (project / ".git").mkdir()
    (project / ".git" / "HEAD").write_text("ref: refs/heads/main\n")
    return project


def _listing(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


@pytest.mark.parametrize("command", [["report"], ["figure", "boxplot"], ["learn", "--char", "L_Uppercase"],
                                     ["stimuli"], ["experiment", "build"]])
@pytest.mark.parametrize("where", ["..", ".", ".git", ".git/objects", "package", "home's parent"])
def test_out_may_not_be_the_project_its_parent_git_or_the_package(scratch_project, monkeypatch, capsys, command,
                                                                   where, dataset_dir):
    monkeypatch.chdir(scratch_project)
    out = {"package": str(PACKAGE), "home's parent": str(Path.home().parent)}.get(where, where)
    before = (_listing(scratch_project), _listing(scratch_project.parent), _listing(PACKAGE.parent))
    code = main(["--root", str(scratch_project), "--data-dir", str(dataset_dir), *command, "--out", out])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and "give --out a folder of its own" in err and "Traceback" not in err
    assert (_listing(scratch_project), _listing(scratch_project.parent), _listing(PACKAGE.parent)) == before


def test_the_rule_resolves_links_and_dot_dot(tmp_path):
    project = tmp_path / "project"
    (project / "ratings").mkdir(parents=True)
    (tmp_path / "elsewhere").symlink_to(project)
    with pytest.raises(ContainmentError, match="holds the project"):
        check_output_folder(tmp_path / "elsewhere", project=project)
    with pytest.raises(ContainmentError, match="holds the project"):
        check_output_folder(project / "figures" / ".." / "..", project=project)
    with pytest.raises(ContainmentError, match="which holds inputs"):
        check_output_folder(tmp_path / "elsewhere" / "ratings" / "x", project=project, inputs=[project / "ratings"])
    assert check_output_folder(tmp_path / "results", project=project) == (tmp_path / "results").resolve()


@pytest.mark.parametrize("name", ["../x", "/etc/passwd", "a/../../x", "a//b", "./a", "", "a\\..\\b", "a\0b", 7])
def test_only_plain_names_inside_a_folder_are_accepted(tmp_path, name):
    assert plain_name(name) is None
    with pytest.raises(ContainmentError):
        contained_path(tmp_path, name)  # type: ignore[arg-type]


# ------------------------------------------------------------------ crafted manifests and listings
def _craft(folder: Path, listing: str, victims: list[Path]) -> None:
    """A listing that names files outside ``folder``, and a manifest that records their bytes."""
    folder.mkdir(parents=True, exist_ok=True)
    names = [os.path.relpath(v, folder) for v in victims[:1]] + [str(v) for v in victims[1:]]
    data = json.dumps({"files": names}).encode()
    (folder / listing).write_bytes(data)
    entries = {listing: {"sha256": _sha(data)},
               **{n: {"sha256": _sha(v.read_bytes())} for n, v in zip(names, victims, strict=True)}}
    (folder / MANIFEST).write_text(json.dumps({"written_by": "hlstudy", "files": entries}))


def _victims(tmp_path: Path) -> list[Path]:
    victims = [tmp_path / "victim" / "notes.txt", tmp_path / "victim" / "thesis.tex"]
    for v in victims:
        v.parent.mkdir(exist_ok=True)
        v.write_text(f"the user's {v.name}")
    return victims


def test_a_crafted_stimulus_listing_cannot_delete_files_outside_its_folder(tmp_path, dataset_dir, capsys):
    trajectories = tmp_path / "two"
    trajectories.mkdir()
    for name in ("RL_L_Uppercase.csv", "RL_I_Lowercase.csv"):
        shutil.copy(dataset_dir / "generated" / name, trajectories / name)
    victims = _victims(tmp_path)
    out = tmp_path / "shared" / "stimuli"
    _craft(out, "stimuli.json", victims)
    assert main(["--root", str(SHIPPED), "stimuli", "--from", str(trajectories), "--out", str(out), "--size", "60",
                 "--fps", "5"]) == 0
    assert all(v.read_text() == f"the user's {v.name}" for v in victims)
    assert "removed" not in capsys.readouterr().out
    assert sorted(json.loads((out / "stimuli.json").read_text())["files"]) == sorted(
        ["I_Lowercase.gif", "L_Uppercase.gif", "legend.png", "practice-1.gif", "practice-2.gif", "stimuli.json"])


def test_a_crafted_experiment_listing_cannot_delete_files_outside_its_folder(tmp_path, dataset_dir, capsys):
    trajectories = tmp_path / "two"
    trajectories.mkdir()
    shutil.copy(dataset_dir / "generated" / "RL_L_Uppercase.csv", trajectories / "RL_L_Uppercase.csv")
    assert main(["--root", str(SHIPPED), "stimuli", "--from", str(trajectories), "--out", str(tmp_path / "stim"),
                 "--size", "60", "--fps", "5"]) == 0
    victims = _victims(tmp_path)
    out = tmp_path / "shared" / "experiment"
    _craft(out, "experiment.json", victims)
    assert main(["--root", str(SHIPPED), "experiment", "build", "--stimuli", str(tmp_path / "stim"), "--out",
                 str(out), "--practice", "0"]) == 0
    assert all(v.read_text() == f"the user's {v.name}" for v in victims)
    assert "removed" not in capsys.readouterr().out


def test_a_manifest_entry_outside_the_folder_is_never_removed(tmp_path):
    victims = _victims(tmp_path)
    out = tmp_path / "out"
    _craft(out, "listing.json", victims)
    folder = OutputFolder(out)
    assert not folder.remove(os.path.relpath(victims[0], out)) and not folder.remove(str(victims[1]))
    assert all(v.exists() for v in victims)


# ------------------------------------------------------------------ links
def test_a_link_at_the_report_lock_is_refused_and_its_target_untouched(tmp_path, capsys):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    (tmp_path / ".figures.hlstudy-report.lock").symlink_to(victim)
    assert main(["--root", str(SHIPPED), "report", "--out", str(tmp_path / "figures")]) == 2
    err = capsys.readouterr().err
    assert "is a symbolic link" in err and err.count("\n") == 1
    assert victim.read_text() == "precious" and not (tmp_path / "figures").exists()


def _write_into(name: str):
    def run(ctx):
        return StepOutput([ctx.folder.write_text(name, "output\n")])

    return Step("writer", "writes one file", run, lambda ctx: [name])


def test_a_linked_folder_inside_the_output_folder_is_not_written_through(tmp_path, capsys):
    out = tmp_path / "figures"
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out.mkdir()
    (out / "tables").symlink_to(elsewhere, target_is_directory=True)
    assert run_report(ProjectPaths.at(REPO), out, steps=(_write_into("tables/t.csv"),), argv=["test"]) == 1
    err = capsys.readouterr().err
    assert "FAILED writer" in err and "is a symbolic link" in err and "a bug" not in err
    assert list(elsewhere.iterdir()) == [] and (out / "tables").is_symlink()


def test_a_link_planted_at_an_output_is_neither_followed_nor_replaced(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    out = tmp_path / "out"
    out.mkdir()
    (out / "table.csv").symlink_to(victim)
    for overwrite in (False, True):
        with pytest.raises(ContainmentError, match="table.csv is a symbolic link"):
            OutputFolder(out, overwrite=overwrite).write_text("table.csv", "a,b\n")
    assert victim.read_text() == "precious" and (out / "table.csv").is_symlink()


# ------------------------------------------------------------------ a killed report
def _children(pid: int) -> list[int]:
    found = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout.split()
    return [int(p) for p in found]


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as handle:
            return handle.read().split(") ")[1][0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the kernel's parent-death signal is Linux's")
def test_a_report_killed_with_sigkill_leaves_no_worker_and_no_lock_behind(tmp_path):
    out = tmp_path / "figures"
    run = _start("killed", out, 0.0, mode="workers")
    _wait_for(lambda: len(_children(run.pid)) >= 2)
    workers = _children(run.pid)
    run.send_signal(signal.SIGKILL)
    _finish(run, timeout=30)
    _wait_for(lambda: not any(_alive(w) for w in workers), timeout=15)
    code, said, err = _finish(_start("after", out, 0.0))
    assert code == 0, err
    assert said.count("ended without finishing (killed?); its lock is taken over") == 1
    assert f"pid {run.pid}" in said


# A report through the command line whose one step runs two workers; in "kill" mode each
# worker ends itself with a signal (SIGKILL, or SIGINT as a Ctrl-C reaches a process group).
CLI_SCRIPT = textwrap.dedent(f"""
    import signal, sys
    from pathlib import Path
    import hlstudy.report as report
    from hlstudy.cli import main
    from hlstudy.parallel import map_in_order
    from hlstudy.report.context import Step, StepOutput

    token, out, how = sys.argv[1], sys.argv[2], sys.argv[3]

    def run(ctx):
        if how != "none":
            map_in_order(signal.raise_signal, [getattr(signal, how)] * 2, jobs=2)
        return StepOutput([ctx.folder.write_text("part.txt", token + "\\n")])

    step = Step("parts", "a file that names its run", run, lambda ctx: [token])
    original = report.run_report
    report.run_report = lambda *args, **kwargs: original(*args, **{{**kwargs, "steps": (step,)}})
    if how == "SIGINT":
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the report started with Ctrl-C ignored (nohup, &)
    sys.exit(main(["--root", {str(REPO)!r}, "report", "--out", out]))
""")


@pytest.mark.slow
@pytest.mark.parametrize("how", ["SIGKILL", "SIGINT"])
def test_a_worker_ended_by_a_signal_interrupts_the_report_and_keeps_the_old_one(tmp_path, how):
    out = tmp_path / "figures"
    code, _, err = _finish(subprocess.Popen([sys.executable, "-c", CLI_SCRIPT, "old", str(out), "none"],
                                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
    assert code == 0, err
    before = _tree(out)
    code, said, err = _finish(subprocess.Popen([sys.executable, "-c", CLI_SCRIPT, "new", str(out), how],
                                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
    assert code == 130, err
    assert err.strip().splitlines()[-1].startswith("hlstudy: interrupted (a worker process was ended by a signal)")
    assert "a bug" not in err and "internal error" not in err
    assert _tree(out) == before and (out / "part.txt").read_text() == "old\n"
    assert not _staging(tmp_path)
