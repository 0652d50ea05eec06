"""`hlstudy experiment build`: the jsPsych 8 rating experiment, run in a real headless
Chromium by three scripted participants whose data go through `hlstudy cohort add` and
`hlstudy report` (issue 17)."""

from __future__ import annotations

import io
import json
import re
import shutil
import sys
import tarfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from experiment_browser import browser_or_skip, chromium, serve, take_part, wait_for_download, waiting

from conftest import shipped_root
from hlstudy.characters import CHAR_IDS
from hlstudy.cli import main
from hlstudy.cohorts.folders import load_cohort
from hlstudy.cohorts.questionnaires import read_codebook
from hlstudy.experiment import trial_order
from hlstudy.experiment.build import (
    ExperimentError,
    Texts,
    data_file_name,
    default_consent,
    experiment_files,
    questionnaire_pages,
    unedited_placeholders,
)
from hlstudy.experiment.jspsych import PACKAGES, JsPsychError, integrity_of, jspsych_files
from hlstudy.experiment.order import PRACTICE_SEED

SHIPPED = shipped_root()  # the session's scratch project: only what the repository ships

REPO = Path(__file__).resolve().parents[1]
PARTICIPANTS = ("P01", "lab-b_07", "Zoë-3")  # an underscore, a hyphen, a non-ASCII letter
#: Ids whose order the browser's shuffle gives beside Python's: empty, long, emoji, CJK, spaces.
MORE_IDS = ("", "0", "P-00ff17", "x" * 500, "🙂 rater", "評価者-12", "PROLIFIC 5f3e2a",
            *(f"R{k:03d}" for k in range(200)))


@pytest.fixture(scope="module")
def codebook():
    return read_codebook(REPO / "questionnaires" / "codebook.toml")


@pytest.fixture(scope="module")
def stimuli(tmp_path_factory, dataset_dir) -> Path:
    """The 52 published trajectories as small GIFs (the stimulus step is tested elsewhere)."""
    out = tmp_path_factory.mktemp("stimuli")
    assert main(["--root", str(SHIPPED), "--data-dir", str(dataset_dir), "stimuli", "--out", str(out), "--size", "200",
                 "--fps", "10"]) == 0
    return out


@pytest.fixture(scope="module")
def experiment(tmp_path_factory, stimuli) -> Path:
    """Built with a lab's consent text that gives a contact e-mail address (which must not
    reach the data, or `cohort add` would rightly refuse them as personal)."""
    out = tmp_path_factory.mktemp("experiment")
    consent = out.parent / "consent.html"
    consent.write_text("<h2>Robot handwriting</h2><p>Questions: robot.lab@uni.example, +44 20 7946 0958.</p>")
    # Continue not held back by the drawings, so that 3 participants take seconds, not minutes
    # (the default wait is tested on its own below)
    assert main(["--root", str(SHIPPED), "experiment", "build", "--stimuli", str(stimuli), "--out", str(out),
                 "--practice", "2", "--consent", str(consent), "--no-wait-for-drawing"]) == 0
    return out


def _positions(k: int) -> dict[str, int]:
    """Participant k's scripted slider positions: seeded, with both ends of the scale."""
    values = np.random.default_rng(1700 + k).integers(0, 101, len(CHAR_IDS))
    values[k], values[k + 10] = 0, 100
    return dict(zip(CHAR_IDS, values.tolist(), strict=True))


def _answers(k: int, codebook) -> dict[str, int]:
    likert = [c for c, item in codebook.items() if item.kind == "likert"]
    return {item: 1 + (i + k) % 5 for i, item in enumerate(likert)}


def _about_me(k: int) -> dict[str, str]:
    return {"age": str(21 + 17 * k), "gender": ("Female", "Non-binary", "Prefer not to say")[k]}


