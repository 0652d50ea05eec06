import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hlstudy.characters import CHAR_IDS
from hlstudy.cohorts.folders import CohortError, add_cohort, cohort_overview, load_cohort, load_cohorts
from hlstudy.cohorts.formats import read_ratings_file
from hlstudy.cohorts.normalise import SliderRangeError, normalise_slider
from hlstudy.errors import InputFileError
from hlstudy.paths import ProjectPaths

RNG = np.random.default_rng(7)
RAW = RNG.uniform(0, 10, size=(3, 52)).round(3)  # 3 raters x 52 characters, slider 0-10
RATERS = ["P1", "P2", "P3"]


def _long_frame() -> pd.DataFrame:
    return pd.DataFrame({"rater": np.repeat(RATERS, 52), "character": np.tile(CHAR_IDS, 3),
                         "value": RAW.ravel(), "trial": np.tile(np.arange(1, 53), 3)})


def _scores(path) -> pd.Series:
    from hlstudy.cohorts.folders import CohortMeta, normalise_ratings

    meta = CohortMeta(name="t", raw_min=0, raw_max=10, simulated=False)
    cohort = normalise_ratings(read_ratings_file(path), meta)
    return cohort.ratings.set_index(["rater", "char_id"])["score"].sort_index()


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
    assert reference.iloc[0] == pytest.approx(RAW[0, 0] * 10)
    for name in ("wide.csv", "euro.csv", "glyph.csv"):
        pd.testing.assert_series_equal(_scores(tmp_path / name), reference, check_exact=True)
    assert read_ratings_file(tmp_path / "wide.csv").layout == "wide"
    assert read_ratings_file(tmp_path / "euro.csv").decimal_comma


@given(st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=30), st.floats(-1e3, 1e3), st.floats(1e-3, 1e3))
def test_normalisation_bounds_monotone_midpoint(values, lo, width):
    hi = lo + width
    raw = np.clip(np.asarray(values), lo, hi)
    scores = normalise_slider(raw, lo, hi).scores
    assert np.all((scores >= 0) & (scores <= 100))
    order = np.argsort(raw, kind="stable")
    assert np.all(np.diff(scores[order]) >= -1e-9)
    assert normalise_slider([lo, (lo + hi) / 2, hi], lo, hi).scores.tolist() == pytest.approx([0, 50, 100])


def test_out_of_range_needs_clip():
    with pytest.raises(SliderRangeError, match="outside the slider range"):
        normalise_slider([0.5, 1.2], 0, 1)
    result = normalise_slider([0.5, 1.2, -0.1], 0, 1, clip=True)
    assert result.n_clipped == 2
    assert result.scores.tolist() == [50.0, 100.0, 0.0]


@pytest.fixture
def project(tmp_path):
    repo = __import__("pathlib").Path(__file__).resolve().parents[1]
    (tmp_path / "questionnaires").mkdir()
    (tmp_path / "questionnaires" / "codebook.toml").write_text(
        (repo / "questionnaires" / "codebook.toml").read_text())
    return ProjectPaths.at(tmp_path)


def _export(tmp_path, frame, name="export.csv"):
    path = tmp_path / name
    frame.to_csv(path, index=False)
    return path


def _nothing_written(project):
    return not project.ratings.exists() or not [p for p in project.ratings.iterdir()]


@pytest.mark.parametrize("mutate, message, row, column", [
    (lambda f: f.assign(value=f["value"].where(f.index != 5, 11.0)), "outside the slider range", 6, "value"),
    (lambda f: pd.concat([f, f.iloc[[3]]]), "duplicate rating: rater 'P1' rated B_Lowercase", 4, "value"),
    (lambda f: f.assign(character=f["character"].where(f.index != 2, "b")), "ambiguous", 3, "character"),
    (lambda f: f.assign(character=f["character"].where(f.index != 2, "B_middle")), "unknown case", 3, "character"),
    (lambda f: f.assign(value=f["value"].astype(object).where(f.index != 9, "high")), "not a number", 10, "value"),
    (lambda f: f.assign(email="x@y.z"), "personal data", None, "email"),
    (lambda f: f.assign(**{"Full Name": "Ann"}), "personal data", None, "Full Name"),
    (lambda f: f.rename(columns={"rater": "who"}), "no rater column", None, None),
    (lambda f: f.assign(subject="S"), "ambiguous rater column", None, "subject"),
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
    assert (project.ratings / "lab-a" / "ratings.csv").read_bytes() == source.read_bytes()
    assert load_cohort(project.ratings / "lab-a").meta.raw_max == 10
    with pytest.raises(CohortError, match="already exists"):
        add_cohort(project, source, "lab-a", 0, 10)
    report_b = add_cohort(project, source, "lab-b", 0, 10)
    assert report_b.colliding_raters == {"lab-a": ["P1", "P2", "P3"]}
    again = add_cohort(project, _export(tmp_path, _long_frame(), "full.csv"), "lab-a", 0, 10, replace=True)
    assert again.n_missing == 0
    overview = cohort_overview(project)
    assert overview["cohort"].tolist() == ["lab-a", "lab-b"]
    assert overview["ratings"].tolist() == [156, 155]


def test_clip_is_reported(project, tmp_path):
    source = _export(tmp_path, _long_frame().assign(value=lambda f: f["value"].where(f.index > 1, 10.5)))
    assert add_cohort(project, source, "c", 0, 10, clip=True).n_clipped == 2


def test_drop_personal_leaves_source_intact(project, tmp_path):
    source = _export(tmp_path, _long_frame().assign(email="a@b.c"))
    before = source.read_bytes()
    report = add_cohort(project, source, "c", 0, 10, drop_personal=True)
    assert report.dropped_columns == ("email",)
    assert "email" not in (project.ratings / "c" / "ratings.csv").read_text()
    assert source.read_bytes() == before


def test_bad_questionnaire_blocks_the_whole_add(project, tmp_path):
    source = _export(tmp_path, _long_frame())
    q = tmp_path / "q.csv"
    q.write_text("rater,q_position,q_trust\nP1,4,6\n")
    with pytest.raises(InputFileError, match="1-5 scale") as info:
        add_cohort(project, source, "c", 0, 10, questionnaire=q)
    assert (info.value.row, info.value.column) == (1, "q_trust")
    assert _nothing_written(project)
    q.write_text("rater,q_unknown\nP1,4\n")
    with pytest.raises(InputFileError, match="not in the codebook"):
        add_cohort(project, source, "c", 0, 10, questionnaire=q)


def test_mixing_simulated_and_real_is_refused(project, tmp_path):
    from hlstudy.cohorts.simulate import SimulationParameters, write_simulated_cohort

    write_simulated_cohort(project, "sim", SimulationParameters(n_raters=4))
    add_cohort(project, _export(tmp_path, _long_frame()), "real", 0, 10)
    with pytest.raises(CohortError, match="refusing to mix"):
        load_cohorts(project)
    assert len(load_cohorts(project, allow_mixed=True)) == 2
    assert len(load_cohorts(project, ["real"])) == 1
