"""Personal data: refused by column name and by content, never written with --drop-personal."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hlstudy.characters import CHAR_IDS
from hlstudy.cohorts.folders import load_cohort
from hlstudy.cohorts.formats import ReadOptions
from hlstudy.cohorts.intake import Metadata, PersonalDataError, add_cohort
from hlstudy.cohorts.personal import personal_kind_of_name, personal_kind_of_value, pseudonyms
from hlstudy.paths import ProjectPaths

REPO = Path(__file__).resolve().parents[1]
FIXTURES = Path(__file__).resolve().parent / "fixtures" / "exports"
# Every name the audit found copied verbatim into a cohort, and a few more.
PERSONAL_COLUMNS = ["IPAddress", "IP Address", "LocationLatitude", "ResponseId", "RecipientEmail",
                    "RecipientFirstName", "E-Mail Address", "Participant Name", "Adresse", "Nom", "Prénom", "Vorname",
                    "DOB", "Date of birth", "postal code", "user_email", "Courriel", "Handynummer", "Email",
                    "PROLIFIC_PID", "Telefonnummer", "Straße"]
PERSONAL_VALUES = {"e-mail": "jane.doe@example.org", "phone": "+44 117 496 0123", "IP address": "203.0.113.9"}


@pytest.fixture
def project(tmp_path) -> ProjectPaths:
    (tmp_path / "questionnaires").mkdir()
    shutil.copy(REPO / "questionnaires" / "codebook.toml", tmp_path / "questionnaires" / "codebook.toml")
    return ProjectPaths.at(tmp_path)


def _ratings(n_raters: int = 3) -> pd.DataFrame:
    rng = np.random.default_rng(3)
    return pd.DataFrame({"rater": np.repeat([f"P{i}" for i in range(n_raters)], 52),
                         "character": np.tile(CHAR_IDS, n_raters), "value": rng.uniform(0, 100, 52 * n_raters)})


def _folder_text(project: ProjectPaths) -> str:
    return "".join(p.read_text(encoding="utf-8") for p in project.ratings.rglob("*") if p.is_file())


@pytest.mark.parametrize("column", PERSONAL_COLUMNS)
def test_every_personal_column_name_is_recognised(column):
    assert personal_kind_of_name(column) is not None, column


def test_personal_names_and_values_are_refused_and_never_written(project, tmp_path):
    frame = _ratings()
    for k, column in enumerate(PERSONAL_COLUMNS):
        frame[column] = f"secret-{k:02d}"
    frame["comment"] = ""  # a harmless name hiding personal values
    frame.loc[5, "comment"] = f"mail me at {PERSONAL_VALUES['e-mail']}"
    frame.loc[7, "comment"] = PERSONAL_VALUES["phone"]
    frame.loc[9, "comment"] = PERSONAL_VALUES["IP address"]
    source = tmp_path / "export.csv"
    frame.to_csv(source, index=False)
    with pytest.raises(PersonalDataError) as info:
        add_cohort(project, source, "lab", 0, 100)
    message = str(info.value)
    for column in PERSONAL_COLUMNS:
        assert repr(column) in message, column
    assert "in 'comment' (e-mail" in message and "first at row 6" in message
    assert "secret-" not in message and PERSONAL_VALUES["e-mail"] not in message
    assert not project.ratings.exists() or not any(project.ratings.iterdir())

    add_cohort(project, source, "lab", 0, 100, drop_personal=True)
    written = _folder_text(project)
    for needle in ["secret-", *PERSONAL_VALUES.values(), *PERSONAL_COLUMNS, "comment"]:
        assert needle not in written, needle
    assert len(load_cohort(project.ratings / "lab").ratings) == 156


def test_personal_rater_ids_become_pseudonyms_in_ratings_and_questionnaire(project, tmp_path):
    frame = _ratings(3)
    emails = {"P0": "zoe@example.org", "P1": "adam@example.org", "P2": "kim@example.org"}
    frame["rater"] = frame["rater"].map(emails)
    source = tmp_path / "export.csv"
    frame.to_csv(source, index=False)
    q = tmp_path / "q.csv"
    q.write_text("participant,Email,q_position,q_trust\nkim@example.org,kim@example.org,4,5\n"
                 "zoe@example.org,zoe@example.org,2,3\n")
    with pytest.raises(PersonalDataError, match="in 'rater' \\(e-mail"):
        add_cohort(project, source, "lab", 0, 100, questionnaire=q)
    report = add_cohort(project, source, "lab", 0, 100, questionnaire=q, drop_personal=True)
    assert "pseudonyms R001" in report.summary()
    cohort = load_cohort(project.ratings / "lab")
    assert sorted(cohort.ratings["rater"].unique()) == ["R001", "R002", "R003"]  # zoe, adam, kim
    answers = pd.read_csv(project.ratings / "lab" / "questionnaire.csv").set_index("rater")
    assert answers.loc["R003", "q_position"] == 4 and answers.loc["R001", "q_trust"] == 3
    assert "@" not in _folder_text(project) and "Email" not in _folder_text(project)


def test_a_file_named_after_its_personal_participant_id_is_recorded_under_the_pseudonym(project, tmp_path):
    """A browser experiment's download carries the participant id in its name (here a
    Prolific id); the cohort's provenance must not."""
    prolific = "5f3e2a1b9c8d7e6f5a4b3c2d"
    frame = _ratings(1).assign(rater=prolific)
    source = tmp_path / f"hlstudy-rating_{prolific}.csv"
    frame.to_csv(source, index=False)
    with pytest.raises(PersonalDataError, match="platform id"):
        add_cohort(project, source, "web", 0, 100)
    add_cohort(project, source, "web", 0, 100, drop_personal=True)
    written = _folder_text(project)
    assert prolific not in written and '"name": "hlstudy-rating_R001.csv"' in written