# ---------------------------------------------------------------- without a browser
@pytest.mark.slow
def test_the_built_folder_holds_page_procedure_stimuli_and_pinned_jspsych(experiment, codebook):
    for name in ("index.html", "experiment.js", "config.js", "experiment.css", "experiment.json", "HOW-TO-RUN.md",
                 "stimuli/stimuli.json", "stimuli/A_Uppercase.gif", "jspsych/jspsych.js", "jspsych/LICENSE.txt",
                 "jspsych/plugin-html-slider-response.js", "jspsych/plugin-survey-likert.js", "jspsych/versions.json"):
        assert (experiment / name).is_file(), name
    config = json.loads((experiment / "config.js").read_text().split("= ", 1)[1].rstrip().rstrip(";"))
    assert config["characters"] == list(CHAR_IDS) and len(config["stimuli"]) == 52
    # practice on stimuli of their own (human demonstrations the robot draws), never a rated one
    assert [p["id"] for p in config["practice"]] == ["practice-1", "practice-2"]
    assert all((experiment / "stimuli" / p["file"]).is_file() and p["duration_ms"] > 0 for p in config["practice"])
    assert {p["file"] for p in config["practice"]}.isdisjoint(s["file"] for s in config["stimuli"].values())
    described = json.loads((experiment / "experiment.json").read_text())["practice"]
    sources = [p["from"].split(" (")[0].removeprefix("human demonstration of ") for p in described]
    assert sources == trial_order(PRACTICE_SEED, list(CHAR_IDS))[:2]
    assert config["slider"]["labels"] == ["original font", "human writing"]
    assert [i["item"] for p in config["questionnaire"] for i in p["items"]] == [
        c for c, item in codebook.items() if item.kind == "likert"]
    assert config["demographics"]["items"] == ["age", "gender"]
    assert "robot.lab@uni.example" in config["texts"]["consent"]
    licence = (experiment / "jspsych" / "LICENSE.txt").read_text()
    assert "MIT License" in licence and "jspsych 8.2.3" in licence and "plugin-survey-likert 2.1.0" in licence
    versions = json.loads((experiment / "jspsych" / "versions.json").read_text())
    assert [(v["name"], v["version"]) for v in versions] == [(p.name, p.version) for p in PACKAGES]
    assert b"jsPsych 8.2.3" in (experiment / "index.html").read_bytes()


def test_the_same_inputs_build_the_same_bytes(stimuli, codebook):
    from hlstudy.experiment.stimulus_folder import read_stimulus_folder

    files, about = read_stimulus_folder(stimuli)
    jspsych = jspsych_files()
    one = experiment_files(files, about, codebook, jspsych, texts=Texts(consent=default_consent()))
    two = experiment_files(files, about, codebook, jspsych, texts=Texts(consent=default_consent()))
    assert one == two
    assert b"<!--" not in one["config.js"] and b"[Title of the study]" in one["config.js"]  # notes to the lab left out
    with pytest.raises(ExperimentError, match="--practice 3: the stimulus set has 2 practice stimuli .* choose 0 to 2"):
        experiment_files(files, about, codebook, jspsych, texts=Texts(consent="x"), practice=3)
    del files["B_Lowercase.gif"]
    with pytest.raises(ExperimentError, match=r"stimulus of B_Lowercase \(B_Lowercase.gif\) is missing"):
        experiment_files(files, about, codebook, jspsych, texts=Texts(consent="x"))


def test_a_tarball_that_is_not_the_pinned_release_is_refused(tmp_path):
    from hlstudy.experiment.jspsych import cache_dir

    folder = tmp_path / "tgz"
    folder.mkdir()
    jspsych_files()  # fetched once into the cache
    for package in PACKAGES:
        shutil.copy(cache_dir() / package.tarball_name, folder / package.tarball_name)
    assert set(jspsych_files(source=folder)) >= {"jspsych.js", "plugin-survey-likert.js", "LICENSE.txt"}
    forged = io.BytesIO()
    with tarfile.open(fileobj=forged, mode="w:gz") as archive:
        info = tarfile.TarInfo("package/dist/index.browser.min.js")
        info.size = 5
        archive.addfile(info, io.BytesIO(b"evil;"))
    (folder / PACKAGES[2].tarball_name).write_bytes(forged.getvalue())
    with pytest.raises(JsPsychError, match=r"is not @jspsych/plugin-html-slider-response 2.1.0: its sha512 "
                                           rf"integrity is {re.escape(integrity_of(forged.getvalue()))}"):
        jspsych_files(source=folder)
    (folder / PACKAGES[0].tarball_name).unlink()
    with pytest.raises(JsPsychError, match="jspsych-8.2.3.tgz is missing"):
        jspsych_files(source=folder)


def test_likert_pages_need_answer_labels(tmp_path, codebook):
    text = (REPO / "questionnaires" / "codebook.toml").read_text()
    bare = tmp_path / "codebook.toml"
    bare.write_text(text.replace('anchors = ["Strongly disagree"', '# anchors = ["Strongly disagree"'))
    with pytest.raises(ExperimentError, match="q_position, q_sequence, .* have no answer labels"):
        questionnaire_pages(read_codebook(bare))
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('"Agree", "Strongly agree"]', '"Agree"]'))
    assert main(["--root", str(SHIPPED), "experiment", "build", "--codebook", str(bad), "--out",
                 str(tmp_path / "x")]) == 2
    assert not (tmp_path / "x").exists()
    assert questionnaire_pages(codebook)[1]["items"][3]["prompt"].startswith("Human-like robot motion makes me trust")


