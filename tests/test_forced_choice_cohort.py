"""Forced-choice cohorts (issue 41, parts 3 and 4): stored as a cohort of their own kind, added with
every guard of a rating cohort, shipped as a SIMULATED cohort, analysed by the report's own step."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import hlstudy as hl
from conftest import REPO, shipped_root
from hlstudy import atomic
from hlstudy.characters import CHAR_IDS
from hlstudy.cli import main
from hlstudy.cohorts.folders import CohortError, select_cohorts, select_forced_choice
from hlstudy.cohorts.forced_choice import load_forced_choice_cohort
from hlstudy.cohorts.intake import PersonalDataError, add_cohort
from hlstudy.cohorts.overview import cohort_overview
from hlstudy.cohorts.simulate_forced_choice import (
    SIMULATED_FORCED_CHOICE,
    ForcedChoiceParameters,
    simulated_answers,
    write_simulated_forced_choice,
)
from hlstudy.errors import InputFileError
from hlstudy.paths import ProjectPaths


@pytest.fixture
def project(tmp_path) -> ProjectPaths:
    root = tmp_path / "project"
    shutil.copytree(REPO / "questionnaires", root / "questionnaires")
    (root / "ratings").mkdir()
    return ProjectPaths.at(root)


def _answers_file(path: Path, n_raters: int = 4, seed: int = 5, confidence: bool = True) -> pd.DataFrame:
    """A long table of answers (what a lab's own platform exports): rater, stimulus, source, answer
    and a 1-7 confidence; every rater judges 20 drawings of 10 characters."""
    rng = np.random.default_rng(seed)
    rows = [{"rater": f"L{r:02d}", "stimulus": f"{source}-{char}", "source": source,
             "answer": "human" if rng.random() < (0.7 if source == "human" else 0.55) else "robot",
             **({"confidence": int(rng.integers(1, 8))} if confidence else {})}
            for r in range(n_raters) for char in CHAR_IDS[:10] for source in ("robot", "human")]
    frame = pd.DataFrame(rows)
    frame.to_csv(path, index=False)
    return frame


# ---------------------------------------------------------------- storage and the shipped cohort
def test_the_shipped_simulated_cohort_is_the_simulators_output_byte_for_byte(tmp_path):
    written = write_simulated_forced_choice(ProjectPaths.at(tmp_path))
    for path in written:
        assert path.read_bytes() == (REPO / "ratings" / SIMULATED_FORCED_CHOICE / path.name).read_bytes(), path.name
    toml = (REPO / "ratings" / SIMULATED_FORCED_CHOICE / "cohort.toml").read_text()
    assert 'kind = "forced-choice"' in toml and "simulated = true" in toml and "not calibrated" in toml
    assert (REPO / "ratings" / SIMULATED_FORCED_CHOICE / "answers.csv").read_text().startswith("data,rater")


def test_the_simulator_is_seeded_balanced_and_links_the_robot_answers_to_the_rated_characters():
    a, b = simulated_answers(), simulated_answers()
    pd.testing.assert_frame_equal(a, b)
    assert len(a) == 20 * 104 and a.groupby("rater")["stimulus"].nunique().eq(104).all()
    assert a.groupby("source").size().to_dict() == {"human": 1040, "robot": 1040}
    human = (a["answer"] == "human").groupby(a["source"]).mean()
    assert 0.6 < human["human"] < 0.78 and 0.5 < human["robot"] < 0.66  # intercept 0.9, robot -0.6 on the logit
    assert a["confidence"].between(0, 100).all() and (a["trial"].groupby(a["rater"]).nunique() == 104).all()
    other = simulated_answers(ForcedChoiceParameters(seed=1))
    assert not a["answer"].equals(other["answer"])


def test_load_forced_choice_gives_tidy_answers_with_their_provenance():
    answers = hl.load_forced_choice()
    assert answers.attrs["hlstudy"].simulated and answers.attrs["hlstudy"].cohorts == (SIMULATED_FORCED_CHOICE,)
    assert set(answers["answer"].unique()) == {0, 1} and set(answers["answer_text"]) == {"human", "robot"}
    assert (answers["answer"] == (answers["answer_text"] == "human")).all()
    assert answers["char_id"].cat.categories.tolist() == list(CHAR_IDS)
    assert answers["rater_key"].str.startswith(f"{SIMULATED_FORCED_CHOICE}/").all()
    with pytest.raises(CohortError, match="'simulated-paper' is a rating cohort"):
        hl.load_forced_choice(["simulated-paper"])
    with pytest.raises(CohortError, match="'simulated-forced-choice' is a forced-choice cohort"):
        hl.load_ratings(["simulated-forced-choice"])


def test_rating_analyses_never_read_a_forced_choice_cohort():
    paths = ProjectPaths.discover()
    assert select_cohorts(paths).names == ("simulated-paper",)
    assert select_cohorts(paths, kind="forced-choice").names == (SIMULATED_FORCED_CHOICE,)
    overview, problems = cohort_overview(paths)
    assert problems == [] and overview.set_index("cohort")["kind"].to_dict() == {
        SIMULATED_FORCED_CHOICE: "forced-choice", "simulated-paper": "rating"}
    assert overview.set_index("cohort").loc[SIMULATED_FORCED_CHOICE, "answers"] == 2080


def test_cohort_list_shows_each_cohorts_kind(capsys):
    assert main(["--root", str(shipped_root()), "cohort", "list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:3] == ["cohort", "kind", "simulated"]
    assert lines[1].split()[:5] == [SIMULATED_FORCED_CHOICE, "forced-choice", "SIMULATED", "20", "52"]


# ---------------------------------------------------------------- adding a cohort
def test_a_long_table_reaches_answers_csv_exactly_with_its_confidence_on_0_to_100(project, tmp_path):
    source = _answers_file(tmp_path / "answers.csv")
    report = hl.add_forced_choice_cohort(project, tmp_path / "answers.csv", "lab-fc", raw_min=1, raw_max=7)
    assert (report.n_raters, report.n_ratings, report.n_missing, report.kind) == (4, 80, 0, "forced-choice")
    assert "answers judged human: " + str(int((source["answer"] == "human").sum())) + " of 80" in report.summary()
    stored = pd.read_csv(project.ratings / "lab-fc" / "answers.csv")
    assert stored[["rater", "stimulus", "source", "answer"]].equals(source[["rater", "stimulus", "source", "answer"]])
    assert stored["char_id"].tolist() == [s.split("-", 1)[1] for s in source["stimulus"]]
    assert np.allclose(stored["confidence"], 100 * (source["confidence"] - 1) / 6)
    assert (project.ratings / "lab-fc" / ".gitignore").read_text().strip().endswith("*")
    loaded = hl.load_forced_choice(project=project)
    assert not loaded.attrs["hlstudy"].simulated and loaded["answer"].sum() == (source["answer"] == "human").sum()


def test_a_rater_answering_one_drawing_twice_is_refused_naming_both_rows(project, tmp_path):
    frame = _answers_file(tmp_path / "a.csv")
    pd.concat([frame, frame.iloc[[3]]]).to_csv(tmp_path / "a.csv", index=False)
    with pytest.raises(InputFileError, match=r"a.csv, row 4, column 'answer'.*rater 'L00' answered the stimulus "
                                             r"'human-A_Lowercase' more than once \(row 4, row 81\)"):
        hl.add_forced_choice_cohort(project, tmp_path / "a.csv", "lab-fc", raw_min=1, raw_max=7)
    assert list(project.ratings.iterdir()) == []


@pytest.mark.parametrize(("change", "message"), [
    (lambda f: f.assign(answer=f["answer"].where(f.index != 6, "maybe")),
     r"a.csv, row 7, column 'answer': answer 'maybe' is neither 'human' nor 'robot'"),
    (lambda f: f.assign(source=f["source"].where(f.index != 20, "human")),
     r"a.csv, row 21, column 'source': the stimulus 'robot-A_Uppercase' is 'human' here but 'robot'"),
    (lambda f: f.assign(confidence=f["confidence"].where(f.index != 9, 9)),
     r"a.csv, row 10, column 'confidence': 1 confidence value outside the confidence range \[1, 7\]"),
    (lambda f: f.assign(stimulus=f["stimulus"].where(f.index != 2, "drawing-12")),
     r"a.csv, row 3, column 'stimulus': the stimulus 'drawing-12' names no character; add a char_id column"),
])
def test_a_wrong_value_names_its_file_row_and_column(project, tmp_path, change, message):
    change(_answers_file(tmp_path / "a.csv")).to_csv(tmp_path / "a.csv", index=False)
    with pytest.raises(InputFileError, match=message):
        hl.add_forced_choice_cohort(project, tmp_path / "a.csv", "lab-fc", raw_min=1, raw_max=7)
    assert list(project.ratings.iterdir()) == []


def test_confidence_without_a_range_asks_for_the_scales_ends(project, tmp_path):
    _answers_file(tmp_path / "a.csv")
    with pytest.raises(CohortError, match="give the confidence scale's ends with --raw-min and --raw-max"):
        hl.add_forced_choice_cohort(project, tmp_path / "a.csv", "lab-fc")
    _answers_file(tmp_path / "b.csv", confidence=False)
    assert hl.add_forced_choice_cohort(project, tmp_path / "b.csv", "lab-fc").n_ratings == 80


def test_personal_rater_ids_are_refused_or_replaced_and_never_written(project, tmp_path):
    frame = _answers_file(tmp_path / "a.csv")
    frame["rater"] = frame["rater"].map({f"L{r:02d}": f"rater{r}@uni.example" for r in range(4)})
    frame.to_csv(tmp_path / "a.csv", index=False)
    with pytest.raises(PersonalDataError) as refused:
        hl.add_forced_choice_cohort(project, tmp_path / "a.csv", "lab-fc", raw_min=1, raw_max=7)
    assert "@uni.example" not in str(refused.value) and "nothing was written" in str(refused.value)
    assert list(project.ratings.iterdir()) == []
    key = tmp_path / "key.csv"
    report = hl.add_forced_choice_cohort(project, tmp_path / "a.csv", "lab-fc", raw_min=1, raw_max=7,
                                         drop_personal=True, key_out=key)
    assert report.n_raters == 4
    written = "".join(p.read_text() for p in (project.ratings / "lab-fc").iterdir())
    assert "uni.example" not in written and "R001" in written
    assert pd.read_csv(key)["pseudonym"].tolist() == ["R001", "R002", "R003", "R004"]


def test_the_same_export_twice_is_refused_unless_allowed(project, tmp_path):
    _answers_file(tmp_path / "a.csv")
    hl.add_forced_choice_cohort(project, tmp_path / "a.csv", "lab-fc", raw_min=1, raw_max=7)
    shutil.copy(tmp_path / "a.csv", tmp_path / "copy.csv")
    with pytest.raises(CohortError, match="'lab-fc' already holds this export or the same raters' answers"):
        hl.add_forced_choice_cohort(project, tmp_path / "copy.csv", "lab-fc-2", raw_min=1, raw_max=7)
    report = hl.add_forced_choice_cohort(project, tmp_path / "copy.csv", "lab-fc-2", raw_min=1, raw_max=7,
                                         allow_duplicate=True)
    assert "do not analyse the two cohorts together" in report.warnings[0]


def test_a_failed_write_leaves_the_old_cohort_whole(project, tmp_path, monkeypatch):
    _answers_file(tmp_path / "old.csv", n_raters=2)
    hl.add_forced_choice_cohort(project, tmp_path / "old.csv", "lab-fc", raw_min=1, raw_max=7)
    before = {p.name: p.read_bytes() for p in (project.ratings / "lab-fc").iterdir()}
    _answers_file(tmp_path / "new.csv", n_raters=5, seed=6)

    def killed(*args, **kwargs):
        raise OSError("killed while swapping")

    monkeypatch.setattr("hlstudy.cohorts.folders.commit_folder", killed)
    with pytest.raises(OSError, match="killed"):
        hl.add_forced_choice_cohort(project, tmp_path / "new.csv", "lab-fc", raw_min=1, raw_max=7, replace=True)
    assert {p.name: p.read_bytes() for p in (project.ratings / "lab-fc").iterdir()} == before
    atomic.remove_leftovers(project.ratings)
    assert sorted(p.name for p in project.ratings.iterdir() if not p.name.startswith(".hlstudy.lock")) == ["lab-fc"]


def test_a_simulated_mark_is_kept_and_a_real_looking_file_stays_real(project, tmp_path):
    frame = _answers_file(tmp_path / "a.csv")
    frame.insert(0, "data", "SIMULATED")
    frame.to_csv(tmp_path / "a.csv", index=False)
    report = hl.add_forced_choice_cohort(project, tmp_path / "a.csv", "sim-fc", raw_min=1, raw_max=7)
    assert report.simulated and "SIMULATED: the file carries hlstudy's data = SIMULATED mark" in report.summary()
    assert hl.load_forced_choice(["sim-fc"], project=project).attrs["hlstudy"].simulated
    with pytest.raises(CohortError, match="reserved for a shipped SIMULATED cohort"):
        hl.add_forced_choice_cohort(project, tmp_path / "a.csv", "simulated-forced-choice", raw_min=1, raw_max=7)


def test_a_hand_edited_answers_csv_is_refused_where_it_was_edited(project, tmp_path):
    _answers_file(tmp_path / "a.csv")
    hl.add_forced_choice_cohort(project, tmp_path / "a.csv", "lab-fc", raw_min=1, raw_max=7)
    path = project.ratings / "lab-fc" / "answers.csv"
    stored = pd.read_csv(path)
    stored.loc[4, "answer"] = "Human?"
    stored.to_csv(path, index=False)
    with pytest.raises(InputFileError, match=r"answers.csv, row 5, column 'answer': answer 'Human\?'"):
        load_forced_choice_cohort(project.ratings / "lab-fc")
    overview, problems = cohort_overview(project)
    assert overview.empty and "row 5, column 'answer'" in problems[0]


def test_each_task_refuses_the_others_export_with_the_command_that_reads_it(project, tmp_path, capsys):
    _answers_file(tmp_path / "a.csv")
    with pytest.raises(InputFileError, match=r"a.csv: this is a forced-choice export .* --task forced-choice"):
        add_cohort(project, tmp_path / "a.csv", "as-ratings", 0, 100)
    export = tmp_path / "export.csv"
    export.write_text("rater,character,value\nP1,A_Uppercase,0.8\nP1,b_lower,0.2\n")
    with pytest.raises(InputFileError, match="no stimulus column"):
        hl.add_forced_choice_cohort(project, export, "fc")
    jspsych = tmp_path / "fc.csv"
    jspsych.write_text('"trial_type","phase","participant","stimulus_id","character","source","answer","response"\n'
                       '"html-button-response","choice","P1","robot-A_Uppercase","A_Uppercase","robot","human","0"\n')
    with pytest.raises(InputFileError, match=r"add it with `hlstudy cohort add DATA --task forced-choice"):
        add_cohort(project, jspsych, "as-ratings", 0, 100)
    assert main(["--root", str(project.root), "cohort", "add", str(tmp_path / "a.csv"), "--name", "x", "--task",
                 "forced-choice", "--clip", "--raw-min", "1", "--raw-max", "7"]) == 2
    assert "--clip: not for --task forced-choice" in capsys.readouterr().err


def test_remove_restore_and_rename_work_on_a_forced_choice_cohort(project, tmp_path, capsys):
    _answers_file(tmp_path / "a.csv")
    hl.add_forced_choice_cohort(project, tmp_path / "a.csv", "lab-fc", raw_min=1, raw_max=7)
    root = ["--root", str(project.root), "cohort"]
    assert main([*root, "rename", "lab-fc", "lab-fc-2027"]) == 0
    assert "renamed cohort 'lab-fc' to 'lab-fc-2027' (real): 4 raters, 80 answers" in capsys.readouterr().out
    assert load_forced_choice_cohort(project.ratings / "lab-fc-2027").meta.kind == "forced-choice"
    assert main([*root, "remove", "lab-fc-2027", "--yes"]) == 0
    assert main([*root, "restore", "lab-fc-2027"]) == 0
    assert "restored cohort 'lab-fc-2027' (real)" in capsys.readouterr().out.splitlines()[-1]
    assert len(hl.load_forced_choice(project=project)) == 80


def test_cohort_add_task_forced_choice_prints_what_it_read_without_number_slips(project, tmp_path, capsys):
    from conftest import wording_slips

    _answers_file(tmp_path / "a.csv", n_raters=1)
    assert main(["--root", str(project.root), "cohort", "add", str(tmp_path / "a.csv"), "--name", "lab-fc",
                 "--task", "forced-choice", "--raw-min", "1", "--raw-max", "7"]) == 0
    said = capsys.readouterr().out
    assert said.startswith("forced-choice cohort 'lab-fc' (real; long): 1 rater, 10 characters, 20 answers")
    assert wording_slips(said) == []


# ---------------------------------------------------------------- the report's selection and step
def test_the_shipped_forced_choice_cohort_stays_out_of_a_report_on_real_ratings(project, tmp_path):
    from conftest import slider_export

    shutil.copytree(REPO / "ratings" / SIMULATED_FORCED_CHOICE, project.ratings / SIMULATED_FORCED_CHOICE)
    add_cohort(project, slider_export(tmp_path / "real.csv"), "lab-real", 0, 100)
    ratings = select_cohorts(project)
    chosen, why = select_forced_choice(project, None, False, ratings)
    assert chosen is None and "left out: the rating cohorts are real" in why
    chosen, _ = select_forced_choice(project, [SIMULATED_FORCED_CHOICE], False, ratings)
    assert chosen.names == (SIMULATED_FORCED_CHOICE,)
    _answers_file(tmp_path / "a.csv")
    hl.add_forced_choice_cohort(project, tmp_path / "a.csv", "lab-fc", raw_min=1, raw_max=7)
    chosen, _ = select_forced_choice(project, None, False, ratings)
    assert chosen.names == ("lab-fc",) and chosen.left_out == (SIMULATED_FORCED_CHOICE,)


def test_the_report_step_writes_its_tables_figure_and_section_marked_simulated(tmp_path, dataset_dir):
    from hlstudy.report import run_report
    from hlstudy.report.steps import forced_choice

    out = tmp_path / "figures"
    assert run_report(ProjectPaths.at(shipped_root(), dataset_dir), out, steps=(forced_choice.STEP,),
                      argv=["hlstudy", "report"]) == 0
    report = (out / "report.md").read_text()
    section = report[report.index("### Human or robot?"):report.index("## Steps and their outputs")]
    assert "SIMULATED DATA: the forced-choice answers below" in section
    assert "robot drawings 605 of 1040 (58.2%); human drawings 713 of 1040 (68.6%)" in section
    assert "`lme4::glmer(answer ~ source + (1 | rater) + (1 | stimulus), data = answers, family = binomial)`" in section
    assert "Forced-choice cohorts analysed: simulated-forced-choice." in report
    shares = pd.read_csv(out / "forced_choice_shares.csv")
    assert (shares["data"] == "SIMULATED").all() and len(shares) == 52
    answers = hl.load_forced_choice()
    robot = answers[answers["source"] == "robot"].groupby("char_id", observed=True)["answer"].sum()
    assert shares.set_index("char_id")["robot_judged_human"].to_dict() == robot.to_dict()
    payload = json.loads((out / "forced_choice.json").read_text())
    model = hl.glmer("answer ~ source + (1 | rater) + (1 | stimulus)", answers, family="binomial")
    assert payload["odds_ratio"] == pytest.approx(np.exp(model.fixed.loc["sourcerobot", "estimate"]), rel=1e-12)
    assert (out / "forced_choice.png").is_file() and (out / "forced_choice.pdf").is_file()
    assert "SIMULATED" in (out / "forced_choice_model.md").read_text().splitlines()[0]


def test_the_command_writes_the_report_steps_files(tmp_path, dataset_dir, capsys):
    """`hlstudy forced-choice --out` and the report's step: the same tables, value for value."""
    from hlstudy.report import run_report
    from hlstudy.report.steps import forced_choice

    root = ["--root", str(shipped_root()), "--data-dir", str(dataset_dir)]
    assert main([*root, "forced-choice", "--out", str(tmp_path / "command")]) == 0
    assert run_report(ProjectPaths.at(shipped_root(), dataset_dir), tmp_path / "report", steps=(forced_choice.STEP,),
                      argv=["hlstudy", "report"]) == 0
    tables = sorted(p.name for p in (tmp_path / "command").glob("forced_choice_*.csv"))
    assert len(tables) == 4
    for name in tables:
        assert (tmp_path / "command" / name).read_bytes() == (tmp_path / "report" / name).read_bytes(), name
    capsys.readouterr()
    assert main([*root, "forced-choice", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["simulated"] and payload["judged_human"]["robot"] == {"judged_human": 605, "n": 1040,
                                                                         "share": 605 / 1040}
    assert main([*root, "forced-choice"]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("SIMULATED DATA. Judged human, per character and source")
    assert "Human demonstration: judged human % [95% CI]" in printed