def test_qualtrics_ids_and_metadata_never_reach_the_folder(project):
    add_cohort(project, FIXTURES / "qualtrics_legacy.tsv", "lab", 0, 1, drop_personal=True, declare_real="test",
               reading=ReadOptions(questionnaire_map=FIXTURES / "qualtrics.questionnaire-map.csv"))
    written = _folder_text(project)
    for needle in ("R_0", "192.0.2", "48.85", "IPAddress", "ResponseId", "LocationLatitude"):
        assert needle not in written, needle


def test_notes_with_personal_data_are_refused_then_redacted(project, tmp_path):
    source = tmp_path / "export.csv"
    _ratings().to_csv(source, index=False)
    metadata = Metadata(notes="questions to ann@example.org, +33 1 23 45 67 89")
    with pytest.raises(PersonalDataError, match="'--notes'"):
        add_cohort(project, source, "lab", 0, 100, metadata=metadata)
    add_cohort(project, source, "lab", 0, 100, metadata=metadata, drop_personal=True)
    notes = load_cohort(project.ratings / "lab").meta.notes
    assert notes == "questions to [removed], [removed]"


def test_pseudonyms_follow_first_appearance():
    assert pseudonyms(["c", "a", "c", "b"]) == {"c": "R001", "a": "R002", "b": "R003"}
    assert pseudonyms(str(i) for i in range(1500))["1499"] == "R1500"


@pytest.mark.slow
def test_no_column_of_the_fixtures_data_is_mistaken_for_personal_data():
    from hlstudy.cohorts.formats import read_export

    for source in ("jspsych", "psychopy", "jspsych_jatos.txt"):
        assert read_export(FIXTURES / source).findings == (), source
    assert read_export(REPO / "ratings" / "simulated-paper" / "ratings.csv").findings == ()


@given(st.one_of(st.floats(allow_nan=False, allow_infinity=False), st.integers(-10**15, 10**15),
                 st.datetimes().map(lambda d: d.isoformat(sep=" ")),
                 st.datetimes().map(lambda d: d.strftime("%d/%m/%Y %H:%M")),
                 st.lists(st.integers(0, 60), min_size=2, max_size=6).map(lambda xs: "-".join(f"{x}.0" for x in xs))))
def test_numbers_times_and_node_ids_are_not_personal(value):
    assert personal_kind_of_value(str(value)) is None
