"""What `cohort add` checks before it writes, and the cohort commands around it: data added twice
refused (the same export, or the same ratings under other ids), remove / restore / rename in one
step, the export's own slider range against the declared one, incomplete raters named, and each
text file's delimiter, decimal mark and encoding detected and said."""

from __future__ import annotations

import io
import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hlstudy.characters import CHAR_IDS
from hlstudy.cli import main
from hlstudy.cohorts.duplicates import DuplicateCohortError
from hlstudy.cohorts.folders import PENDING_META, CohortError, cohort_names, load_cohort, read_cohort_meta
from hlstudy.cohorts.intake import add_cohort
from hlstudy.cohorts.manage import remove_cohort, rename_cohort
from hlstudy.cohorts.study import load_ratings
from hlstudy.errors import InputFileError
from hlstudy.paths import ProjectPaths

REPO = Path(__file__).resolve().parents[1]


def jspsych_csv(who: str, n: int, seed: int = 3, delimiter: str = ",", slider_max: int = 100,
                decimal: str = ".") -> str:
    """One participant's jsPsych CSV as hlstudy's experiment saves it (slider_min/slider_max recorded)."""
    rng = np.random.default_rng(seed)
    rows = []
    for k, char in enumerate(CHAR_IDS[:n]):
        value = round(float(rng.uniform(0, slider_max)), 1)
        rows.append({"rt": 2500 + k, "stimulus": f'<img src="stimuli/RL_{char}.gif">',
                     "response": str(value).replace(".", decimal), "trial_type": "html-slider-response",
                     "trial_index": k + 1, "phase": "main", "character": char, "participant": who,
                     "slider_min": 0, "slider_max": slider_max})
    return pd.DataFrame(rows).to_csv(index=False, sep=delimiter)


def jspsych_folder(folder: Path, trials: dict[str, int], **options) -> Path:
    """A folder of per-participant jsPsych files (what the experiment's data folder holds)."""
    folder.mkdir(parents=True, exist_ok=True)
    for k, (who, n) in enumerate(trials.items()):
        (folder / f"{who}.csv").write_text(jspsych_csv(who, n, seed=3 + k, **options))
    return folder


@pytest.fixture
def project(tmp_path):
    (tmp_path / "p" / "questionnaires").mkdir(parents=True)
    shutil.copy(REPO / "questionnaires" / "codebook.toml", tmp_path / "p" / "questionnaires" / "codebook.toml")
    return ProjectPaths.at(tmp_path / "p")


@pytest.fixture
def export(tmp_path):
    return jspsych_folder(tmp_path / "lab-c-2027", {"P01": 52, "P02": 52})


# ---------------------------------------------------------------- duplicates
def test_the_same_export_under_a_mistyped_name_is_refused(project, export):
    add_cohort(project, export, "lab-c-2027")
    with pytest.raises(DuplicateCohortError, match=r"cohort 'lab-c-2027' already holds the same export .*"
                                                   r"identical ratings for 2 of 2 raters"):
        add_cohort(project, export, "lab-c-2072")
    assert "lab-c-2072" not in cohort_names(project)
    ratings = load_ratings(["lab-c-2027"], project=project)
    assert ratings.groupby("char_id", observed=True).size().eq(2).all()


def test_the_same_ratings_re_exported_with_other_ids_are_refused(project, export, tmp_path):
    add_cohort(project, export, "lab-c-2027")
    again = tmp_path / "re-export"
    again.mkdir()
    for old, new in (("P01", "subject-1"), ("P02", "subject-2")):
        frame = pd.read_csv(export / f"{old}.csv").assign(participant=new)
        frame.to_csv(again / f"{new}.csv", index=False)
    with pytest.raises(DuplicateCohortError, match=r"subject-1 = P01, subject-2 = P02"):
        add_cohort(project, again, "lab-c-bis")


def test_allow_duplicate_adds_and_says_so(project, export):
    add_cohort(project, export, "lab-c-2027")
    report = add_cohort(project, export, "lab-c-reanalysis", allow_duplicate=True)
    assert any("added anyway (--allow-duplicate)" in w for w in report.warnings)
    provenance = json.loads((project.ratings / "lab-c-reanalysis" / "provenance.json").read_text())
    assert provenance["duplicates_allowed"] == ["lab-c-2027"]


def test_cli_refuses_a_duplicate_in_one_line(project, export, capsys):
    assert main(["--root", str(project.root), "cohort", "add", str(export), "--name", "lab-c-2027"]) == 0
    capsys.readouterr()
    code = main(["--root", str(project.root), "cohort", "add", str(export), "--name", "lab-c-2072"])
    err = capsys.readouterr().err
    assert code == 2 and "already holds the same export" in err and "Traceback" not in err
    assert "--allow-duplicate" in err and "cohort remove" in err


