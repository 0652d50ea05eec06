"""The command line: help with examples, one error boundary, protected outputs, a verified
dataset, and random bad arguments that never produce a traceback."""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import copy_shipped
from hlstudy.cli import build_parser, main
from hlstudy.cli import cohort as cli_cohort

REPO = Path(__file__).resolve().parents[1]


def _subcommands(parser: argparse.ArgumentParser, prefix: str = ""):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield f"{prefix}{name}", sub
                yield from _subcommands(sub, f"{prefix}{name} ")


def test_every_subcommand_has_help_with_an_example():
    found = dict(_subcommands(build_parser()))
    expected = {"data", "data fetch", "data verify", "data quirks", "tables", "cohort", "cohort add", "cohort list",
                "simulate", "ratings", "ratings describe", "model", "features", "link", "learn", "power", "figure",
                "report"}
    assert expected <= set(found)
    for name, parser in found.items():
        text = parser.format_help()
        assert "Example: hlstudy " in text, name
        assert len(parser.description or "") > 10, name


@pytest.fixture(scope="module")
def project(tmp_path_factory, dataset_dir) -> Path:
    """A scratch project with its own copy of the dataset (commands here may replace it)."""
    root = tmp_path_factory.mktemp("cli")
    copy_shipped(root)
    shutil.copytree(dataset_dir / "human", root / "demonstrations" / "human")
    shutil.copytree(dataset_dir / "generated", root / "demonstrations" / "generated")
    return root


def _run(project: Path, *argv: str) -> int:
    return main(["--root", str(project), *argv])


# ---------------------------------------------------------------- the error boundary
def test_usage_errors_are_one_line(project, capsys):
    assert _run(project, "power", "--raters", "a,b") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "rater counts" not in err or "not a comma-separated" in err
    assert "see hlstudy power --help" in err


def test_interrupt_says_so_and_exits_130(project, capsys, monkeypatch):
    def interrupted(args, paths):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli_cohort, "list_cohorts", interrupted)
    assert _run(project, "cohort", "list") == 130
    assert "interrupted" in capsys.readouterr().err


@pytest.mark.slow
def test_an_interrupted_command_leaves_the_old_files(project, tmp_path, capsys, monkeypatch):
    import os

    assert _run(project, "tables", "--out", str(tmp_path)) == 0
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    real_replace = os.replace

    def interrupted(src, dst):  # Ctrl-C just before the first table is moved into place
        if str(dst).endswith(".csv"):
            raise KeyboardInterrupt
        return real_replace(src, dst)

    monkeypatch.setattr(os, "replace", interrupted)
    capsys.readouterr()
    assert _run(project, "tables", "--out", str(tmp_path)) == 130
    assert "interrupted" in capsys.readouterr().err
    monkeypatch.setattr(os, "replace", real_replace)
    after = {p.name: p.read_bytes() for p in tmp_path.iterdir() if not p.name.startswith(".")}
    assert after == {k: v for k, v in before.items() if not k.startswith(".")}  # whole, and no temporary files


def test_unexpected_errors_are_summarised_and_traced_only_with_debug(project, capsys, monkeypatch):
    def broken(args, paths):
        raise RuntimeError("an internal bug\nwith two lines")

    monkeypatch.setattr(cli_cohort, "list_cohorts", broken)
    assert _run(project, "cohort", "list") == 1
    err = capsys.readouterr().err
    assert err.strip() == ("hlstudy: internal error: RuntimeError: an internal bug with two lines (run with --debug "
                           "for the traceback); please report it")
    assert main(["--debug", "--root", str(project), "cohort", "list"]) == 1
    assert "Traceback (most recent call last)" in capsys.readouterr().err
    monkeypatch.setenv("HLSTUDY_DEBUG", "1")
    assert _run(project, "cohort", "list") == 1
    assert "Traceback" in capsys.readouterr().err