def test_the_consent_template_is_printed_and_its_placeholders_flagged(tmp_path, capsys, stimuli):
    assert main(["experiment", "consent"]) == 0
    template = capsys.readouterr().out
    assert template == default_consent() and "[ethics committee, reference number]" in template
    assert "[Title of the study]" in unedited_placeholders(template)
    edited = tmp_path / "consent.html"
    edited.write_text("<h2>Robot handwriting</h2><p>Run by Dr A. B., Lab C; ethics ref. 2027-01.</p>")
    assert unedited_placeholders(edited.read_text()) == []
    out = tmp_path / "experiment"
    assert main(["--root", str(SHIPPED), "experiment", "build", "--stimuli", str(stimuli), "--consent", str(edited),
                 "--out", str(out), "--practice", "0"]) == 0
    captured = capsys.readouterr()
    assert "placeholder" not in captured.err
    assert "0 practice trials (on stimuli never rated), 8 questionnaire items" in captured.out
    assert "ethics ref. 2027-01" in (out / "config.js").read_text()
    (tmp_path / "nothing").mkdir()
    assert main(["--root", str(SHIPPED), "experiment", "build", "--stimuli", str(tmp_path / "nothing"), "--out",
                 str(tmp_path / "y")]) == 2
    assert "no stimuli.json" in capsys.readouterr().err

    # rebuilt from two characters into the same folder: the other 50 stimuli go, a lab's own file stays
    two = tmp_path / "two"
    two.mkdir()
    about = json.loads((stimuli / "stimuli.json").read_text())
    about["characters"] = {c: about["characters"][c] for c in ("B_Uppercase", "I_Lowercase")}
    del about["practice"]  # a lab's own set, without practice stimuli
    (two / "stimuli.json").write_text(json.dumps(about))
    for entry in about["characters"].values():
        shutil.copy(stimuli / entry["file"], two / entry["file"])
    (out / "notes-of-the-lab.txt").write_text("keep me")
    assert main(["--root", str(SHIPPED), "experiment", "build", "--stimuli", str(two), "--consent", str(edited),
                 "--out", str(out), "--practice", "0"]) == 0
    assert "removed 52 files of the earlier build" in capsys.readouterr().out  # 50 stimuli, 2 practice
    assert sorted(p.name for p in (out / "stimuli").iterdir()) == ["B_Uppercase.gif", "I_Lowercase.gif",
                                                                  "stimuli.json"]
    assert (out / "notes-of-the-lab.txt").read_text() == "keep me"
    built = json.loads((out / "experiment.json").read_text())["files"]
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file()
                  and p.name not in (".hlstudy-outputs.json", "notes-of-the-lab.txt")) == built


# ---------------------------------------------------------------- in a real browser
@pytest.fixture(scope="module")
def sessions(experiment, codebook, tmp_path_factory):
    """Three participants, one browser each, through the whole experiment."""
    browser_or_skip()
    downloads = tmp_path_factory.mktemp("downloads")
    shown, digests = {}, {}
    with serve(experiment) as url:
        for k, participant in enumerate(PARTICIPANTS):
            with chromium(downloads) as driver:
                shown[participant] = take_part(driver, url, participant, _positions(k), _answers(k, codebook),
                                               digests=digests if k == 0 else None, demographics=_about_me(k))
                body = driver.page_source
                if k == 0:  # the page's own shuffle for many more ids, while it is open
                    orders = driver.execute_script(
                        "return arguments[0].map(id => window.hlstudyTrialOrder(id, arguments[1]));",
                        list(MORE_IDS), list(CHAR_IDS))
            assert "Thank you for taking part" in body
    files = [wait_for_download(downloads, data_file_name("hlstudy-rating", p)) for p in PARTICIPANTS]
    return downloads, files, shown, dict(zip(MORE_IDS, orders, strict=True)), digests


@pytest.mark.slow
def test_a_video_stimulus_plays_once_and_stops_on_the_whole_character(tmp_path, dataset_dir):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions as ec

    from hlstudy.stimuli import ffmpeg_executable

    browser_or_skip()
    if ffmpeg_executable() is None:
        pytest.skip("no ffmpeg and no imageio-ffmpeg")
    source = tmp_path / "two"
    source.mkdir()
    for name in ("RL_B_Uppercase.csv", "RL_I_Lowercase.csv"):
        shutil.copy(dataset_dir / "generated" / name, source / name)
    assert main(["--root", str(SHIPPED), "stimuli", "--from", str(source), "--format", "webm", "--size", "160",
                 "--fps", "10", "--out", str(tmp_path / "stimuli")]) == 0
    assert main(["--root", str(SHIPPED), "experiment", "build", "--stimuli", str(tmp_path / "stimuli"), "--practice",
                 "0", "--out", str(tmp_path / "experiment")]) == 0
    about = json.loads((tmp_path / "stimuli" / "stimuli.json").read_text())
    with serve(tmp_path / "experiment") as url, chromium(tmp_path / "downloads") as driver:
        driver.get(f"{url}/index.html?participant=V1")
        for label in ("I agree", "Start"):  # Start waits until the stimuli are loaded
            waiting(driver, 10).until(ec.element_to_be_clickable(
                (By.XPATH, f"//button[normalize-space()={label!r}]"))).click()
        video = waiting(driver, 10).until(lambda d: d.find_element(By.CSS_SELECTOR, "video.hlstudy-stimulus"))
        character = Path(video.get_attribute("data-file")).stem
        waiting(driver, 15).until(lambda d: d.execute_script("return arguments[0].ended;", video))
        state = driver.execute_script("const v = arguments[0]; return [v.loop, v.muted, v.currentTime, v.duration,"
                                      " v.videoWidth];", video)
    assert state[:2] == [False, True] and state[4] == 160
    frames = about["characters"][character]["frames"]
    assert state[2] == pytest.approx(state[3]) and state[3] == pytest.approx(frames / 10, abs=0.11)