# ---------------------------------------------------------------- remove and rename
def test_remove_keeps_a_copy_that_restore_brings_back(project, export, capsys, monkeypatch):
    """Issue 38: `cohort remove` deleted real, git-ignored ratings at once, with no question
    and no way back."""
    add_cohort(project, export, "lab-c-2072")
    before = (project.ratings / "lab-c-2072" / "ratings.csv").read_bytes()
    monkeypatch.setattr("sys.stdin.isatty", lambda: False)
    assert main(["--root", str(project.root), "cohort", "remove", "lab-c-2072"]) == 2  # a script must say --yes
    err = capsys.readouterr().err
    assert "pass --yes" in err and "(real, 2 raters, 104 ratings" in err and (project.ratings / "lab-c-2072").exists()
    assert main(["--root", str(project.root), "cohort", "remove", "lab-c-2072", "--yes"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("removed cohort 'lab-c-2072' (real): 2 raters, 104 ratings; files ")
    assert "(undo: `hlstudy cohort restore lab-c-2072`)" in out
    assert not (project.ratings / "lab-c-2072").exists() and "lab-c-2072" not in cohort_names(project)
    assert not [p for p in project.ratings.iterdir() if p.name.startswith(".hlstudy-")]
    assert main(["--root", str(project.root), "cohort", "list"]) == 0
    assert "restorable with `hlstudy cohort restore NAME`: lab-c-2072-" in capsys.readouterr().out
    assert main(["--root", str(project.root), "cohort", "remove", "lab-c-2072", "--yes"]) == 2
    assert "no cohort 'lab-c-2072'" in capsys.readouterr().err
    assert main(["--root", str(project.root), "cohort", "restore", "lab-c-2072"]) == 0
    assert capsys.readouterr().out.startswith("restored cohort 'lab-c-2072' (real) from ratings/.removed/lab-c-2072-")
    assert (project.ratings / "lab-c-2072" / "ratings.csv").read_bytes() == before
    assert (project.ratings / "lab-c-2072" / ".gitignore").is_file()  # still out of version control


def test_remove_asks_on_a_terminal_and_purge_deletes_for_good(project, export, capsys, monkeypatch):
    add_cohort(project, export, "lab-c-2072")
    monkeypatch.setattr("sys.stdin.isatty", lambda: True)
    monkeypatch.setattr("builtins.input", lambda question: "n")
    assert main(["--root", str(project.root), "cohort", "remove", "lab-c-2072"]) == 0
    assert "nothing was removed" in capsys.readouterr().out and (project.ratings / "lab-c-2072").exists()
    asked = []
    monkeypatch.setattr("builtins.input", lambda question: asked.append(question) or "y")
    assert main(["--root", str(project.root), "cohort", "remove", "lab-c-2072"]) == 0  # kept copy 1
    add_cohort(project, export, "lab-c-2072")
    assert main(["--root", str(project.root), "cohort", "remove", "lab-c-2072", "--purge"]) == 0
    assert "a copy is kept" in asked[0] and "deleted for good, with its kept copies" in asked[1]
    assert "deleted for good (--purge)" in capsys.readouterr().out
    assert main(["--root", str(project.root), "cohort", "restore", "lab-c-2072"]) == 2
    assert "a cohort removed with --purge is gone" in capsys.readouterr().err


def test_no_stray_file_is_named_as_a_cohort(project, capsys):
    project.ratings.mkdir(parents=True, exist_ok=True)
    (project.ratings / "README.md").write_text("how the folders are laid out\n")
    assert main(["--root", str(project.root), "cohort", "remove", "nothing-here", "--yes"]) == 2
    err = capsys.readouterr().err
    assert "no cohort 'nothing-here'" in err and "README.md" not in err


def test_rename_moves_folder_and_metadata_together(project, export, capsys):
    add_cohort(project, export, "lab-c-2072")
    assert main(["--root", str(project.root), "cohort", "rename", "lab-c-2072", "lab-c-2027"]) == 0
    assert "renamed cohort 'lab-c-2072' to 'lab-c-2027'" in capsys.readouterr().out
    assert cohort_names(project) == ["lab-c-2027"]
    cohort = load_cohort(project.ratings / "lab-c-2027")
    assert cohort.meta.name == "lab-c-2027" and not (project.ratings / "lab-c-2027" / PENDING_META).exists()
    add_cohort(project, _other(project), "lab-d")
    with pytest.raises(CohortError, match="already exists") as caught:
        rename_cohort(project, "lab-c-2027", "lab-d")
    assert "cohort remove" not in str(caught.value)   # never advice to delete another cohort's ratings
    with pytest.raises(CohortError, match="reserved"):
        rename_cohort(project, "lab-c-2027", "simulated-paper")
    shutil.copytree(REPO / "ratings" / "simulated-paper", project.ratings / "simulated-paper")
    with pytest.raises(CohortError, match="shipped SIMULATED cohort's name: choose another name") as caught:
        rename_cohort(project, "lab-c-2027", "simulated-paper")
    assert "remove" not in str(caught.value)


def _other(project):
    path = project.root / "Q01.csv"
    path.write_text(jspsych_csv("Q01", 52, seed=11))
    return path


def test_a_rename_killed_midway_leaves_the_old_cohort_or_the_new(project, export):
    add_cohort(project, export, "lab-c-2072")
    old = project.ratings / "lab-c-2072"
    meta = read_cohort_meta(old / "cohort.toml")
    from dataclasses import replace

    # Killed after the pending metadata was written, before the folder moved: the old cohort.
    (old / PENDING_META).write_text(replace(meta, name="lab-c-2027").to_toml())
    assert cohort_names(project) == ["lab-c-2072"] and load_cohort(old).meta.name == "lab-c-2072"
    # Killed after the folder moved, before the metadata replaced cohort.toml: the new cohort.
    new = project.ratings / "lab-c-2027"
    old.rename(new)
    assert cohort_names(project) == ["lab-c-2027"] and load_cohort(new).meta.name == "lab-c-2027"
    assert len(load_ratings(["lab-c-2027"], project=project)) == 104


def test_remove_of_a_damaged_cohort_still_works(project, export):
    add_cohort(project, export, "lab-c-2072")
    (project.ratings / "lab-c-2072" / "ratings.csv").write_text("garbage\n")
    assert remove_cohort(project, "lab-c-2072").n_ratings == 0
    assert cohort_names(project) == []


# ---------------------------------------------------------------- the export's own slider range
def test_a_range_that_disagrees_with_the_export_is_refused(project, export):
    with pytest.raises(CohortError, match=r"--raw-min 0 --raw-max 200 disagrees with the slider range the export "
                                          r"records, \[0, 100\] \(P01.csv row 1: slider_min/slider_max\)"):
        add_cohort(project, export, "lab-c", 0, 200)
    assert cohort_names(project) == []


def test_without_a_range_the_declared_one_is_used_and_said(project, export):
    report = add_cohort(project, export, "lab-c")
    assert "slider range [0, 100]: as the export records (P01.csv row 1: slider_min/slider_max)" \
        in report.summary()
    raw = pd.concat([pd.read_csv(f) for f in sorted(export.iterdir())])["response"].to_numpy()
    scores = load_ratings(["lab-c"], project=project)["score"].to_numpy()
    np.testing.assert_allclose(np.sort(scores), np.sort(raw), atol=1e-12)  # 0-100 slider: score = value
    agreeing = add_cohort(project, _other(project), "lab-d", 0, 100)
    assert "as given, and as the export records" in agreeing.summary()


def test_no_range_anywhere_is_a_clear_error(project, tmp_path):
    path = tmp_path / "long.csv"
    path.write_text("rater,char_id,value\n" + "".join(f"P1,{c},{k}\n" for k, c in enumerate(CHAR_IDS)))
    with pytest.raises(CohortError, match="does not record the slider's range; give it with --raw-min"):
        add_cohort(project, path, "lab")


def test_an_export_with_two_declared_ranges_is_refused(project, export, tmp_path):
    frame = pd.read_csv(export / "P02.csv")
    frame.loc[frame.index[5:], "slider_max"] = 10
    frame.to_csv(export / "P02.csv", index=False)
    with pytest.raises(Exception, match=r"different slider ranges \(\[0, 100\] in P01.csv row 1: slider_min/"
                                        r"slider_max; \[0, 10\] in P02.csv row 6"):
        add_cohort(project, export, "lab")


def test_psychopy_ticks_declare_the_range(project, tmp_path):
    rows = ["participant,stimulus,trials.thisN,slider.response,slider.rt,slider.ticks"]
    rows += [f"P7,movies/RL_{c}.mp4,{k},{k % 7 + 1},1.5,\"(1, 7)\"" for k, c in enumerate(CHAR_IDS)]
    path = tmp_path / "P7_rating_2027.csv"
    path.write_text("\n".join(rows) + "\n")
    with pytest.raises(CohortError, match=r"records, \[1, 7\]"):
        add_cohort(project, path, "lab", 0, 100)
    report = add_cohort(project, path, "lab")
    assert "slider range [1, 7]" in report.summary()
    assert load_ratings(["lab"], project=project)["score"].min() == 0


# ---------------------------------------------------------------- incomplete raters
def test_incomplete_raters_are_named_and_min_trials_leaves_them_out(project, tmp_path):
    path = jspsych_folder(tmp_path / "two", {"P01": 52, "P02": 26})
    report = add_cohort(project, path, "lab")
    assert "incomplete raters (kept; --min-trials N leaves out raters below N): P02 26/52 trials, no questionnaire" \
        in report.summary()
    strict = add_cohort(project, path, "lab", replace=True, min_trials=40)
    assert strict.n_raters == 1 and strict.n_missing == 0
    assert "left out with fewer than --min-trials 40 ratings: 1 rater (P02)" in strict.summary()
    assert set(load_ratings(["lab"], project=project)["rater"]) == {"P01"}
    with pytest.raises(Exception, match="every rater has fewer than --min-trials 53|--min-trials must be between"):
        add_cohort(project, path, "lab", replace=True, min_trials=53)


# ---------------------------------------------------------------- delimiters, encodings, decimal marks, xlsx
def test_a_semicolon_jspsych_csv_with_decimal_commas_is_read(project, tmp_path):
    folder = jspsych_folder(tmp_path / "semi", {"P01": 52, "P02": 52}, delimiter=";", decimal=",")
    plain = jspsych_folder(tmp_path / "plain", {"P01": 52, "P02": 52})
    semi = add_cohort(project, folder, "semi")
    assert semi.n_ratings == 104 and semi.format == "jspsych"
    expected = pd.concat([pd.read_csv(f) for f in sorted(plain.iterdir())])["response"].to_numpy()
    got = load_ratings(["semi"], project=project).sort_values(["rater", "trial"])["raw"].to_numpy()
    np.testing.assert_array_equal(got, expected)


def test_a_windows_1252_export_is_read_and_said(project, tmp_path):
    path = tmp_path / "P01.csv"
    text = jspsych_csv("P01", 52).replace("main", "Hauptteil-ä")
    path.write_bytes(text.encode("cp1252"))
    report = add_cohort(project, path, "lab")
    # said with where: the first byte that is not UTF-8 (file, line), never the file's name
    assert ("format: jsPsych data, Windows-1252 (not UTF-8) text (byte 0xE4 on line 2 is not UTF-8) (detected)"
            in report.summary())


def test_a_file_that_mixes_utf8_and_windows_1252_is_refused_naming_the_line(project, tmp_path):
    path = tmp_path / "P01.csv"
    lines = jspsych_csv("P01", 52).replace("main", "Hauptteil-ä").splitlines(keepends=True)
    data = "".join(lines[:5]).encode("utf-8") + "".join(lines[5:]).encode("cp1252")
    path.write_bytes(data)
    with pytest.raises(InputFileError, match=r"mixes encodings: it holds UTF-8 text, but byte 0xE4 on line 6 is not"):
        add_cohort(project, path, "lab")


def test_each_file_of_a_folder_is_decoded_on_its_own_and_said_by_position(project, tmp_path):
    folder = tmp_path / "downloads"
    folder.mkdir()
    (folder / "P01.csv").write_text(jspsych_csv("P01", 52).replace("main", "Hauptteil-ä"), encoding="utf-8")
    (folder / "P02.csv").write_bytes(jspsych_csv("P02", 52).replace("main", "Hauptteil-ä").encode("cp1252"))
    report = add_cohort(project, folder, "lab")
    assert "(file 2 of 2: byte 0xE4 on line 2 is not UTF-8)" in report.summary()
    texts = set(load_ratings(["lab"], project=project)["rater"])
    assert texts == {"P01", "P02"}


def test_an_unreadable_jspsych_csv_names_delimiter_and_encoding(project, tmp_path):
    path = tmp_path / "P01.csv"
    lines = jspsych_csv("P01", 52).splitlines()
    lines[30] = lines[30] + ',"unclosed'
    lines[31] = 'a,b,c,d,e,f,g,h,i,j,k,l,m,n,o,p,q'
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(Exception, match=r"read as UTF-8, comma-separated \(sniffed from the header line\)"):
        add_cohort(project, path, "lab")


def test_a_jspsych_xlsx_is_read(project, tmp_path):
    frame = pd.read_csv(io.StringIO(jspsych_csv("P01", 52)))
    path = tmp_path / "P01.xlsx"
    frame.to_excel(path, index=False)
    report = add_cohort(project, path, "lab")
    assert report.format == "jspsych" and report.n_ratings == 52
    np.testing.assert_allclose(np.sort(load_ratings(["lab"], project=project)["raw"].to_numpy()),
                               np.sort(frame["response"].to_numpy()))
