"""What the commands print reads right: counts with their noun's number, each note once, progress
lines that say why they interleave (issue 40, part 5)."""

from __future__ import annotations

import re

import pandas as pd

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
