"""Long and wide rating files, normalisation, and what ``cohort add`` refuses or reports."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hlstudy.characters import CHAR_IDS
from hlstudy.cli import main
from hlstudy.cohorts.duplicates import DuplicateCohortError
from hlstudy.cohorts.folders import (
    CohortError,
    CohortMeta,
    load_cohort,
    load_cohorts,
    normalise_ratings,
    select_cohorts,
)
from hlstudy.cohorts.formats import read_export
from hlstudy.cohorts.intake import add_cohort
from hlstudy.cohorts.normalise import SliderRangeError, normalise_slider
from hlstudy.cohorts.overview import cohort_overview
from hlstudy.cohorts.simulate import SimulationParameters, write_simulated_cohort
from hlstudy.errors import InputFileError
from hlstudy.paths import ProjectPaths

REPO = Path(__file__).resolve().parents[1]
RNG = np.random.default_rng(7)
RAW = RNG.uniform(0, 10, size=(3, 52)).round(3)  # 3 raters x 52 characters, slider 0-10
RATERS = ["P1", "P2", "P3"]


def _long_frame() -> pd.DataFrame:
    return pd.DataFrame({"rater": np.repeat(RATERS, 52), "character": np.tile(CHAR_IDS, 3),
                         "value": RAW.ravel(), "trial": np.tile(np.arange(1, 53), 3)})


def _scores(path) -> pd.Series:
    meta = CohortMeta(name="t", raw_min=0, raw_max=10, simulated=False)
    scores, _ = normalise_ratings(read_export(path).ratings, meta)
    return scores.assign(char_id=scores["char_id"].astype(str)).set_index(["rater", "char_id"])["score"].sort_index()


def test_long_wide_and_european_files_give_identical_scores(tmp_path):
    long = _long_frame()
    long.to_csv(tmp_path / "long.csv", index=False)
    wide = pd.DataFrame(RAW, columns=CHAR_IDS).assign(rater=RATERS)[["rater", *CHAR_IDS]]
    wide.columns = ["Participant"] + [c.replace("_Uppercase", "_upper").replace("_Lowercase", " (lowercase)")
                                      for c in CHAR_IDS]
    wide.to_csv(tmp_path / "wide.csv", index=False)
    euro = long.assign(value=[f"{v:.3f}".replace(".", ",") for v in long["value"]])
    (tmp_path / "euro.csv").write_bytes(b"\xef\xbb\xbf" + euro.to_csv(index=False, sep=";").encode())
    glyph = long.assign(case=[c.split("_")[1].lower() for c in long["character"]],
                        character=[c[0] if c.endswith("Uppercase") else c[0].lower() for c in long["character"]])
    glyph.to_csv(tmp_path / "glyph.csv", index=False, sep="\t")

    reference = _scores(tmp_path / "long.csv")
    assert len(reference) == 156
    assert reference.loc[("P1", "A_Uppercase")] == pytest.approx(RAW[0, 0] * 10)
    for name in ("wide.csv", "euro.csv", "glyph.csv"):
        pd.testing.assert_series_equal(_scores(tmp_path / name), reference, check_exact=True)
    assert read_export(tmp_path / "wide.csv").format == "wide"
    assert read_export(tmp_path / "long.csv").format == "long"


@given(st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=30), st.floats(-1e3, 1e3), st.floats(1e-3, 1e3))
def test_normalisation_bounds_monotone_midpoint(values, lo, width):
    hi = lo + width
    raw = np.clip(np.asarray(values), lo, hi)
    scores = normalise_slider(raw, lo, hi).scores
    assert np.all((scores >= 0) & (scores <= 100))
    order = np.argsort(raw, kind="stable")
    assert np.all(np.diff(scores[order]) >= -1e-9)
    assert normalise_slider([lo, (lo + hi) / 2, hi], lo, hi).scores.tolist() == pytest.approx([0, 50, 100])


@given(st.integers(1, 10_000), st.data())
def test_whole_slider_steps_give_the_correctly_rounded_score(span, data):
    """A slider of whole steps 0..span: each score is the double nearest 100 * step / span
    (so a 0-100 slider's values come back unchanged)."""
    from fractions import Fraction

    steps = data.draw(st.lists(st.integers(0, span), min_size=1, max_size=20))
    scores = normalise_slider(steps, 0, span).scores
    assert scores.tolist() == [float(Fraction(100 * k, span)) for k in steps]
    if span == 100:
        assert scores.tolist() == [float(k) for k in steps]


def test_out_of_range_needs_clip():
    with pytest.raises(SliderRangeError, match="outside the slider range"):
        normalise_slider([0.5, 1.2], 0, 1)
    result = normalise_slider([0.5, 1.2, -0.1], 0, 1, clip=True)
    assert result.n_clipped == 2
    assert result.scores.tolist() == [50.0, 100.0, 0.0]


@pytest.fixture
def project(tmp_path):
    (tmp_path / "questionnaires").mkdir()
    shutil.copy(REPO / "questionnaires" / "codebook.toml", tmp_path / "questionnaires" / "codebook.toml")
    return ProjectPaths.at(tmp_path)


def _export(tmp_path, frame, name="export.csv"):
    path = tmp_path / name
    frame.to_csv(path, index=False)
    return path


def _nothing_written(project):
    return not project.ratings.exists() or not [p for p in project.ratings.iterdir() if not p.name.startswith(".")]


@pytest.mark.parametrize("mutate, message, row, column", [
    (lambda f: f.assign(value=f["value"].where(f.index != 5, 11.0)), "outside the slider range", 6, "value"),
    (lambda f: pd.concat([f, f.iloc[[3]]]), "duplicate rating: rater 'P1' rated B_Lowercase", 4, "value"),
    (lambda f: f.assign(character=f["character"].where(f.index != 2, "b")), "cannot read character 'b'", 3,
     "character"),
    (lambda f: f.assign(character=f["character"].where(f.index != 2, "B_middle")), "cannot read character", 3,
     "character"),
    (lambda f: f.assign(character=f["character"].where(f.index != 2, "a_upper")), "lowercase glyph labelled", 3,
     "character"),
    (lambda f: f.assign(value=f["value"].astype(object).where(f.index != 9, "high")), "not a number", 10, "value"),
    (lambda f: f.assign(value=f["value"].astype(object).where(f.index != 9, "1e400")), "too large for a number", 10,
     "value"),
    (lambda f: f.rename(columns={"rater": "who"}), "no rater column", None, None),
    (lambda f: f.assign(subject="S"), "ambiguous rater column", None, "subject"),
    (lambda f: f.iloc[:0], "no ratings", None, None),
])
def test_bad_rating_files_are_refused_before_writing(project, tmp_path, mutate, message, row, column):
    source = _export(tmp_path, mutate(_long_frame()))
    before = source.read_bytes()
    with pytest.raises(InputFileError, match=message) as info:
        add_cohort(project, source, "lab-b", 0, 10)
    assert (info.value.row, info.value.column) == (row, column)
    assert str(source) in str(info.value)
    assert _nothing_written(project)
    assert source.read_bytes() == before


def test_add_list_replace_and_collisions(project, tmp_path):
    frame = _long_frame().iloc[:-1]  # one missing cell
    source = _export(tmp_path, frame)
    report = add_cohort(project, source, "lab-a", 0, 10)
    assert (report.n_raters, report.n_characters, report.n_ratings, report.n_missing) == (3, 52, 155, 1)
    canonical = pd.read_csv(project.ratings / "lab-a" / "ratings.csv")
    assert list(canonical.columns) == ["rater", "char_id", "raw", "score", "trial"]
    assert canonical["raw"].tolist() == frame["value"].tolist()
    assert load_cohort(project.ratings / "lab-a").meta.raw_max == 10
    with pytest.raises(CohortError, match="already exists"):
        add_cohort(project, source, "lab-a", 0, 10)
    # The same ids with other ratings (a second lab's P1): kept apart and reported, not a duplicate.
    other = _export(tmp_path, frame.assign(value=10 - frame["value"]), "other.csv")
    report_b = add_cohort(project, other, "lab-b", 0, 10)
    assert report_b.colliding_raters == {"lab-a": ["P1", "P2", "P3"]}
    again = add_cohort(project, _export(tmp_path, _long_frame(), "full.csv"), "lab-a", 0, 10, replace=True)
    assert again.n_missing == 0
    overview, problems = cohort_overview(project)
    assert overview["cohort"].tolist() == ["lab-a", "lab-b"] and problems == []
    assert overview["ratings"].tolist() == [156, 155]
    assert (project.ratings / "lab-a" / ".gitignore").read_text().splitlines()[-1] == "*"


def test_replace_without_questionnaire_removes_the_old_one(project, tmp_path):
    source = _export(tmp_path, _long_frame())
    q = tmp_path / "q.csv"
    q.write_text("rater,q_position,q_trust,age,gender\nP1,4,3,27,female\nP2,5,2,31,male\n")
    add_cohort(project, source, "lab", 0, 10, questionnaire=q)
    assert load_cohort(project.ratings / "lab").responses.likert.shape[0] == 4
    report = add_cohort(project, source, "lab", 0, 10, replace=True)
    assert "the previous questionnaire of 'lab' is removed" in report.summary()
    assert load_cohort(project.ratings / "lab").responses is None
    assert not (project.ratings / "lab" / "questionnaire.csv").exists()


def test_questionnaire_raters_must_match_the_ratings(project, tmp_path):
    source = _export(tmp_path, _long_frame())
    q = tmp_path / "q.csv"
    q.write_text("rater,q_position\nR01,4\nP2,5\n")
    with pytest.raises(InputFileError, match="questionnaire raters without ratings: 'R01'"):
        add_cohort(project, source, "lab", 0, 10, questionnaire=q)
    assert _nothing_written(project)


def test_clip_is_reported(project, tmp_path):
    source = _export(tmp_path, _long_frame().assign(value=lambda f: f["value"].where(f.index > 1, 10.5)))
    assert add_cohort(project, source, "c", 0, 10, clip=True).n_clipped == 2


def test_bad_questionnaire_blocks_the_whole_add(project, tmp_path):
    source = _export(tmp_path, _long_frame())
    q = tmp_path / "q.csv"
    q.write_text("rater,q_position,q_trust\nP1,4,6\n")
    with pytest.raises(InputFileError, match="1-5 scale") as info:
        add_cohort(project, source, "c", 0, 10, questionnaire=q)
    assert (info.value.row, info.value.column) == (1, "q_trust")
    assert _nothing_written(project)
    q.write_text("rater,q_unknown\nP1,4\n")
    with pytest.raises(InputFileError, match="name no character and no questionnaire item: 'q_unknown'"):
        add_cohort(project, source, "c", 0, 10, questionnaire=q)


def test_warnings_for_range_constant_and_sparse_raters(project, tmp_path):
    frame = _long_frame().assign(value=lambda f: f["value"] * 80)  # data 0-800 declared 0-1000
    frame.loc[frame["rater"] == "P2", "value"] = 400.0
    frame = frame[~((frame["rater"] == "P3") & (frame["trial"] > 20))]
    report = add_cohort(project, _export(tmp_path, frame), "c", 0, 1000)
    text = "\n".join(report.warnings)
    assert "no value in the top 20 % of the declared slider range [0, 1000]" in text
    assert "raters who gave one constant value: P2" in text
    assert "raters with more than half of the 52 characters missing: P3" in text


def _simulated_project(project, n_raters=21):
    write_simulated_cohort(project, "simulated-paper", SimulationParameters(n_raters=n_raters))
    return project.ratings / "simulated-paper" / "ratings.csv"


@pytest.mark.parametrize("route", ["new name", "replace", "edited copy", "renamed raters", "rescaled"])
def test_the_simulators_output_stays_simulated_whatever_the_route(project, tmp_path, route):
    shipped = _simulated_project(project)
    frame = pd.read_csv(shipped)
    name, raw_max, replace = "copy", 1, False
    # over an earlier copy (the shipped cohort's own name is reserved: test_personal_data_and_crafted_files)
    if route == "replace":
        replace = True
        frame.to_csv(tmp_path / "first.csv", index=False)
        add_cohort(project, tmp_path / "first.csv", name, 0, raw_max, allow_duplicate=True)
    if route == "edited copy":
        frame = frame.drop(columns=["data"])
        frame.loc[frame.index[:300], "raw"] = 0.5
    if route == "renamed raters":
        frame = frame.drop(columns=["data"]).assign(rater=lambda f: "lab-" + f["rater"])
    if route == "rescaled":
        frame = frame.drop(columns=["data", "score"]).assign(raw=lambda f: f["raw"] * 100)
        raw_max = 100
    source = tmp_path / "again.csv"
    frame.to_csv(source, index=False)
    # The same ratings again are refused as a duplicate of the shipped cohort; allowed, they stay SIMULATED.
    with pytest.raises(DuplicateCohortError, match="cohort 'simulated-paper' already holds"):
        add_cohort(project, source, name, 0, raw_max, replace=replace)
    report = add_cohort(project, source, name, 0, raw_max, replace=replace, allow_duplicate=True)
    assert report.simulated, route
    assert load_cohort(project.ratings / name).meta.simulated
    real = add_cohort(project, source, "declared", 0, raw_max, declare_real="re-entered by hand from paper forms",
                      allow_duplicate=True)
    meta = load_cohort(project.ratings / "declared").meta
    assert not real.simulated and "re-entered by hand" in meta.declared_real


def test_real_ratings_do_not_resemble_the_simulator(project, tmp_path):
    _simulated_project(project)
    report = add_cohort(project, _export(tmp_path, _long_frame()), "real", 0, 10)
    assert not report.simulated


def test_mixing_simulated_and_real_and_the_default_selection(project, tmp_path):
    _simulated_project(project, 4)
    add_cohort(project, _export(tmp_path, _long_frame()), "real", 0, 10)
    selection = select_cohorts(project)
    assert selection.names == ("real",) and selection.left_out == ("simulated-paper",)
    assert "simulated-paper left out" in selection.note
    with pytest.raises(CohortError, match="refusing to mix"):
        load_cohorts(project, ["real", "simulated-paper"])
    assert len(load_cohorts(project, allow_mixed=True)) == 2
    assert [c.meta.name for c in load_cohorts(project, ["simulated-paper"])] == ["simulated-paper"]


def test_broken_and_half_written_folders_are_reported_not_read(project, tmp_path):
    add_cohort(project, _export(tmp_path, _long_frame()), "good", 0, 10)
    (project.ratings / "no-ratings").mkdir()
    (project.ratings / "no-ratings" / "cohort.toml").write_text((project.ratings / "good" / "cohort.toml").read_text()
                                                               .replace('"good"', '"no-ratings"'))
    shutil.copytree(project.ratings / "good", project.ratings / ".k.adding")  # a killed old-style staging folder
    (project.ratings / "notes").mkdir()
    overview, problems = cohort_overview(project)
    assert overview["cohort"].tolist() == ["good"]
    assert problems == ["ratings/no-ratings: no ratings.csv", "ratings/notes: not a cohort folder (no cohort.toml)"]
    add_cohort(project, _export(tmp_path, _long_frame().assign(value=lambda f: 10 - f["value"]), "b.csv"), "another",
               0, 10)
    assert select_cohorts(project).names == ("another", "good")


@pytest.mark.parametrize("argv, message", [
    (["{missing}", "--name", "lab", "--raw-min", "0", "--raw-max", "10"], "no such file or folder"),
    (["{empty}", "--name", "lab", "--raw-min", "0", "--raw-max", "10"], "the folder holds no rating files"),
    (["{src}", "--name", "lab", "--raw-min", "1", "--raw-max", "1"], "must be greater than --raw-min"),
    (["{src}", "--name", "lab", "--raw-min", "nan", "--raw-max", "10"], "argument --raw-min: must be a finite number"),
    (["{src}", "--name", "lab", "--raw-min", "0", "--raw-max", "inf"], "argument --raw-max: must be a finite number"),
    (["{src}", "--name", "x" * 300, "--raw-min", "0", "--raw-max", "10"], "is not allowed"),
    (["{src}", "--name", "a\tb", "--raw-min", "0", "--raw-max", "10"], "is not allowed"),
    (["{src}", "--name", "a\nb", "--raw-min", "0", "--raw-max", "10"], "is not allowed"),
    (["{src}", "--name", "../escape", "--raw-min", "0", "--raw-max", "10"], "is not allowed"),
    (["{src}", "--name", "link", "--raw-min", "0", "--raw-max", "10", "--replace"], "is a symbolic link"),
    (["{src}", "--name", "lab", "--raw-min", "0", "--raw-max", "10", "--notes", "ask ann@example.org"],
     "personal data found"),
])
def test_cli_errors_are_one_line_exit_2(project, tmp_path, capsys, argv, message):
    (tmp_path / "empty").mkdir()
    project.ratings.mkdir()
    (project.ratings / "link").symlink_to(tmp_path / "empty")
    values = {"src": str(_export(tmp_path, _long_frame())), "empty": str(tmp_path / "empty"),
              "missing": str(tmp_path / "missing.csv")}
    code = main(["--root", str(project.root), "cohort", "add", *[a.format(**values) for a in argv]])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not (project.ratings / "lab").exists()