@pytest.mark.slow
def test_each_participant_sees_every_character_once_in_their_own_seeded_order(sessions):
    _, files, shown, orders, _ = sessions
    assert all(order == trial_order(id_, list(CHAR_IDS)) for id_, order in orders.items())
    for participant in PARTICIPANTS:
        assert shown[participant] == trial_order(participant, list(CHAR_IDS))  # the browser's order = Python's
    assert len({tuple(order) for order in shown.values()}) == 3
    data = pd.read_csv(files[0])
    ratings = data[data["phase"] == "rating"]
    assert ratings["character"].tolist() == shown["P01"] and ratings["trial_order"].tolist() == list(range(1, 53))
    practice = data[data["phase"] == "practice"]
    assert practice["practice_stimulus"].tolist() == ["practice-1", "practice-2"]
    assert practice["character"].isna().all()  # a practice trial shows no rated character
    assert practice["stimulus"].tolist() == ["stimuli/practice-1.gif", "stimuli/practice-2.gif"]
    assert set(data["participant"]) == {"P01"} and (data["rt"][data["phase"] == "rating"] > 0).all()
    assert not data.apply(lambda column: column.astype(str).str.contains("robot.lab@")).any().any()


def test_each_drawing_is_shown_from_the_preloaded_bytes_of_its_own_file(sessions, experiment):
    import hashlib

    *_, digests = sessions
    assert len(digests) == 52
    for character, digest in digests.items():
        assert digest == hashlib.sha256((experiment / "stimuli" / f"{character}.gif").read_bytes()).hexdigest()
    data = pd.read_csv(sessions[1][0])
    assert set(data["stimuli_shown"]) == {"preloaded"}
    rated = data[data["phase"] == "rating"]
    assert (rated["stimulus"] == "stimuli/" + rated["character"] + ".gif").all()  # the file, not its blob address


@pytest.mark.slow
def test_cohort_add_reads_the_saved_csvs_without_a_map_and_the_scores_are_the_slider_positions(
        sessions, codebook, tmp_path, dataset_dir, capsys):
    downloads, _, shown, _, _ = sessions
    root = tmp_path / "project"
    (root / "ratings").mkdir(parents=True)
    shutil.copytree(REPO / "questionnaires", root / "questionnaires")
    assert main(["--root", str(root), "cohort", "add", str(downloads), "--name", "browser-2027", "--format",
                 "jspsych", "--raw-min", "0", "--raw-max", "100"]) == 0
    said = capsys.readouterr().out
    assert "3 raters, 52 characters, 156 ratings" in said and "6 slider trials excluded: practice" in said
    cohort = load_cohort(root / "ratings" / "browser-2027")
    ratings = cohort.ratings.assign(char_id=cohort.ratings["char_id"].astype(str))
    for k, participant in enumerate(PARTICIPANTS):
        mine = ratings[ratings["rater"] == participant].set_index("char_id")
        expected = pd.Series(_positions(k), dtype=float)
        assert np.array_equal(mine["score"].reindex(expected.index).to_numpy(), expected.to_numpy())
        assert mine.sort_values("trial").index.tolist() == shown[participant]
    answers = pd.read_csv(root / "ratings" / "browser-2027" / "questionnaire.csv").set_index("rater")
    for k, participant in enumerate(PARTICIPANTS):
        expected = {**_answers(k, codebook), "age": 21 + 17 * k, "gender": _about_me(k)["gender"]}
        assert answers.loc[participant].to_dict() == expected

    # every step that reads a cohort (the dataset-only ones, the learner above all, are the
    # same whatever was rated and run in tests/test_report.py)
    from hlstudy.paths import ProjectPaths
    from hlstudy.report import run_report
    from hlstudy.report.context import dataset_inputs
    from hlstudy.report.plan import STEPS

    out = root / "figures"
    steps = tuple(s for s in STEPS if s.inputs is not dataset_inputs)
    assert [s.name for s in steps] == ["ratings", "model", "link", "forced_choice", "power", "figures", "paper"]
    assert run_report(ProjectPaths.at(root, dataset_dir), out, steps=steps, cohorts=["browser-2027"],
                      argv=["hlstudy", "report", "--cohort", "browser-2027"]) == 0
    report = (out / "report.md").read_text()
    assert "Rating cohorts analysed: browser-2027" in report and "FAILED" not in report
    assert '"n": 156' in (out / "model.json").read_text()


