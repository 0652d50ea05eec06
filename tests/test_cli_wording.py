"""What the commands print reads right: counts with their noun's number, each note once, progress
lines that say why they interleave (issue 40, part 5)."""

from __future__ import annotations

import re

import pandas as pd

from conftest import wording_slips
from hlstudy.cli import main
from hlstudy.cohorts.manage import CohortChange
from hlstudy.display import counted

#: A count of one with a plural noun: "1 files", "1 raters".
ONE_PLURAL = re.compile(r"(?<![\d.,])1 (files|raters|ratings|characters|rows|steps|cells|answers)\b")


def test_a_count_of_one_takes_the_singular_everywhere_it_is_printed():
    assert counted(1, "file") == "1 file" and counted(0, "file") == "0 files"
    change = CohortChange("removed", "lab-x", "", False, 1, 1, ("ratings.csv",), "")
    text = change.summary()
    assert "1 rater, 1 rating; file ratings.csv" in text and not ONE_PLURAL.search(text)


def test_a_formula_model_prints_each_note_once(tmp_path, capsys):
    data = tmp_path / "d.csv"
    pd.DataFrame({"y": [1.0, 2, 3, 4, 5, 6, 7, 8.5], "g": list("aabbccdd"),
                  "x": [0.0, 1, 0, 1, 0, 1, 0, None]}).to_csv(data, index=False)
    assert main(["model", "--formula", "y ~ x + (1 | g)", "--data", str(data)]) == 0
    out, err = capsys.readouterr()
    note = "1 observation(s) deleted due to missingness"
    assert (out + err).count(note) == 1
    assert not re.search(r"\d(note|Note):", out + err)   # never glued to a number
    assert not ONE_PLURAL.search(out + err)


# -- every command, read for slips ------------------------------------------------------------------

def test_the_slip_finder_finds_each_kind_of_slip():
    assert wording_slips("kept 1 files; 0 rater; 3 value(s) outside; 0.55note: x\nnote: a\nnote: a") == [
        "1 files", "0 rater", "value(s)", "5note:", "twice: note: a"]
    assert wording_slips("1 file, 2 files, 1,092 ratings, 52 characters, 1 analysis, 6 observation(s) deleted due to "
                  "missingness, 1 rater's, 2-step, 3 cohort-level") == []


def _help_texts() -> list[str]:
    import argparse

    from hlstudy.cli.main import build_parser

    texts = []

    def walk(parser: argparse.ArgumentParser) -> None:
        texts.append(parser.format_help())
        for action in parser._actions:  # argparse keeps its subcommands only there
            if isinstance(action, argparse._SubParsersAction):
                for sub in action.choices.values():
                    walk(sub)

    walk(build_parser())
    return texts


def test_no_command_s_help_has_a_slip():
    texts = _help_texts()
    assert len(texts) > 20
    assert [s for t in texts for s in wording_slips(t)] == []


def _one_rater_export(path):
    from hlstudy.characters import CHAR_IDS

    pd.DataFrame({"participant": "L01", "character": CHAR_IDS[:51], "rating": 55.5}).to_csv(path, index=False)
    return path


def test_every_command_s_output_reads_right(tmp_path, capsys, dataset_dir):
    """The commands a user runs on a project, each output read for slips: counts of one, counts of
    none, a rater short of trials, a removed and restored cohort, a missing value, a refused input."""
    from conftest import copy_shipped

    root = copy_shipped(tmp_path / "project")
    (root / "demonstrations").symlink_to(dataset_dir.resolve(), target_is_directory=True)
    data = tmp_path / "d.csv"
    pd.DataFrame({"y": [1.0, 2, 3, 4, 5, 6, 7, 8.5], "g": list("aabbccdd"),
                  "x": [0.0, 1, 0, 1, 0, 1, 0, None]}).to_csv(data, index=False)
    export = _one_rater_export(tmp_path / "one.csv")
    base = ["--root", str(root)]
    runs = [(["data", "verify"], 0), (["data", "quirks"], 0), (["tables"], 0), (["cohort", "list"], 0),
            (["ratings", "describe"], 0), (["model"], 0), (["model", "--formula", "y ~ x + (1 | g)", "--data",
                                                           str(data)], 0),
            (["model", "--family", "ordbeta", "--formula", "score ~ case + (1 | rater) + (1 | character)"], 0),
            (["likert"], 0), (["figure", "--list"], 0), (["experiment", "consent"], 0),
            (["cohort", "add", str(export), "--name", "one-rater", "--raw-min", "0", "--raw-max", "100",
              "--simulated"], 0),
            (["cohort", "add", str(export), "--name", "again", "--raw-min", "0", "--raw-max", "100",
              "--simulated"], 2),
            (["cohort", "rename", "one-rater", "single"], 0), (["cohort", "remove", "single", "--yes"], 0),
            (["cohort", "restore", "single"], 0), (["cohort", "remove", "nothing-here", "--yes"], 2),
            (["ratings", "describe", "--cohort", "single"], 0)]
    slips = {}
    for argv, status in runs:
        assert main(base + argv) == status, argv
        out, err = capsys.readouterr()
        assert out + err, argv
        if wording_slips(out + err):
            slips[" ".join(argv)] = wording_slips(out + err)
    assert slips == {}
