"""Personal data and hostile files (issue 22): each case a way a participant's identity or a
crafted file got through before, and what happens now."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hlstudy.characters import CHAR_IDS
from hlstudy.cli import main
from hlstudy.cohorts.folders import CohortError, load_cohort
from hlstudy.cohorts.formats import ReadOptions, read_export
from hlstudy.cohorts.formats.text import ReadLimits
from hlstudy.cohorts.intake import Metadata, PersonalDataError, add_cohort
from hlstudy.cohorts.personal import personal_kind_of_name, redact_name, scan_file_name
from hlstudy.cohorts.questionnaires import read_codebook
from hlstudy.errors import InputFileError
from hlstudy.paths import ProjectPaths

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def project(tmp_path) -> ProjectPaths:
    (tmp_path / "questionnaires").mkdir()
    shutil.copy(REPO / "questionnaires" / "codebook.toml", tmp_path / "questionnaires" / "codebook.toml")
    return ProjectPaths.at(tmp_path)


def _long(raters=("P1", "P2"), n_chars=52) -> pd.DataFrame:
    rng = np.random.default_rng(3)
    chars = list(CHAR_IDS[:n_chars])
    return pd.DataFrame({"rater": np.repeat(list(raters), len(chars)), "character": chars * len(raters),
                         "value": rng.integers(0, 101, len(raters) * len(chars))})


def _written(project: ProjectPaths) -> str:
    return "".join(p.read_text(errors="replace") for p in project.ratings.rglob("*") if p.is_file())


# ---------------------------------------------------------------- file and folder names
@pytest.mark.parametrize("name, personal", [
    ("ratings_ann.smith@example.org.csv", ("ann.smith", "example.org")),
    ("John_Smith_+44 117 496 0123.csv", ("John", "Smith", "496 0123")),
])
def test_a_personal_file_name_is_refused_then_left_out_of_provenance(project, tmp_path, name, personal):
    source = tmp_path / name
    _long().to_csv(source, index=False)
    with pytest.raises(PersonalDataError, match="file name|the name of file") as info:
        add_cohort(project, source, "lab", 0, 100)
    assert not any(p in str(info.value) for p in personal)  # the message never shows it either
    add_cohort(project, source, "lab", 0, 100, drop_personal=True)
    provenance = (project.ratings / "lab" / "provenance.json").read_text()
    assert not any(p in provenance for p in personal), provenance
    assert "[removed].csv" in provenance


def test_the_experiments_own_download_named_after_an_e_mail_keeps_no_trace_of_it(project, tmp_path):
    """The experiment writes ``@`` as ``_`` in the file name: the pseudonym replaces both forms."""
    who = "ann.smith@example.org"
    folder = tmp_path / "downloads"
    folder.mkdir()
    rows = [{"trial_type": "html-slider-response", "trial_index": i, "participant": who,
             "participant_source": "url:participant", "character": c, "response": 50, "phase": "rating"}
            for i, c in enumerate(CHAR_IDS)]
    pd.DataFrame(rows).to_csv(folder / f"hlstudy-rating_{re.sub(r'[^A-Za-z0-9._-]', '_', who)}.csv", index=False)
    add_cohort(project, folder, "lab", 0, 100, drop_personal=True, declare_real="test")
    written = _written(project)
    assert "ann.smith" not in written and "example" not in written
    assert redact_name("hlstudy-rating_ann.smith_example.org.csv", {who: "R001"}) == "hlstudy-rating_R001.csv"


def test_ordinary_file_names_are_not_personal():
    for name in ("export.csv", "Ratings_Final.csv", "P01_rating_2025-03-01_10h02.02.123.csv",
                 "hlstudy-rating_lab-b_07.csv", "qualtrics_legacy.tsv"):
        assert scan_file_name(name) == [], name


# ---------------------------------------------------------------- names as ids, column names
def test_names_used_as_rater_ids_are_refused_then_pseudonymised(project, tmp_path):
    source = tmp_path / "export.csv"
    _long(("John Smith", "Maria Garcia")).to_csv(source, index=False)
    with pytest.raises(PersonalDataError, match="name"):
        add_cohort(project, source, "lab", 0, 100)
    add_cohort(project, source, "lab", 0, 100, drop_personal=True)
    written = _written(project)
    assert "Smith" not in written and "Garcia" not in written
    assert sorted(load_cohort(project.ratings / "lab").ratings["rater"].unique()) == ["R001", "R002"]


@pytest.mark.parametrize("column", ["achternaam", "voornaam", "geboortedatum", "telefoonnummer", "sobrenome",
                                    "data de nascimento", "endereço", "celular", "Anschrift", "born", "Date born",
                                    "e-mailadres", "woonplaats", "cellulare", "fecha de nacimiento"])
def test_personal_column_names_in_more_languages(column):
    assert personal_kind_of_name(column) is not None


# ---------------------------------------------------------------- the shipped cohort, git
def test_the_simulated_cohorts_name_is_reserved(project, tmp_path):
    source = tmp_path / "export.csv"
    _long().to_csv(source, index=False)
    with pytest.raises(CohortError, match="reserved"):
        add_cohort(project, source, "simulated-paper", 0, 100, replace=True)
    assert not (project.ratings / "simulated-paper").exists()


def test_real_ratings_are_never_written_where_git_tracks_files(project, tmp_path):
    if shutil.which("git") is None:
        pytest.skip("no git")
    root = project.root
    tracked = root / "ratings" / "lab-x"
    tracked.mkdir(parents=True)
    (tracked / "notes.txt").write_text("tracked\n")
    env = {"GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t", "GIT_COMMITTER_EMAIL": "t@t",
           "HOME": str(tmp_path), "PATH": "/usr/bin:/bin"}
    for command in (["init", "-q"], ["add", "ratings"], ["commit", "-qm", "x"]):
        subprocess.run(["git", "-C", str(root), *command], check=True, env=env, capture_output=True)
    source = tmp_path / "export.csv"
    _long().to_csv(source, index=False)
    with pytest.raises(CohortError, match="git tracks 1 file"):
        add_cohort(project, source, "lab-x", 0, 100, replace=True)
    add_cohort(project, source, "lab-y", 0, 100)  # a new folder: ignored by its own .gitignore
    listed = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=all"],
                            capture_output=True, text=True, env=env).stdout
    assert "lab-y/ratings.csv" not in listed


# ---------------------------------------------------------------- ids from a platform's URL
def test_ids_the_experiment_took_from_a_platforms_url_are_personal(project, tmp_path):
    folder = tmp_path / "downloads"
    folder.mkdir()
    for k, sona in enumerate(("12345", "67890")):
        rows = [{"trial_type": "html-slider-response", "trial_index": i, "participant": sona,
                 "participant_source": "url:SONA_ID", "character": c, "response": 40 + k, "phase": "rating"}
                for i, c in enumerate(CHAR_IDS)]
        pd.DataFrame(rows).to_csv(folder / f"hlstudy-rating_{sona}.csv", index=False)
    with pytest.raises(PersonalDataError, match="participant_source url:SONA_ID"):
        add_cohort(project, folder, "sona", 0, 100)
    add_cohort(project, folder, "sona", 0, 100, drop_personal=True, declare_real="test")
    written = _written(project)
    assert "12345" not in written and "67890" not in written


# ---------------------------------------------------------------- limits on readers
def _xlsx(path: Path, frame: pd.DataFrame, dimension: str | None = None, padding: int = 0, tail: bytes = b"") -> Path:
    plain = path.with_suffix(".plain.xlsx")
    frame.to_excel(plain, index=False)
    with zipfile.ZipFile(plain) as source, zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as target:
        for item in source.infolist():
            data = source.read(item.filename)
            if item.filename == "xl/worksheets/sheet1.xml":
                if dimension:
                    data = re.sub(rb'<dimension ref="[^"]+"/>', f'<dimension ref="{dimension}"/>'.encode(), data)
                data = data.replace(b"<sheetData>", b"<sheetData>" + b" " * padding)
                data = data.replace(b"</sheetData>", tail + b"</sheetData>")
            target.writestr(item, data)
    plain.unlink()
    return path


def test_an_xlsx_whose_used_range_reaches_xfd1048576_is_read_in_a_moment(project, tmp_path):
    """Excel grows the used range by itself: the cells that are there are read, not 17 billion."""
    path = _xlsx(tmp_path / "grown.xlsx", _long(), dimension="A1:XFD1048576")
    started = time.perf_counter()
    export = read_export(path)
    assert len(export.ratings) == 104 and time.perf_counter() - started < 30


@pytest.mark.slow
def test_an_xlsx_with_one_real_cell_at_xfd1048576_is_read_sparsely(tmp_path, capsys):
    """Issue 38: a 7 KB file with one cell at XFD1048576 was padded to 1,048,576 x 16,384 cells
    (MemoryError after 52 s under 4 GB)."""
    far = b'<row r="1048576"><c r="XFD1048576" t="inlineStr"><is><t>x</t></is></c></row>'
    path = _xlsx(tmp_path / "far.xlsx", _long(), tail=far)
    assert path.stat().st_size < 10_000
    started = time.perf_counter()
    argv = ["--root", str(tmp_path), "cohort", "add", str(path), "--name", "far", "--raw-min", "0", "--raw-max", "100"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "is 16,384 columns wide (row 1048576 has a value in column XFD)" in err and "--max-columns" in err
    assert time.perf_counter() - started < 10
    # with the limit raised the sheet is read sparsely, and the stray cell is named by its row
    assert main([*argv, "--max-columns", "20000"]) == 2
    assert "row 105 (line 1048576)" in capsys.readouterr().err


def test_an_xlsx_that_unpacks_to_more_than_the_limit_is_refused_naming_it(tmp_path):
    path = _xlsx(tmp_path / "bomb.xlsx", _long(), padding=3 * 2**20)
    assert path.stat().st_size < 200_000
    with pytest.raises(InputFileError, match=r"unpacked, the workbook is 3\.\d MB, over the limit of 1 MB"):
        read_export(path, ReadOptions(limits=ReadLimits(max_bytes=2**20)))
    with pytest.raises(InputFileError, match="more than 50 cells"):
        read_export(path, ReadOptions(limits=ReadLimits(max_cells=50)))
    assert len(read_export(path).ratings) == 104  # within the default limits


def test_deep_json_and_a_huge_number_are_user_errors(project, tmp_path, capsys):
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 50_000 + "]" * 50_000)
    huge = tmp_path / "huge.json"
    huge.write_text('[{"trial_type": "x", "trial_index": 0, "rt": ' + "9" * 5000 + "}]")
    for path, message in ((deep, "nested 50000 levels deep, over the limit of 64"),
                          (huge, "a number of 5000 characters, over the limit of 100")):
        assert main(["--root", str(project.root), "cohort", "add", str(path), "--format", "jspsych", "--name", "x",
                     "--raw-min", "0", "--raw-max", "100"]) == 2
        err = capsys.readouterr().err
        assert message in err and "internal error" not in err and err.count("\n") == 1


def test_a_file_over_the_size_limit_is_refused_with_the_option_that_raises_it(project, tmp_path, capsys):
    source = tmp_path / "export.csv"
    _long(tuple(f"P{i}" for i in range(400))).to_csv(source, index=False)
    argv = ["--root", str(project.root), "cohort", "add", str(source), "--name", "big", "--raw-min", "0",
            "--raw-max", "100"]
    assert main([*argv, "--max-mb", "0"]) == 2
    assert "--max-mb" in capsys.readouterr().err
    assert main(argv) == 0


# ---------------------------------------------------------------- the codebook
@pytest.mark.parametrize("change, key", [
    (('reversed = false', 'reversed = "false"'), "items.q_position.reversed"),
    (('[items.q_position]', 'items = 5\n[x]'), "unknown top-level key"),
    (('scale = [1, 5]', 'scale = [1, inf]'), "items.q_position.scale"),
    (('scale = [1, 5]', 'scale = [1.5, 5]'), "items.q_position.scale"),
    (('label = "Geometric positioning"', 'label = 3'), "items.q_position.label"),
    (('reversed = false', 'reverse = true'), "items.q_position.reverse: unknown key"),
])
def test_the_codebook_is_checked_against_its_schema(tmp_path, change, key):
    text = (REPO / "questionnaires" / "codebook.toml").read_text().replace(*change, 1)
    path = tmp_path / "codebook.toml"
    path.write_text(text)
    with pytest.raises(InputFileError, match=re.escape(key)):
        read_codebook(path)


def test_items_given_as_a_number_is_an_error_naming_the_key(tmp_path):
    path = tmp_path / "codebook.toml"
    path.write_text("items = 5\n")
    with pytest.raises(InputFileError, match="items must be a table"):
        read_codebook(path)


# ---------------------------------------------------------------- answers against the codebook
def _with_demographics(tmp_path: Path, age: str, gender: str) -> tuple[Path, Path]:
    source = tmp_path / "export.csv"
    _long().to_csv(source, index=False)
    answers = tmp_path / "answers.csv"
    pd.DataFrame({"rater": ["P1", "P2"], "age": [age, "30"], "gender": [gender, "female"]}).to_csv(answers,
                                                                                                 index=False)
    return source, answers


@pytest.mark.parametrize("age, gender, message", [("500", "Female", "outside the codebook's range 16-120"),
                                                  ("-3", "Female", "outside the codebook's range"),
                                                  ("30", "robot", "none of the codebook's options")])
def test_demographic_answers_are_checked_against_the_codebook(project, tmp_path, age, gender, message):
    source, answers = _with_demographics(tmp_path, age, gender)
    with pytest.raises(InputFileError, match=message):
        add_cohort(project, source, "lab", 0, 100, questionnaire=answers)
    report = add_cohort(project, source, "lab", 0, 100, questionnaire=answers, invalid_answers="missing")
    assert any("1 questionnaire answer outside" in w for w in report.warnings)
    stored = pd.read_csv(project.ratings / "lab" / "questionnaire.csv").set_index("rater")
    assert stored.loc["P2", "age"] == 30 and stored.loc["P2", "gender"] == "female"
    assert pd.isna(stored.loc["P1", "age"]) or pd.isna(stored.loc["P1", "gender"])


# ---------------------------------------------------------------- escaping by format
def test_a_raters_text_and_lab_stay_text_in_markdown_latex_and_csv(project, tmp_path):
    from hlstudy.report.document import render_markdown
    from hlstudy.tables import Table, render_latex
    from hlstudy.tables import render_markdown as table_markdown

    attack = "<img src=x onerror=alert(1)>"
    blocks = [("p", f"lab {attack}"), ("table", pd.DataFrame({"lab": [attack], "note": ["a|b"]})), ("list", [attack])]
    text = render_markdown(blocks)
    assert "<img" not in text and "&lt;img src=x onerror=alert(1)&gt;" in text and "a\\|b" in text
    table = Table("t", "Cap {x}", pd.DataFrame({"a": ["50% of {a_b} ~ x^2 & #1 $"]}),
                  pd.DataFrame({"a": ["50% of {a_b} ~ x^2 & #1 $ | <b>"]}))
    latex = render_latex(table)
    assert r"50\% of \{a\_b\} \textasciitilde{} x\textasciicircum{}2 \& \#1 \$" in latex and r"Cap \{x\}" in latex
    assert "\\| &lt;b&gt;" in table_markdown(table)


def test_cells_that_start_like_a_formula_are_written_spreadsheet_safe(project, tmp_path):
    source = tmp_path / "export.csv"
    _long(("=HYPERLINK(1)", "+R2", "@R3", "-R4")).to_csv(source, index=False)
    add_cohort(project, source, "lab", 0, 100)
    text = (project.ratings / "lab" / "ratings.csv").read_text()
    assert "\n=HYPERLINK" not in text and "\n'=HYPERLINK(1)," in text and "\n'@R3," in text and "\n'-R4," in text
    raters = sorted(load_cohort(project.ratings / "lab").ratings["rater"].unique())
    assert raters == ["+R2", "-R4", "=HYPERLINK(1)", "@R3"]  # read back as they were


def test_the_experiments_html_escapes_every_codebook_value(tmp_path):
    from hlstudy.experiment.build import demographics_form, questionnaire_pages

    text = (REPO / "questionnaires" / "codebook.toml").read_text()
    text = text.replace("[items.age]", '[items."x\\" autofocus onfocus=\\"alert(1)"]')
    text = text.replace('prompt = "Your gender"', 'prompt = "<b>Your</b> gender"')
    text = text.replace('prompt = "The geometric positioning', 'prompt = "<script>x</script> The geometric positioning')
    path = tmp_path / "codebook.toml"
    path.write_text(text)
    codebook = read_codebook(path)
    form = demographics_form(codebook)["html"]
    assert 'autofocus onfocus="alert' not in form and "&quot; autofocus" in form and "&lt;b&gt;Your" in form
    prompt = questionnaire_pages(codebook)[0]["items"][0]["prompt"]
    assert "<script>" not in prompt and prompt.startswith("&lt;script&gt;")
    html_item = path.read_text().replace('[items.gender]', '[items.gender]\nhtml = true')
    path.write_text(html_item)
    assert "<b>Your</b> gender" in demographics_form(read_codebook(path))["html"]  # the lab asked for HTML


# ---------------------------------------------------------------- user errors stay user errors
def test_a_duplicate_rating_names_rows_not_a_personal_id(project, tmp_path):
    source = tmp_path / "export.csv"
    frame = _long(("ann@example.org", "P2"))
    pd.concat([frame, frame.iloc[[3]]]).to_csv(source, index=False)
    with pytest.raises(InputFileError, match="duplicate rating: a rater rated") as info:
        add_cohort(project, source, "lab", 0, 100, drop_personal=True)
    assert "ann@" not in str(info.value)


def test_a_report_steps_os_error_is_one_line_with_the_path(tmp_path, capsys, monkeypatch, dataset_dir):
    import hlstudy.report.steps.tables as step
    from conftest import copy_shipped

    root = copy_shipped(tmp_path / "p")
    (root / "demonstrations").symlink_to(dataset_dir.resolve(), target_is_directory=True)

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device", str(root / "figures" / "table_1_demonstrations.csv"))

    monkeypatch.setattr(step, "write_tables", full)
    assert main(["--root", str(root), "report"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "table_1_demonstrations.csv: No space left on device (the disk is full" in err


def test_a_full_disk_names_the_file_being_written(tmp_path, monkeypatch):
    from hlstudy import atomic

    def full(fd, data):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(atomic.os, "fsync", lambda fd: full(fd, b""))
    with pytest.raises(OSError) as info:
        atomic.write_bytes_atomic(tmp_path / "report.md", b"x")
    assert info.value.filename == str(tmp_path / "report.md")


def test_a_personal_file_name_is_not_printed_in_an_error(project, tmp_path, capsys):
    source = tmp_path / "ratings_ann.smith@example.org.csv"
    source.write_text("not,a\nrating,file\n")
    assert main(["--root", str(project.root), "cohort", "add", str(source), "--name", "x", "--raw-min", "0",
                 "--raw-max", "100"]) == 2
    assert "ann.smith" not in capsys.readouterr().err


@pytest.mark.slow
def test_two_processes_writing_one_folder_keep_each_others_entries(tmp_path):
    code = ("import sys\nfrom hlstudy.outputs import OutputFolder\nf = OutputFolder(sys.argv[1])\n"
            "for i in range(150):\n    f.write_text(f'{sys.argv[2]}_{i}.txt', str(i))\n")
    workers = [subprocess.Popen([sys.executable, "-c", code, str(tmp_path), tag]) for tag in ("a", "b")]
    assert [w.wait(timeout=300) for w in workers] == [0, 0]
    files = json.loads((tmp_path / ".hlstudy-outputs.json").read_text())["files"]
    assert len(files) == 300


def test_metadata_with_html_is_escaped_in_the_report_table(project):
    from hlstudy.report.document import render_markdown

    lab = Metadata(lab="<script>alert(1)</script>").lab
    assert "<script>" not in render_markdown([("table", pd.DataFrame({"lab": [lab]}))])