def test_a_closed_pipe_exits_quietly(project):
    process = subprocess.Popen([sys.executable, "-m", "hlstudy.cli", "--root", str(project), "learn", "--char",
                                "E_Uppercase", "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    process.stdout.close()  # as `| head` does once it has its lines: the next write fails
    err = process.stderr.read().decode()
    assert process.wait() == 141 and err == ""


def test_messages_show_plain_numbers(project, tmp_path, capsys):
    from hlstudy.data.demonstrations import read_demonstration_file
    from hlstudy.errors import InputFileError

    source = tmp_path / "r.csv"
    source.write_text("rater,character,value\nP1,A_Uppercase,728.0\nP1,B_Uppercase,5\n")
    assert _run(project, "cohort", "add", str(source), "--name", "x", "--raw-min", "0", "--raw-max", "100") == 2
    err = capsys.readouterr().err
    assert "first 728;" in err and "np." not in err
    demo = tmp_path / "A_Uppercase.csv"
    demo.write_text("participant,repetition,x_mm,y_mm,time,force_N\n1,1,10.0,5.0,0.0,-728.0\n")
    with pytest.raises(InputFileError) as info:
        read_demonstration_file(demo)
    assert "negative value -728 (must be >= 0)" in str(info.value) and "np." not in str(info.value)


# ---------------------------------------------------------------- outputs
@pytest.mark.parametrize("argv", [
    ["features", "--out", "ratings/simulated-paper/ratings.csv"],
    ["learn", "--char", "E_Uppercase", "--out", "questionnaires/learned"],
    ["figure", "boxplot", "--out", "demonstrations"],
    ["report", "--out", "ratings"],
    ["tables", "--out", "demonstrations/human"],
])
def test_outputs_never_go_into_the_inputs(project, capsys, argv):
    cohort = (project / "ratings" / "simulated-paper" / "ratings.csv").read_bytes()
    argv = [str(project / a) if a.startswith(("ratings", "questionnaires", "demonstrations")) else a for a in argv]
    assert _run(project, *argv) == 2
    assert "which holds inputs" in capsys.readouterr().err
    assert (project / "ratings" / "simulated-paper" / "ratings.csv").read_bytes() == cohort


@pytest.mark.slow
def test_a_file_hlstudy_did_not_write_is_never_overwritten(project, tmp_path, capsys):
    mine = tmp_path / "my_notes.csv"
    mine.write_text("my own work\n")
    assert _run(project, "tables", "--out", str(tmp_path)) == 0
    capsys.readouterr()
    (tmp_path / "table_1_demonstrations.csv").write_text("edited by hand\n")
    assert _run(project, "tables", "--out", str(tmp_path)) == 2
    assert "was not written by hlstudy (or was changed since); pass --overwrite" in capsys.readouterr().err
    assert (tmp_path / "table_1_demonstrations.csv").read_text() == "edited by hand\n"
    assert _run(project, "tables", "--out", str(tmp_path), "--overwrite") == 0
    assert _run(project, "tables", "--out", str(tmp_path)) == 0  # its own files again
    assert mine.read_text() == "my own work\n"
    assert _run(project, "features", "--out", str(mine)) == 2
    assert mine.read_text() == "my own work\n"


# ---------------------------------------------------------------- the dataset is verified first
@pytest.fixture
def damaged(project, tmp_path) -> Path:
    """A project whose dataset lost a file, gained one and has a truncated and an altered one."""
    root = tmp_path / "damaged"
    for folder in ("ratings", "questionnaires"):
        shutil.copytree(project / folder, root / folder)
    shutil.copytree(project / "demonstrations", root / "demonstrations")
    human = root / "demonstrations" / "human"
    (human / "A_Lowercase.csv").unlink()
    (human / "notes.csv").write_text("x\n")
    data = (human / "B_Uppercase.csv").read_bytes()
    (human / "B_Uppercase.csv").write_bytes(data[: len(data) // 2])
    (human / "C_Uppercase.csv").write_bytes(data.replace(b"1.", b"2.", 1))
    return root


@pytest.mark.parametrize("argv", [["tables"], ["data", "quirks"], ["features", "--human"],
                                  ["learn", "--char", "E_Uppercase", "--json"], ["figure", "demonstration"],
                                  ["link", "--json"], ["report"]])
def test_a_modified_dataset_is_refused_with_the_list(damaged, capsys, argv):
    assert _run(damaged, *argv) == 2
    err = capsys.readouterr().err
    assert "1 missing: human/A_Lowercase.csv" in err and "1 extra: human/notes.csv" in err
    assert "2 altered or truncated (checksum differs): human/B_Uppercase.csv, human/C_Uppercase.csv" in err
    assert "--allow-modified-data" in err and err.count("\n") == 1
    assert not (damaged / "figures").exists()


@pytest.mark.slow
def test_allow_modified_data_marks_every_output(damaged, capsys):
    from hlstudy.paths import ProjectPaths
    from hlstudy.report import STEPS, run_report

    (damaged / "demonstrations" / "human" / "notes.csv").unlink()  # the loaders read human/*.csv
    shutil.copy(REPO / "demonstrations" / "human" / "A_Lowercase.csv", damaged / "demonstrations" / "human")
    shutil.copy(REPO / "demonstrations" / "human" / "B_Uppercase.csv", damaged / "demonstrations" / "human")
    assert _run(damaged, "tables", "--allow-modified-data", "--json") == 0
    assert json.loads(capsys.readouterr().out)["dataset"] == "MODIFIED DATASET"
    steps = tuple(s for s in STEPS if s.name in ("tables", "ratings"))
    out = damaged / "figures"
    assert run_report(ProjectPaths.at(damaged), out, steps=steps, argv=["hlstudy", "report"],
                      allow_modified_data=True) == 0
    for path in out.iterdir():
        if path.suffix in (".csv", ".md", ".tex", ".html"):
            assert "MODIFIED DATASET" in path.read_text(), path.name
    assert "MODIFIED DATASET: the demonstration files differ" in (out / "report.md").read_text()
    assert _run(damaged, "figure", "demonstration", "--allow-modified-data", "--out", str(damaged / "fig")) == 0
    for suffix in ("pdf", "png"):
        assert b"MODIFIED DATASET" in (damaged / "fig" / f"fig3_demonstration_B_Uppercase.{suffix}").read_bytes()


# ---------------------------------------------------------------- random bad arguments
NUMBERS = ["", "nan", "inf", "-inf", "1e400", "99999999999999999999", "x", "1,2,x", "0x10"]
FILES = ["MISSING", "EMPTY", "DIR", "BINARY", ""]
OUTS = ["EMPTY", "BINARY", ""]
NAMES = ["", "x" * 300, "Z_Middle", "a_upper", "é\tß", "../../etc/passwd"]
COHORT_NAMES = ["", "x" * 300, "é\tß", "../escape", "a b"]
TEXTS = ["ann@example.org", "+44 117 496 0123"]
NUMERIC_TYPES = {"positive_int", "non_negative_int", "seed_int", "rater_count", "finite_float", "positive_float",
                 "probability", "points", "window_seconds", "rater_counts", "float", "int"}
# The required arguments of commands that have them (values that pass, so that the bad
# ones added below are met deeper than the parser).
BASE = {"cohort add": ["--name", "scratch-x", "--raw-min", "0", "--raw-max", "1"], "learn": ["--char", "E_upper"]}


def _pool(action: argparse.Action) -> list[str] | None:
    """The values that are wrong for an option (None: a flag, which takes no value)."""
    if action.nargs == 0:
        return None
    name = getattr(action.type, "__name__", "")
    if action.dest == "out":
        return ["", "DIR"] if action.metavar == "FILE" else OUTS
    if action.dest == "name":
        return COHORT_NAMES
    if action.dest in ("lab", "site", "date", "notes"):
        return TEXTS
    if name in NUMERIC_TYPES:
        return NUMBERS
    if action.metavar in ("FILE", "DIR", "SRC") or action.dest in ("source", "generated", "generated_dir"):
        return FILES
    return NAMES


def _commands() -> list[tuple[str, list[tuple[str | None, list[str] | None]]]]:
    out = []
    for name, parser in _subcommands(build_parser()):
        if any(isinstance(a, argparse._SubParsersAction) for a in parser._actions):
            continue
        slots = [(a.option_strings[-1] if a.option_strings else None, _pool(a)) for a in parser._actions
                 if not isinstance(a, argparse._HelpAction)]
        out.append((name, slots))
    return out


COMMANDS = _commands()


@st.composite
def bad_invocations(draw):
    """A command with its required arguments and one to three options of which at least one
    has a wrong value (so that no invocation starts real work)."""
    name, slots = draw(st.sampled_from(COMMANDS))
    argv = name.split()
    valued = [s for s in slots if s[1] is not None]
    if not valued:
        return argv + [draw(st.sampled_from(["--bogus", "x", "--json=1"]))]  # nothing but wrong words to give
    chosen = draw(st.lists(st.sampled_from(slots), min_size=0, max_size=2, unique_by=lambda s: str(s[0])))
    bad = draw(st.sampled_from(valued))
    chosen = [s for s in chosen if s[0] != bad[0]] + [bad]
    base = list(BASE.get(name, []))
    for option, pool in chosen:
        if option in base:  # a bad value replaces the base one
            i = base.index(option)
            del base[i:i + 2]
        value = draw(st.sampled_from(pool)) if pool is not None else None
        if option is None:
            argv.append(value)
        else:
            argv += [option] if value is None else [option, value]
    return argv + base


@pytest.fixture(scope="module")
def bad_files(tmp_path_factory) -> dict[str, str]:
    folder = tmp_path_factory.mktemp("bad")
    (folder / "empty.csv").write_text("")
    (folder / "binary.csv").write_bytes(b"\x00\x01\x02\xff" * 64)
    (folder / "dir").mkdir()
    return {"MISSING": str(folder / "missing.csv"), "EMPTY": str(folder / "empty.csv"), "DIR": str(folder / "dir"),
            "BINARY": str(folder / "binary.csv")}


@pytest.mark.slow
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(argv=bad_invocations())
def test_random_bad_arguments_never_give_a_traceback(project, bad_files, capsys, argv):
    import contextlib

    argv = [bad_files.get(a, a) for a in argv]
    with contextlib.chdir(Path(bad_files["DIR"]).parent):  # a relative path can never land in the repository
        code = _run(project, *argv)
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err, argv
    assert "internal error" not in captured.err, (argv, captured.err)
    assert code == 2, (argv, code, captured.err[-300:])
    assert len(captured.err.strip().splitlines()) >= 1


# ---------------------------------------------------------------- single commands print; files only under --out
@pytest.mark.parametrize("argv, printed", [
    (["ratings", "describe"], "Mean Likert ratings (1-5) for factors influencing human-likeness (Table III"),
    (["tables"], "Table I"),
])
def test_a_single_command_prints_its_tables_and_writes_nothing_without_out(project, capsys, argv, printed):
    figures = project / "figures"
    before = sorted(p.name for p in figures.iterdir()) if figures.is_dir() else []
    assert _run(project, *argv) == 0
    out = capsys.readouterr().out
    assert printed in out and "wrote " not in out
    assert (sorted(p.name for p in figures.iterdir()) if figures.is_dir() else []) == before


def test_with_out_the_tables_are_written_there_only(project, tmp_path, capsys):
    assert _run(project, "ratings", "describe", "--out", str(tmp_path / "mine")) == 0
    assert "wrote " in capsys.readouterr().out
    assert (tmp_path / "mine" / "questionnaire_table_III.csv").is_file()


def test_figure_asks_for_its_folder(project, capsys):
    assert _run(project, "figure", "boxplot") == 2
    err = capsys.readouterr().err
    assert "--out DIR" in err and "written by `hlstudy report` only" in err
