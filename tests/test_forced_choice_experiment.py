"""`hlstudy experiment build --task forced-choice`: human or robot?, run in a real headless Chromium by
three scripted participants whose answers go through `hlstudy cohort add --task forced-choice` into
the report's forced-choice section exactly (issue 41, part 2)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from experiment_browser import (
    browser_or_skip,
    chromium,
    serve,
    take_choice_part,
    wait_for_download,
    waiting,
)

from conftest import REPO, shipped_root
from hlstudy.characters import CHAR_IDS
from hlstudy.cli import main
from hlstudy.cohorts.questionnaires import read_codebook
from hlstudy.experiment import trial_order
from hlstudy.experiment.build import data_file_name

SHIPPED = shipped_root()
PARTICIPANTS = ("P01", "lab-b_07", "Zoë-3")


@pytest.fixture(scope="module")
def codebook():
    return read_codebook(REPO / "questionnaires" / "codebook.toml")


@pytest.fixture(scope="module")
def stimuli(tmp_path_factory, dataset_dir) -> Path:
    out = tmp_path_factory.mktemp("stimuli")
    assert main(["--root", str(SHIPPED), "--data-dir", str(dataset_dir), "stimuli", "--out", str(out), "--size",
                 "120", "--fps", "10", "--human"]) == 0
    return out


@pytest.fixture(scope="module")
def experiment(tmp_path_factory, stimuli) -> Path:
    out = tmp_path_factory.mktemp("experiment")
    assert main(["--root", str(SHIPPED), "experiment", "build", "--task", "forced-choice", "--confidence",
                 "--stimuli", str(stimuli), "--out", str(out), "--practice", "1", "--no-wait-for-drawing"]) == 0
    return out


def _stem(stimulus_id: str) -> str:
    """The file stem a drawing is shown from: the robot's is its character's (the rating task's file)."""
    return stimulus_id.split("-", 1)[1] if stimulus_id.startswith("robot-") else stimulus_id


def _script(k: int, ids: list[str]) -> tuple[dict[str, str], dict[str, int]]:
    """Participant k's answers (seeded; one with every robot drawing judged human) and confidences."""
    rng = np.random.default_rng(4100 + k)
    answers = {_stem(i): ("human" if rng.random() < (0.65 if i.startswith("human") else 0.45) else "robot")
               for i in ids}
    if k == 2:
        answers.update({_stem(i): "human" for i in ids if i.startswith("robot")})  # a false-alarm rate of 1
    confidence = {_stem(i): int(v) for i, v in zip(ids, rng.integers(0, 101, len(ids)), strict=True)}
    return answers, confidence


# ---------------------------------------------------------------- without a browser
def test_the_built_experiment_judges_each_robot_drawing_and_one_human_demonstration_per_character(
        experiment, stimuli, dataset_dir):
    described = json.loads((experiment / "experiment.json").read_text())
    ids = described["stimuli_ids"]
    assert described["task"] == "forced-choice" and len(ids) == len(set(ids)) == 104
    assert described["read_with"] == "hlstudy cohort add DATA --task forced-choice --name NEW-COHORT"
    assert described["confidence"]["labels"] == ["guessing", "certain"]
    about = json.loads((stimuli / "stimuli.json").read_text())
    human = about["human"]
    assert sorted(h["character"] for h in human) == sorted(CHAR_IDS)
    # drawn the same way: one canvas, one force mapping, the same size and frame rate as the robot drawings
    for h in human:
        assert (experiment / "stimuli" / h["file"]).is_file() and h["file"].endswith(".gif")
    from PIL import Image

    sizes = {Image.open(experiment / "stimuli" / f).size for f in ["A_Uppercase.gif", human[0]["file"]]}
    assert sizes == {(120, 120)}
    # balanced over the demonstrators, never a practice drawing
    import re

    def origin(text: str) -> tuple[str, str]:
        return re.search(r"participant (\w+), repetition (\w+)", text).groups()

    people = pd.Series([origin(h["from"])[0] for h in human]).value_counts()
    assert len(people) == 22 and people.max() - people.min() <= 2
    practice = {(re.search(r"of (\w+) \(", p["from"]).group(1), *origin(p["from"])) for p in about["practice"]}
    assert not practice & {(h["character"], *origin(h["from"])) for h in human}
    config = (experiment / "config.js").read_text()
    assert '"task": "forced-choice"' in config and "Was this written by a human or by a robot?" in config


def test_a_stimulus_set_without_human_drawings_is_refused_with_the_command_that_makes_them(tmp_path, dataset_dir,
                                                                                            capsys):
    out = tmp_path / "stimuli"
    assert main(["--root", str(SHIPPED), "--data-dir", str(dataset_dir), "stimuli", "--from",
                 str(dataset_dir / "generated"), "--out", str(out), "--size", "40", "--fps", "5",
                 "--practice", "0"]) == 0
    assert main(["--root", str(SHIPPED), "experiment", "build", "--task", "forced-choice", "--stimuli", str(out),
                 "--out", str(tmp_path / "exp")]) == 2
    assert "make it with `hlstudy stimuli --human`" in capsys.readouterr().err
    assert main(["--root", str(SHIPPED), "experiment", "build", "--confidence", "--stimuli", str(out),
                 "--out", str(tmp_path / "exp")]) == 2
    assert "--confidence is the forced choice's slider: add --task forced-choice" in capsys.readouterr().err


# ---------------------------------------------------------------- three participants in Chromium
@pytest.fixture(scope="module")
def sessions(experiment, codebook, tmp_path_factory):
    browser_or_skip()
    downloads = tmp_path_factory.mktemp("downloads")
    ids = json.loads((experiment / "experiment.json").read_text())["stimuli_ids"]
    likert = {c: 1 + i % 5 for i, (c, item) in enumerate(codebook.items()) if item.kind == "likert"}
    shown, scripts = {}, {}
    with serve(experiment) as url, chromium(downloads) as driver:
        for k, participant in enumerate(PARTICIPANTS):
            scripts[participant] = _script(k, ids)
            shown[participant] = take_choice_part(driver, url, participant, *scripts[participant], likert,
                                                  {"age": str(25 + k), "gender": "Female"})
            wait_for_download(downloads, data_file_name("hlstudy-forced-choice", participant))
    return downloads, ids, shown, scripts


@pytest.mark.slow
def test_each_participant_judges_every_drawing_once_in_their_own_seeded_order(sessions):
    _, ids, shown, _ = sessions
    for participant in PARTICIPANTS:
        assert shown[participant] == [_stem(i) for i in trial_order(participant, ids)]
    assert len({tuple(s) for s in shown.values()}) == 3


@pytest.mark.slow
def test_three_participants_answers_reach_the_cohort_and_the_report_exactly(sessions, tmp_path, dataset_dir, capsys):
    downloads, ids, _, scripts = sessions
    root = tmp_path / "project"
    (root / "ratings").mkdir(parents=True)
    shutil.copytree(REPO / "questionnaires", root / "questionnaires")
    assert main(["--root", str(root), "cohort", "add", str(downloads), "--task", "forced-choice", "--name",
                 "browser-fc"]) == 0
    said = capsys.readouterr().out
    assert "forced-choice cohort 'browser-fc' (real; jspsych): 3 raters, 52 characters, 312 answers" in said
    assert "3 practice trials excluded" in said and "confidence range [0, 100] as the export records it" in said
    stored = pd.read_csv(root / "ratings" / "browser-fc" / "answers.csv")
    for participant, (answers, confidence) in scripts.items():
        mine = stored[stored["rater"] == participant]
        assert len(mine) == 104 and set(mine["stimulus"]) == set(ids)
        stems = mine["stimulus"].map(_stem)
        assert (mine["answer"] == stems.map(answers)).all()
        assert (mine["confidence_raw"] == stems.map(confidence)).all()
        assert (mine["source"] == mine["stimulus"].str.split("-").str[0]).all()

    from hlstudy.paths import ProjectPaths
    from hlstudy.report import run_report
    from hlstudy.report.steps import forced_choice

    out = root / "figures"
    assert run_report(ProjectPaths.at(root, dataset_dir), out, steps=(forced_choice.STEP,), cohorts=["browser-fc"],
                      argv=["hlstudy", "report", "--cohort", "browser-fc"]) == 0
    report = (out / "report.md").read_text()
    judged = {source: sum(a[_stem(i)] == "human" for a, _ in scripts.values() for i in ids if i.startswith(source))
              for source in ("robot", "human")}
    assert (f"robot drawings {judged['robot']} of 156 ({100 * judged['robot'] / 156:.1f}%); human drawings "
            f"{judged['human']} of 156 ({100 * judged['human'] / 156:.1f}%)") in report
    assert "SIMULATED" not in report and "Forced-choice cohorts analysed: browser-fc." in report
    shares = pd.read_csv(out / "forced_choice_shares.csv").set_index("char_id")
    for source in ("robot", "human"):
        expected = {c: sum(a[c if source == "robot" else f"human-{c}"] == "human" for a, _ in scripts.values())
                    for c in CHAR_IDS}
        assert shares[f"{source}_judged_human"].to_dict() == expected and (shares[f"{source}_n"] == 3).all()
    raters = pd.read_csv(out / "forced_choice_raters.csv").set_index("rater")
    for participant, (answers, _) in scripts.items():
        hits = sum(answers[_stem(i)] == "human" for i in ids if i.startswith("human"))
        false_alarms = sum(answers[_stem(i)] == "human" for i in ids if i.startswith("robot"))
        assert (raters.loc[participant, "hits"], raters.loc[participant, "false_alarms"]) == (hits, false_alarms)
    assert raters.loc["Zoë-3", "false_alarm_rate"] == pytest.approx(52.5 / 53)  # 1, log-linear corrected


@pytest.mark.slow
def test_the_buttons_wait_for_the_drawing_and_every_screen_fits_a_1366_by_650_laptop(experiment, tmp_path):
    """At the default stimulus size (480 px), each drawing's wait shortened to 0.4 s."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    browser_or_skip()
    site = tmp_path / "site"
    shutil.copytree(experiment, site)
    config = site / "config.js"
    head, body = config.read_text(encoding="utf-8").split("window.HLSTUDY_EXPERIMENT = ", 1)
    settings = json.loads(body.rstrip().rstrip(";"))
    settings.update(size_px=480, wait_for_drawing=True)
    for item in settings["choice_stimuli"] + settings["practice"]:
        item["duration_ms"] = 400
    config.write_text(head + "window.HLSTUDY_EXPERIMENT = " + json.dumps(settings) + ";\n", encoding="utf-8")
    fits = "const b = arguments[0].getBoundingClientRect(); return b.bottom <= window.innerHeight;"
    with serve(site) as url, chromium(tmp_path / "downloads", 1366, 650) as driver:
        driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                               {"width": 1366, "height": 650, "deviceScaleFactor": 1, "mobile": False})
        driver.get(f"{url}/index.html?participant=W1")
        wait = waiting(driver, 15)
        for label in ("I agree", "Start the practice"):
            wait.until(lambda d, t=label: next((b for b in d.find_elements(By.CSS_SELECTOR, ".jspsych-btn")
                                                if b.text.strip() == t and b.is_enabled()), None)).click()
        seen = []
        for _ in range(3):  # the practice trial, the page after it, two judged drawings with their confidence
            buttons = wait.until(lambda d: d.find_elements(By.CSS_SELECTOR, ".hlstudy-stimulus")
                                 and d.find_elements(By.CSS_SELECTOR, ".jspsych-btn"))
            hint = driver.find_element(By.ID, "hlstudy-hint").text
            seen.append(([b.is_enabled() for b in buttons], hint, driver.execute_script(fits, buttons[-1])))
            wait.until(lambda d, b=buttons: all(x.is_enabled() for x in b))
            buttons[0].click()
            if len(seen) == 1:  # the practice is over: its page
                wait.until(lambda d: next((b for b in d.find_elements(By.CSS_SELECTOR, ".jspsych-btn")
                                           if b.text.strip() == "Start"), None)).click()
                continue
            slider = wait.until(lambda d: d.find_elements(By.ID, "jspsych-html-slider-response-response"))[0]
            next_button = driver.find_element(By.ID, "jspsych-html-slider-response-next")
            assert not next_button.is_enabled() and driver.execute_script(fits, next_button)
            slider.send_keys(Keys.HOME + Keys.ARROW_RIGHT * 3)
            next_button.click()
    assert [s[0] for s in seen] == [[False, False]] * 3
    assert {s[1] for s in seen} == {"The buttons wait until the drawing has finished playing."}
    assert all(s[2] for s in seen)