#: JATOS' documented calls, as its jatos.js provides them to a component (onLoad, workerId,
#: endStudy(resultData)); the result is kept in the page instead of sent to a server.
JATOS_STUB = """window.jatos = {workerId: 4711, onLoad: function (run) { setTimeout(run, 0); },
  submitResultData: function (resultData) { (window.jatosProgress = window.jatosProgress || []).push(resultData);
                                            return Promise.resolve(); },
  endStudy: function (resultData) { window.jatosResult = resultData; return Promise.resolve(); }};"""


@pytest.mark.slow
def test_on_jatos_the_result_goes_to_the_study_and_reads_like_a_download(experiment, codebook, tmp_path, capsys):

    browser_or_skip()
    hosted = tmp_path / "jatos-component"
    shutil.copytree(experiment, hosted)
    (hosted / "jatos.js").write_text(JATOS_STUB)
    with serve(hosted) as url, chromium(tmp_path / "downloads") as driver:
        shown = take_part(driver, url, None, _positions(0), _answers(0, codebook), demographics=_about_me(0))
        result = waiting(driver, 10).until(lambda d: d.execute_script("return window.jatosResult;"))
        progress = driver.execute_script("return window.jatosProgress;")
    assert not any((tmp_path / "downloads").iterdir())  # nothing downloaded: JATOS keeps it
    # issue 38: the data went to JATOS after every trial, so a session that stops leaves them
    assert len(progress) >= 52 and all(copy.startswith('"') for copy in progress)
    halfway = pd.read_csv(io.StringIO(progress[20]))
    assert set(halfway["session_complete"]) == {False} and set(pd.read_csv(io.StringIO(result))["session_complete"]) \
        == {True}
    (tmp_path / "stopped").mkdir()
    (tmp_path / "stopped" / "jatos_stopped.txt").write_text(progress[20])
    export = tmp_path / "jatos_results.txt"
    export.write_text(result)
    root = tmp_path / "project"
    (root / "ratings").mkdir(parents=True)
    shutil.copytree(REPO / "questionnaires", root / "questionnaires")
    assert main(["--root", str(root), "cohort", "add", str(export), "--name", "jatos", "--raw-min", "0",
                 "--raw-max", "100"]) == 0
    assert "format: jsPsych data" in capsys.readouterr().out
    ratings = load_cohort(root / "ratings" / "jatos").ratings
    assert set(ratings["rater"]) == {"jatos-4711"}
    assert ratings.sort_values("trial")["char_id"].astype(str).tolist() == shown == trial_order("jatos-4711",
                                                                                               list(CHAR_IDS))
    assert main(["--root", str(root), "cohort", "add", str(tmp_path / "stopped" / "jatos_stopped.txt"), "--name",
                 "stopped", "--raw-min", "0", "--raw-max", "100", "--allow-duplicate"]) == 0
    said = capsys.readouterr().out
    assert "sessions that stopped before the end: 1" in said
    kept = load_cohort(root / "ratings" / "stopped").ratings
    assert 0 < len(kept) < 52 and set(kept["char_id"].astype(str)) <= set(shown)


@pytest.mark.slow
def test_declining_consent_ends_the_experiment_and_saves_nothing(experiment, tmp_path):
    import time

    from selenium.webdriver.common.by import By

    browser_or_skip()
    downloads = tmp_path / "downloads"
    with serve(experiment) as url, chromium(downloads) as driver:
        driver.get(f"{url}/index.html?participant=NO1")
        driver.find_element(By.XPATH, "//button[normalize-space()='I do not agree']").click()
        time.sleep(1.0)  # time for any download to start
        text = driver.find_element(By.TAG_NAME, "body").text
        assert "nothing was recorded" in text and not driver.find_elements(By.CSS_SELECTOR, ".hlstudy-stimulus")
        kept = driver.execute_script("return Object.keys(window.localStorage);")
    assert list(downloads.iterdir()) == [] and kept == []  # nor kept in the browser's storage


class _Stop(Exception):
    """A participant who leaves half way."""


