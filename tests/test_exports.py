"""Every platform's export of the same 1,092 ratings gives the same canonical cohort.

The fixtures (``tests/fixtures/exports/``) are written by ``tests/exports_fixtures.py``
from the shipped simulated cohort; each is added with ``hlstudy cohort add`` into a
scratch project and its scores and questionnaire answers compared with the cohort's own.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import exports_fixtures
import numpy as np
import pandas as pd
import pytest

from hlstudy.cli import main
from hlstudy.cohorts.folders import load_cohort
from hlstudy.cohorts.formats import ReadOptions, detect_format, read_export
from hlstudy.cohorts.intake import add_cohort
from hlstudy.errors import InputFileError
from hlstudy.paths import ProjectPaths

REPO = Path(__file__).resolve().parents[1]
FIXTURES = Path(__file__).resolve().parent / "fixtures" / "exports"


@pytest.fixture
def project(tmp_path) -> ProjectPaths:
    (tmp_path / "questionnaires").mkdir()
    shutil.copy(REPO / "questionnaires" / "codebook.toml", tmp_path / "questionnaires" / "codebook.toml")
    (tmp_path / "ratings").mkdir()
    return ProjectPaths.at(tmp_path)


@pytest.fixture(scope="module")
def truth() -> tuple[pd.Series, pd.DataFrame]:
    cohort = load_cohort(REPO / "ratings" / "simulated-paper")
    scores = cohort.ratings.assign(char_id=cohort.ratings["char_id"].astype(str)).set_index(["rater", "char_id"])
    questionnaire = pd.read_csv(REPO / "ratings" / "simulated-paper" / "questionnaire.csv").set_index("rater")
    return scores["score"].sort_index(), questionnaire.sort_index()


def _added(project: ProjectPaths, name: str) -> tuple[pd.Series, pd.DataFrame | None, pd.DataFrame]:
    folder = project.ratings / name
    cohort = load_cohort(folder)
    scores = cohort.ratings.assign(char_id=cohort.ratings["char_id"].astype(str)).set_index(["rater", "char_id"])
    questionnaire = (pd.read_csv(folder / "questionnaire.csv").set_index("rater").sort_index()
                     if (folder / "questionnaire.csv").is_file() else None)
    return scores["score"].sort_index(), questionnaire, cohort.ratings


def test_committed_fixtures_are_the_generators_output(tmp_path):
    built = exports_fixtures.build()
    committed = {str(p.relative_to(FIXTURES)): p.read_bytes() for p in FIXTURES.rglob("*") if p.is_file()}
    assert sorted(built) == sorted(committed)
    assert [name for name in built if built[name] != committed[name]] == []


@pytest.mark.parametrize("source, fmt, extra", [
    ("qualtrics.csv", "qualtrics", {"questionnaire_map": "qualtrics.questionnaire-map.csv", "drop_personal": True}),
    ("jspsych", "jspsych", {}),
    ("jspsych_jatos.txt", "jspsych", {}),
])
def test_exports_with_questionnaire_give_the_cohorts_scores_and_answers(project, truth, source, fmt, extra):
    maps = {k: FIXTURES / v for k, v in extra.items() if k.endswith("map")}
    flags = {k: v for k, v in extra.items() if not k.endswith("map")}
    report = add_cohort(project, FIXTURES / source, "lab", 0, 1, declare_real="fixture test",
                        reading=ReadOptions(**maps), **flags)
    assert report.format == fmt
    scores, questionnaire, ratings = _added(project, "lab")
    pd.testing.assert_series_equal(scores, truth[0], check_exact=True)
    assert questionnaire is not None
    pd.testing.assert_frame_equal(questionnaire, truth[1], check_dtype=False)
    assert questionnaire[exports_fixtures.LIKERT_ITEMS].isin([1, 2, 3, 4, 5]).all().all()
    if fmt == "jspsych":  # the order of the slider trials; Qualtrics exports have none
        assert ratings["trial"].notna().all() and ratings.groupby("rater")["trial"].max().eq(52).all()


def test_qualtrics_excludes_previews_and_unfinished_and_copies_no_metadata(project, truth):
    report = add_cohort(project, FIXTURES / "qualtrics.csv", "lab", 0, 1, drop_personal=True,
                        reading=ReadOptions(questionnaire_map=FIXTURES / "qualtrics.questionnaire-map.csv"),
                        declare_real="fixture")
    text = report.summary()
    assert "2 responses excluded: Status Survey Preview" in text
    assert "1 responses excluded: unfinished (Finished = False)" in text
    assert "qualtrics export, 3 header rows (detected)" in text.lower()
    folder = project.ratings / "lab"
    everything = "".join(p.read_text() for p in folder.iterdir() if p.is_file())
    for leaked in ("192.0.2.", "R_00AbCdEfGhIjKl", "48.85", "2025-03-01 09", "Europe/Paris", "IPAddress"):
        assert leaked not in everything, leaked


def test_qualtrics_legacy_two_rows_utf16_tsv_with_response_id_pseudonyms(project, truth):
    report = add_cohort(project, FIXTURES / "qualtrics_legacy.tsv", "lab", 0, 1, drop_personal=True,
                        reading=ReadOptions(questionnaire_map=FIXTURES / "qualtrics.questionnaire-map.csv"),
                        declare_real="fixture")
    assert "2 header rows" in report.summary()
    assert "pseudonyms R001" in report.summary()
    scores, questionnaire, _ = _added(project, "lab")
    # ResponseId is personal: raters are R001.. in file order, i.e. R01.. of the cohort.
    renamed = truth[0].rename(index=lambda r: f"R0{r[1:]}" if r.startswith("R") and len(r) == 3 else r, level=0)
    pd.testing.assert_series_equal(scores, renamed.sort_index(), check_exact=True)
    assert list(questionnaire.index[:2]) == ["R001", "R002"]


def test_psychopy_folder_with_a_google_forms_questionnaire(project, truth):
    report = add_cohort(project, FIXTURES / "psychopy", "lab", 0, 1, drop_personal=True,
                        questionnaire=FIXTURES / "gforms_questionnaire.csv",
                        reading=ReadOptions(questionnaire_map=FIXTURES / "gforms.questionnaire-map.csv"),
                        declare_real="fixture")
    assert report.format == "psychopy"
    text = report.summary()
    assert "42 trials excluded: practice loop" in text and "42 files of other kinds" in text
    scores, questionnaire, ratings = _added(project, "lab")
    pd.testing.assert_series_equal(scores, truth[0], check_exact=True)
    pd.testing.assert_frame_equal(questionnaire, truth[1], check_dtype=False)
    assert ratings["rt_ms"].min() == pytest.approx(2517.0)


def test_google_forms_linear_scale(project, truth):
    add_cohort(project, FIXTURES / "gforms.csv", "lab", 0, 10, drop_personal=True,
               reading=ReadOptions(questionnaire_map=FIXTURES / "gforms.questionnaire-map.csv"))
    scores, questionnaire, ratings = _added(project, "lab")
    expected = (truth[0] / 10).round() * 10  # the 0-10 scale keeps whole numbers
    pd.testing.assert_series_equal(scores, expected, check_exact=False, rtol=0, atol=1e-9)
    pd.testing.assert_frame_equal(questionnaire, truth[1], check_dtype=False)
    assert ratings["timestamp"].iloc[0].startswith("2025/03/01")
    everything = "".join(p.read_text() for p in (project.ratings / "lab").iterdir() if p.is_file())
    assert "@example.org" not in everything


@pytest.mark.parametrize("layout", ["long", "wide"])
def test_excel_long_and_wide_on_a_named_sheet(project, truth, tmp_path, layout):
    ratings, questionnaire = exports_fixtures.truth()
    frame = ratings.assign(raw=ratings["raw"].astype(float))
    if layout == "wide":
        frame = frame.pivot(index="rater", columns="char_id", values="raw").reset_index()
        frame = frame.merge(questionnaire, on="rater")
    path = tmp_path / f"{layout}.xlsx"
    with pd.ExcelWriter(path, engine="openpyxl") as writer:
        pd.DataFrame({"about": ["ratings of the second study"]}).to_excel(writer, sheet_name="README", index=False)
        frame.to_excel(writer, sheet_name="data", index=False)
    with pytest.raises(InputFileError, match="no sheet 'ratings'; sheets: \\['README', 'data'\\]"):
        add_cohort(project, path, "lab", 0, 1, reading=ReadOptions(sheet="ratings"))
    add_cohort(project, path, "lab", 0, 1, reading=ReadOptions(sheet="data"), declare_real="fixture")
    scores, answers, _ = _added(project, "lab")
    pd.testing.assert_series_equal(scores, truth[0], check_exact=True)
    if layout == "wide":  # questionnaire columns named like codebook items travel with the ratings
        pd.testing.assert_frame_equal(answers, truth[1], check_dtype=False)


def test_detection_names_each_format():
    found = {name: detect_format(FIXTURES / name) for name in
             ("qualtrics.csv", "qualtrics_legacy.tsv", "jspsych_jatos.txt", "gforms.csv")}
    found["jspsych"] = detect_format(next((FIXTURES / "jspsych").glob("*.csv")))
    found["psychopy"] = detect_format(next((FIXTURES / "psychopy").glob("*.csv")))
    found["long"] = detect_format(REPO / "ratings" / "simulated-paper" / "ratings.csv")
    assert found == {"qualtrics.csv": "qualtrics", "qualtrics_legacy.tsv": "qualtrics",
                     "jspsych_jatos.txt": "jspsych", "gforms.csv": "gforms", "jspsych": "jspsych",
                     "psychopy": "psychopy", "long": "long"}


def test_unmapped_qualtrics_questions_are_listed_with_the_codebook_items(project):
    with pytest.raises(InputFileError) as info:
        add_cohort(project, FIXTURES / "qualtrics.csv", "lab", 0, 1, drop_personal=True)
    message = str(info.value)
    assert "'Q1', 'Q20_1'" in message and "--questionnaire-map" in message
    assert "q_position, q_sequence" in message and "age, gender" in message


def test_a_questionnaire_with_unknown_columns_lists_the_codebook(project, tmp_path):
    q = tmp_path / "q.csv"
    q.write_text("participant,Position,Trust\nR01,4,3\n")
    with pytest.raises(InputFileError) as info:
        add_cohort(project, REPO / "ratings" / "simulated-paper" / "ratings.csv", "lab", 0, 1, questionnaire=q,
                   declare_real="fixture")
    assert "'Position', 'Trust'" in str(info.value) and "q_position" in str(info.value)


def test_jspsych_practice_and_instructions_are_counted(project):
    report = add_cohort(project, FIXTURES / "jspsych", "lab", 0, 1, declare_real="fixture")
    text = report.summary()
    assert "21 slider trials excluded: practice / familiarisation" in text
    assert "ignored: 21 html-button-response trials" in text
    assert "21 files" in text


def test_jspsych_concatenation_without_participant_column_is_an_error(tmp_path, project):
    text = (FIXTURES / "jspsych_jatos.txt").read_text().replace('"subject":', '"who":')
    path = tmp_path / "jatos.txt"
    path.write_text(text)
    with pytest.raises(InputFileError, match="several results .* but no participant column"):
        read_export(path)


def test_map_file_names_stimuli(project, tmp_path):
    ratings, _ = exports_fixtures.truth()
    coded = {c: f"clip{k:02d}.mp4" for k, c in enumerate(sorted(ratings["char_id"].unique()))}
    long = pd.DataFrame({"participant": ratings["rater"], "stimulus": ratings["char_id"].map(coded),
                         "rating": ratings["raw"]})
    source = tmp_path / "coded.csv"
    long.to_csv(source, index=False)
    with pytest.raises(InputFileError, match="cannot read character 'clip"):
        add_cohort(project, source, "lab", 0, 1)
    mapping = tmp_path / "map.csv"
    pd.DataFrame({"stimulus": [f"stimuli/{v}" for v in coded.values()], "character": list(coded)}).to_csv(
        mapping, index=False)
    add_cohort(project, source, "lab", 0, 1, reading=ReadOptions(character_map=mapping), declare_real="fixture")
    assert len(load_cohort(project.ratings / "lab").ratings) == 1092


def test_cli_says_which_format_it_found(project, capsys):
    code = main(["--root", str(project.root), "cohort", "add", str(FIXTURES / "jspsych_jatos.txt"), "--name", "web",
                 "--raw-min", "0", "--raw-max", "1", "--declare-real", "fixture"])
    out = capsys.readouterr().out
    assert code == 0
    assert "format: jsPsych data, 21 results concatenated (detected)" in out
    assert np.isclose(load_cohort(project.ratings / "web").ratings["score"].mean(), 71.9, atol=2)
