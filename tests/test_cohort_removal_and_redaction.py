"""Nothing a user loses, nothing personal let through (issue 38, parts 5 and 7).

Tried on main at 1f31052: ``--drop-personal`` left a Prolific id in provenance.json's
slider-range text and in the console summary; ``model --data`` wrote e-mail rater ids as
coefficient names; pseudonyms kept no key; an SPSS ``-99`` became a score under ``--clip``;
0-1 data under ``--raw-max 100`` were written after a warning; a wrong ``--format`` gave
advice for the wrong format; ``--json`` printed NaN; reserved names were case-sensitive and
the simulated cohort could be renamed.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import hlstudy as hl
from hlstudy.characters import CHAR_IDS
from hlstudy.cli import main
from hlstudy.paths import ProjectPaths

REPO = Path(__file__).resolve().parents[1]
SHIPPED = Path(os.environ["HLSTUDY_ROOT"])
PROLIFIC = "5f3e2a1b9c8d7e6f5a4b3c2d"


@pytest.fixture
def project(tmp_path) -> ProjectPaths:
    root = tmp_path / "project"
    (root / "questionnaires").mkdir(parents=True)
    shutil.copy(REPO / "questionnaires" / "codebook.toml", root / "questionnaires" / "codebook.toml")
    shutil.copytree(REPO / "ratings" / "simulated-paper", root / "ratings" / "simulated-paper")
    return ProjectPaths.at(root)


def _run(project: ProjectPaths, *argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["--root", str(project.root), *argv])
    return code, out.getvalue(), err.getvalue()


def _refused(result: tuple[int, str, str], *words: str) -> str:
    code, _, err = result
    assert code == 2, err
    assert err.count("\n") == 1 and "internal error" not in err, err
    for word in words:
        assert word in err, err
    return err


def _written(project: ProjectPaths) -> str:
    return "".join(p.read_text(errors="replace") for p in project.ratings.rglob("*") if p.is_file())


def _jspsych_download(folder: Path, participant: str, source: str = "url:PROLIFIC_PID") -> Path:
    rows = [{"trial_type": "html-slider-response", "trial_index": i, "participant": participant,
             "participant_source": source, "character": c, "response": 30 + i % 60, "phase": "rating",
             "slider_min": 0, "slider_max": 100} for i, c in enumerate(CHAR_IDS)]
    folder.mkdir(exist_ok=True)
    path = folder / f"hlstudy-rating_{participant}.csv"
    pd.DataFrame(rows).to_csv(path, index=False)
    return path


def _long(tmp_path: Path, values, name: str = "export.csv") -> Path:
    frame = pd.DataFrame({"rater": np.repeat(["P1", "P2"], 52), "character": list(CHAR_IDS) * 2, "value": values})
    path = tmp_path / name
    frame.to_csv(path, index=False)
    return path


# ------------------------------------------------------------------ one redaction
def test_drop_personal_leaves_no_platform_id_in_any_text_written_or_printed(project, tmp_path):
    path = _jspsych_download(tmp_path / "downloads", PROLIFIC)
    code, out, err = _run(project, "cohort", "add", str(path), "--name", "online", "--drop-personal",
                          "--declare-real", "test")
    assert code == 0, err
    assert PROLIFIC not in out + err and PROLIFIC not in _written(project)
    provenance = json.loads((project.ratings / "online" / "provenance.json").read_text())
    assert "hlstudy-rating_R001.csv row 1: slider_min/slider_max" in provenance["ratings"]["slider_range"]


def test_model_data_with_e_mail_ids_as_a_factor_is_refused_before_any_output(project, tmp_path):
    rng = np.random.default_rng(1)
    data = pd.DataFrame({"score": rng.normal(50, 10, 60), "rater": np.repeat([f"p{k}@uni.example" for k in range(6)],
                                                                             10), "g": np.tile(range(10), 6)})
    data.to_csv(tmp_path / "mine.csv", index=False)
    out = tmp_path / "tables"
    err = _refused(_run(project, "model", "--formula", "score ~ rater + (1 | g)", "--data", str(tmp_path / "mine.csv"),
                        "--out", str(out)), "column 'rater' (60 values that look like e-mail", "replace them")
    assert "@uni.example" not in err and not out.exists()


# ------------------------------------------------------------------ the pseudonym key
def test_key_out_writes_the_pseudonym_key_outside_the_project_only(project, tmp_path):
    folder = tmp_path / "downloads"
    for pid in (PROLIFIC, "6a1b2c3d4e5f60718293a4b5"):
        _jspsych_download(folder, pid)
    inside = project.root / "key.csv"
    _refused(_run(project, "cohort", "add", str(folder), "--name", "online", "--drop-personal", "--declare-real",
                  "test", "--key-out", str(inside)), "is inside the project")
    assert not inside.exists() and not (project.ratings / "online").exists()
    key = tmp_path / "secret" / "key.csv"
    key.parent.mkdir()
    code, out, err = _run(project, "cohort", "add", str(folder), "--name", "online", "--drop-personal",
                          "--declare-real", "test", "--key-out", str(key))
    assert code == 0, err and "pseudonym key: 2 ids written to" in out
    table = pd.read_csv(key, dtype=str)
    assert sorted(table["original_id"]) == sorted([PROLIFIC, "6a1b2c3d4e5f60718293a4b5"])
    assert sorted(table["pseudonym"]) == ["R001", "R002"] and oct(key.stat().st_mode & 0o777) == "0o600"
    assert set(hl.load_ratings(["online"], project=project)["rater"]) == {"R001", "R002"}
    _refused(_run(project, "cohort", "add", str(folder), "--name", "online-2", "--drop-personal", "--declare-real",
                  "test", "--key-out", str(key), "--allow-duplicate"), "exists: hlstudy writes the key to a new file")


# ------------------------------------------------------------------ values outside the range
def test_a_missing_value_code_is_refused_even_with_clip_until_declared(project, tmp_path):
    values = np.r_[np.full(103, 55.0), -99.0]
    path = _long(tmp_path, values)
    for extra in ((), ("--clip",)):
        _refused(_run(project, "cohort", "add", str(path), "--name", "spss", "--raw-min", "0", "--raw-max", "100",
                      *extra), "first -99", "--missing-codes -99", "row 104")
    assert not (project.ratings / "spss").exists()
    code, out, err = _run(project, "cohort", "add", str(path), "--name", "spss", "--raw-min", "0", "--raw-max", "100",
                          "--missing-codes", "-99,999")
    assert code == 0, err
    assert "missing-value codes -99, 999 (--missing-codes): 1 cell read as missing ratings" in out
    assert len(hl.load_ratings(["spss"], project=project)) == 103


def test_fractions_under_a_0_100_range_are_refused_unless_confirmed(project, tmp_path):
    path = _long(tmp_path, np.linspace(0.05, 0.95, 104).round(3))
    _refused(_run(project, "cohort", "add", str(path), "--name", "fractions", "--raw-min", "0", "--raw-max", "100"),
             "every value lies within [0, 1]", "--raw-min 0 --raw-max 1", "--confirm-range")
    assert not (project.ratings / "fractions").exists()
    code, _, err = _run(project, "cohort", "add", str(path), "--name", "fractions", "--raw-min", "0", "--raw-max",
                        "100", "--confirm-range")
    assert code == 0, err


def test_a_wrong_format_names_the_format_the_file_looks_like(project, tmp_path):
    folder = REPO / "tests" / "fixtures" / "exports" / "jspsych"
    _refused(_run(project, "cohort", "add", str(folder), "--name", "x", "--format", "long", "--raw-min", "0",
                  "--raw-max", "1"), "this looks like jsPsych data, not --format long: use --format jspsych")


# ------------------------------------------------------------------ the small ones
def test_reserved_names_are_reserved_in_any_case_and_the_simulated_cohort_keeps_its_name(project, tmp_path):
    path = _long(tmp_path, np.full(104, 0.5))
    _refused(_run(project, "cohort", "add", str(path), "--name", "Simulated-Paper", "--raw-min", "0", "--raw-max",
                  "1"), "reserved")
    _refused(_run(project, "cohort", "rename", "simulated-paper", "mine"), "keeps its name")
    assert (project.ratings / "simulated-paper").is_dir()


def test_model_error_is_exported():
    assert hl.ModelError is hl.models.ModelError and issubclass(hl.ModelError, hl.HlstudyError)


def test_json_output_is_strict_json_without_nan(project, tmp_path):
    frame = pd.DataFrame({"score": [1.0, 2, 3, 4, 5, 6, 7, 8], "g": list("aabbccdd"), "x": [1.0] * 8})
    frame.to_csv(tmp_path / "d.csv", index=False)
    code, out, err = _run(project, "model", "--formula", "score ~ x + (1 | g)", "--data", str(tmp_path / "d.csv"),
                          "--json")
    assert code == 0, err
    json.loads(out, parse_constant=lambda name: pytest.fail(f"{name} in --json output"))


def _dead_pid() -> int:
    import subprocess
    import sys

    process = subprocess.Popen([sys.executable, "-c", "pass"])
    process.wait()
    return process.pid


def test_trash_a_killed_command_left_is_cleaned_by_remove_and_by_the_report(project, tmp_path, dataset_dir):
    from hlstudy.report import run_report
    from hlstudy.report.context import Step, StepOutput

    for k in range(2):
        trash = project.ratings / f".hlstudy-trash-lab-{_dead_pid()}-{k:08x}"
        trash.mkdir()
        (trash / "ratings.csv").write_text("rater,char_id\n")
    path = _long(tmp_path, np.full(104, 0.5))
    assert _run(project, "cohort", "add", str(path), "--name", "lab", "--raw-min", "0", "--raw-max", "1")[0] == 0
    assert _run(project, "cohort", "remove", "lab", "--yes")[0] == 0
    assert not [p for p in project.ratings.iterdir() if p.name.startswith(".hlstudy-trash-")]
    (project.ratings / f".hlstudy-trash-lab-{_dead_pid()}-00000009").mkdir()
    step = Step("one", "one file", lambda ctx: StepOutput([ctx.folder.write_text("a.txt", "a\n")]), lambda ctx: [])
    assert run_report(ProjectPaths.at(project.root, dataset_dir), tmp_path / "figures", steps=(step,),
                      argv=["hlstudy", "report"]) == 0
    assert not [p for p in project.ratings.iterdir() if p.name.startswith(".hlstudy-trash-")]


def test_the_report_records_its_command_line_quoted_and_without_personal_values(project, tmp_path, dataset_dir):
    from hlstudy.report import run_report
    from hlstudy.report.context import Step, StepOutput

    step = Step("one", "one file", lambda ctx: StepOutput([ctx.folder.write_text("a.txt", "a\n")]), lambda ctx: [])
    argv = ["hlstudy", "report", "--out", str(tmp_path / "ann.smith@example.org" / "fig`touch x`"), "--lab",
            "<img src=x onerror=alert(1)>"]
    assert run_report(ProjectPaths.at(project.root, dataset_dir), tmp_path / "figures", steps=(step,), argv=argv) == 0
    markdown = (tmp_path / "figures" / "report.md").read_text()
    html = (tmp_path / "figures" / "report.html").read_text()
    line = next(text for text in markdown.splitlines() if text.startswith("Command:"))
    assert "ann.smith" not in markdown + html and "[removed]" in line
    assert "<img" not in markdown + html and "&lt;img src=x onerror=alert(1)&gt;" in line
    assert "'" in line and not line.startswith("Command: `")  # quoted words; a backtick ends no code span