@pytest.mark.slow
def test_a_session_that_stops_half_way_is_kept_in_the_browser_and_recovered(experiment, codebook, tmp_path, capsys):
    browser_or_skip()
    downloads = tmp_path / "downloads"
    rated: list[str] = []

    def leave_after_five(driver, kind, _selector) -> None:
        if kind == "rating":
            rated.append(kind)
            if len(rated) == 2 + 6:  # two practice trials, then five ratings done and a sixth shown
                raise _Stop

    with serve(experiment) as url, chromium(downloads) as driver:
        with pytest.raises(_Stop):
            take_part(driver, url, "P09", _positions(0), _answers(0, codebook), on_screen=leave_after_five)
        driver.get("about:blank")  # the tab goes elsewhere: the session has stopped
        assert list(downloads.iterdir()) == []
        driver.get(f"{url}/index.html?recover=1")
        waiting(driver, 10).until(lambda d: d.find_elements("id", "hlstudy-recovered"))
        assert "1 stopped session downloaded" in driver.find_element("id", "hlstudy-recovered").text
        stopped = wait_for_download(downloads, data_file_name("hlstudy-rating", "P09").replace(".csv", "_stopped.csv"))
        left = driver.execute_script("return Object.keys(window.localStorage);")
    assert left == []  # recovered once, then removed from the browser
    data = pd.read_csv(stopped)
    assert set(data["session_complete"]) == {False} and (data["phase"] == "rating").sum() == 5
    root = tmp_path / "project"
    (root / "ratings").mkdir(parents=True)
    shutil.copytree(REPO / "questionnaires", root / "questionnaires")
    assert main(["--root", str(root), "cohort", "add", str(stopped), "--name", "lab"]) == 0
    said = capsys.readouterr().out
    assert "sessions that stopped before the end: 1" in said and "P09 5/52 trials" in said


@pytest.mark.slow
def test_a_gif_stimulus_plays_once_and_then_shows_the_whole_character(tmp_path, dataset_dir):
    """Continue waits for the drawing's end (the default), even with the slider moved; then
    screenshots: the still, and still the still a second later (a looping GIF would be
    drawing the character again)."""
    import time

    from PIL import Image
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys
    from selenium.webdriver.support import expected_conditions as ec

    import hlstudy as hl
    from hlstudy.stimuli import Canvas, still

    browser_or_skip()
    source = tmp_path / "two"
    source.mkdir()
    for name in ("RL_B_Uppercase.csv", "RL_I_Lowercase.csv"):
        shutil.copy(dataset_dir / "generated" / name, source / name)
    assert main(["--root", str(SHIPPED), "stimuli", "--from", str(source), "--size", "200", "--fps", "20", "--out",
                 str(tmp_path / "stimuli")]) == 0
    assert main(["--root", str(SHIPPED), "experiment", "build", "--stimuli", str(tmp_path / "stimuli"), "--practice",
                 "0", "--out", str(tmp_path / "experiment")]) == 0
    about = json.loads((tmp_path / "stimuli" / "stimuli.json").read_text())
    with serve(tmp_path / "experiment") as url, chromium(tmp_path / "downloads") as driver:
        driver.get(f"{url}/index.html?participant=G1")
        for label in ("I agree", "Start"):
            waiting(driver, 10).until(ec.element_to_be_clickable(
                (By.XPATH, f"//button[normalize-space()={label!r}]"))).click()
        image = waiting(driver, 10).until(lambda d: d.find_element(By.CSS_SELECTOR, "img.hlstudy-stimulus"))
        started = time.monotonic()
        character = Path(image.get_attribute("data-file")).stem
        duration = about["characters"][character]["duration_s"]
        button = driver.find_element(By.ID, "jspsych-html-slider-response-next")
        driver.find_element(By.ID, "jspsych-html-slider-response-response").send_keys(Keys.ARROW_RIGHT * 5)
        assert not button.is_enabled() or time.monotonic() - started >= duration  # moved, still drawing
        waiting(driver, duration + 5).until(lambda d: button.is_enabled())
        assert time.monotonic() - started >= duration - 0.25  # Continue came with the drawing's end
        time.sleep(0.5)
        shots = []
        for _ in range(2):
            png = tmp_path / f"shot{len(shots)}.png"
            image.screenshot(str(png))
            shots.append(np.asarray(Image.open(png).convert("L")).astype(int)[1:-1, 1:-1])  # inside the border
            time.sleep(1.0)
    generated = hl.load_generated(source)
    expected = still(generated[generated["char_id"] == character], Canvas.of(generated), 200)[:, :, 0]
    assert shots[0].shape == expected.shape
    assert np.array_equal(shots[0], shots[1])
    assert np.abs(shots[0] - expected).max() <= 2  # the whole character, as rendered (up to colour management)


@pytest.mark.slow
def test_opened_as_a_file_the_experiment_runs_and_downloads_its_csv(experiment, codebook, tmp_path):
    """The lab's way without a server: index.html opened from the disk (file://), where a
    page cannot fetch its stimuli first; they are shown from the folder instead."""
    browser_or_skip()
    downloads = tmp_path / "downloads"
    with chromium(downloads) as driver:
        shown = take_part(driver, experiment.as_uri(), "F1", _positions(1), _answers(1, codebook),
                          demographics=_about_me(1))
    data = pd.read_csv(wait_for_download(downloads, data_file_name("hlstudy-rating", "F1")))
    rated = data[data["phase"] == "rating"]
    assert rated["character"].tolist() == shown == trial_order("F1", list(CHAR_IDS))
    assert rated["response"].astype(int).tolist() == [_positions(1)[c] for c in shown]
    assert set(data["stimuli_shown"]) == {"from the folder"}


@pytest.mark.slow
def test_every_screen_fits_a_1366_by_650_laptop_and_continue_says_what_it_waits_for(experiment, codebook,
                                                                                      tmp_path):
    """At the default stimulus size (480 px), waiting for each drawing (shortened to 0.4 s)."""
    browser_or_skip()
    site = tmp_path / "site"
    shutil.copytree(experiment, site)
    config = site / "config.js"
    head, body = config.read_text(encoding="utf-8").split("window.HLSTUDY_EXPERIMENT = ", 1)
    settings = json.loads(body.rstrip().rstrip(";"))
    settings.update(size_px=480, wait_for_drawing=True)
    for stimulus in settings["stimuli"].values():
        stimulus["duration_ms"] = 400
    config.write_text(head + "window.HLSTUDY_EXPERIMENT = " + json.dumps(settings) + ";\n", encoding="utf-8")
    seen: list[tuple[str, float, float, float, str]] = []

    def measure(driver, kind, button):
        bottom, height, scroll = driver.execute_script(
            "const b = document.querySelector(arguments[0]).getBoundingClientRect();"
            "return [b.bottom, window.innerHeight, document.documentElement.scrollHeight];", button)
        hint = driver.execute_script("const h = document.getElementById('hlstudy-hint');"
                                     "return h ? h.textContent : '';")
        seen.append((kind, bottom, height, scroll, hint))

    with serve(site) as url, chromium(tmp_path / "downloads", 1366, 650) as driver:
        driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                               {"width": 1366, "height": 650, "deviceScaleFactor": 1, "mobile": False})
        take_part(driver, url, "P09", _positions(0), _answers(0, codebook), demographics=_about_me(0),
                  on_screen=measure)
    kinds = {k for k, *_ in seen}
    assert {"rating", "likert", "form"} <= kinds
    too_low = [(k, round(b), h) for k, b, h, _, _ in seen if b > h]
    scrolls = [(k, s, h) for k, _, h, s, _ in seen if s > h]
    assert too_low == [] and scrolls == [], (too_low[:3], scrolls[:3])
    hints = {hint for kind, *_, hint in seen if kind == "rating"}
    assert hints == {"Continue waits until the drawing has finished playing."}, hints


def test_the_likert_preambles_ask_what_the_anchors_answer(codebook):
    pages = questionnaire_pages(codebook)
    for page in pages:
        anchors = {a for item in page["items"] for a in item["anchors"]}
        if "Strongly agree" in anchors:
            assert "agree" in page["preamble"].lower(), page["preamble"]
    assert "what influenced your judgements" in pages[0]["preamble"]


def test_the_build_prints_a_command_that_runs_as_printed(stimuli, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sys, "argv", [str(REPO / ".venv" / "bin" / "hlstudy")])
    monkeypatch.chdir(REPO)
    assert main(["--root", str(SHIPPED), "experiment", "build", "--stimuli", str(stimuli), "--out",
                 str(tmp_path / "e"), "--practice", "0", "--consent", str(_consent(tmp_path))]) == 0
    out = capsys.readouterr().out
    command = out.split("read the data with: ")[1].split("  (DATA")[0]
    program = command.split()[0]
    assert program in (".venv/bin/hlstudy", "hlstudy") and "--raw-min" not in command
    if program != "hlstudy":
        assert (REPO / program).is_file()


def _consent(tmp_path):
    path = tmp_path / "consent.html"
    path.write_text("<h2>Robot handwriting</h2><p>Questions: ask the lab.</p>")
    return path


# ---------------------------------------------------------------- hostile inputs (issue 38)
def _payload(where: str, quote: str = '"') -> str:
    """HTML that ends the attribute or text it is put into and runs script on its own."""
    return f"{quote}><img src=x onerror={quote}window.__pwned='{where}'{quote}>"


def _hostile_codebook(path: Path) -> dict[str, str]:
    """The shipped codebook with keys, prompts, anchors and a preamble that carry script;
    returns the new Likert and demographic keys by the old ones."""
    text = (REPO / "questionnaires" / "codebook.toml").read_text()
    keys = {"q_position": 'q_position' + _payload("likert key"), "age": "age" + _payload("form key"),
            "q_speed": "q_speed" + _payload("likert key, single quote", "'")}
    for old, new in keys.items():
        text = text.replace(f"[items.{old}]", "[items." + json.dumps(new) + "]")
    text = text.replace('prompt = "The sequence in which', 'prompt = "<img src=x onerror=window.__pwned=1> In which')
    text = text.replace('preamble = "How much do you agree with each statement about robots',
                        'preamble = "<img src=x onerror=window.__pwned=2> About robots')
    text = text.replace('[items.q_force]', '[items.q_force]\nanchors = ["<img src=x onerror=window.__pwned=3>", '
                        '"b", "c", "d", "e"]')
    path.write_text(text)
    return keys


def _hostile_stimuli(stimuli: Path, folder: Path, names: dict[str, str]) -> Path:
    """Three of the stimuli, two under file names that end an attribute."""
    folder.mkdir()
    about = json.loads((stimuli / "stimuli.json").read_text())
    about["characters"] = {c: dict(about["characters"][c]) for c in names}
    for char, name in names.items():
        shutil.copy(stimuli / about["characters"][char]["file"], folder / name)
        about["characters"][char]["file"] = name
    for k, item in enumerate(about["practice"]):  # the first practice stimulus under a hostile name too
        name = "practice" + _payload("practice file") + ".gif" if k == 0 else item["file"]
        shutil.copy(stimuli / item["file"], folder / name)
        item["file"] = name
    (folder / "stimuli.json").write_text(json.dumps(about))
    return folder


@pytest.mark.slow
def test_a_build_from_hostile_keys_prompts_and_file_names_runs_no_script_in_chromium(tmp_path, stimuli, capsys):
    browser_or_skip()
    codebook_path = tmp_path / "codebook.toml"
    keys = _hostile_codebook(codebook_path)
    names = {"B_Uppercase": 'B' + _payload("file") + '.gif', "I_Lowercase": "I" + _payload("file, single", "'")
             + ".gif", "L_Uppercase": "L_Uppercase.gif"}
    folder = _hostile_stimuli(stimuli, tmp_path / "stimuli", names)
    out = tmp_path / "experiment"
    assert main(["--root", str(SHIPPED), "experiment", "build", "--stimuli", str(folder), "--codebook",
                 str(codebook_path), "--out", str(out), "--practice", "1", "--no-wait-for-drawing"]) == 0
    codebook = read_codebook(codebook_path)
    answers = _answers(0, codebook)
    seen: list[str] = []

    def no_script(driver, kind, _selector) -> None:
        state = driver.execute_script("return [window.__pwned || null, document.querySelectorAll('img[src=\"x\"]')"
                                      ".length, document.querySelectorAll('.hlstudy-stimulus').length];")
        assert state[:2] == [None, 0], (kind, state)
        seen.append(kind)

    positions = {Path(name).stem: 40 + k for k, name in enumerate(names.values())}
    downloads = tmp_path / "downloads"
    with serve(out) as url, chromium(downloads) as driver:
        take_part(driver, url, "P01", positions, answers, demographics={keys["age"]: "30", "gender": "Female"},
                  on_screen=no_script)
        assert driver.execute_script("return window.__pwned || null;") is None
    assert seen.count("rating") == 4 and "likert" in seen and "form" in seen  # every kind of screen looked at
    data = pd.read_csv(wait_for_download(downloads, data_file_name("hlstudy-rating", "P01")))
    rated = data[data["phase"] == "rating"]
    assert sorted(rated["stimulus"].str.removeprefix("stimuli/")) == sorted(names.values())  # the files' own names
    likert = [json.loads(r) for r in data.loc[data["trial_type"] == "survey-likert", "response"]]
    recorded = {key for page in likert for key in page}
    assert keys["q_position"] in recorded and keys["q_speed"] in recorded  # answers under the codebook's keys
    form = json.loads(data.loc[data["trial_type"] == "survey-html-form", "response"].iloc[0])
    assert form[keys["age"]] == "30"


@pytest.mark.parametrize("change", [{"format": "gif\" onerror=\"x"}, {"format": "svg"}, {"size_px": "200\" x=\""},
                                    {"size_px": 10**7}])
def test_a_stimulus_description_the_page_could_not_show_as_it_says_is_refused(tmp_path, stimuli, capsys, change):
    folder = _hostile_stimuli(stimuli, tmp_path / "stimuli", {"L_Uppercase": "L_Uppercase.gif"})
    about = json.loads((folder / "stimuli.json").read_text())
    (folder / "stimuli.json").write_text(json.dumps({**about, **change}))
    assert main(["--root", str(SHIPPED), "experiment", "build", "--stimuli", str(folder), "--out",
                 str(tmp_path / "experiment"), "--practice", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "stimuli.json" in err and "is not" in err
    assert not (tmp_path / "experiment").exists()
