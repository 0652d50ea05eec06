"""Synthetic platform exports of the shipped simulated cohort, as each platform writes them.

``python tests/exports_fixtures.py`` rewrites ``tests/fixtures/exports/``; a test checks
that the committed files are exactly this script's output.  Every file carries the same
1,092 ratings (21 raters x 52 characters, slider 0-1, 4 decimals) and the same
questionnaire answers; only Google Forms, whose linear scale holds whole numbers, carries
``round(10 * raw)`` on a 0-10 scale.  Layouts follow the platforms' public documentation
(see ``ratings/README.md``); the personal data in them are documentation values (IP
addresses from 192.0.2.0/24, e-mail addresses @example.org).

Files:

* ``qualtrics.csv``: Qualtrics "Export data", CSV, numeric values, three header rows, UTF-8
  with BOM, metadata columns, a consent question, a "Participant ID" text entry, the 52
  slider statements of one question, the questionnaire as matrix statements, 2 survey
  previews and 1 unfinished response;
* ``qualtrics_legacy.tsv``: the older two-header-row form, TSV in UTF-16, choice-text
  metadata (``IP Address``, ``Survey Preview``, ``True``), no participant question;
* ``qualtrics.questionnaire-map.csv``: its question columns mapped onto codebook items;
* ``jspsych/``: one CSV per participant (``jsPsych.data.get().csv()``): instructions,
  a practice slider trial, 52 ``video-slider-response`` trials, ``survey-likert`` (0-based
  option indices) and ``survey-text`` (age, gender);
* ``jspsych_jatos.txt``: the same as a JATOS export (one JSON array per result), with
  ``html-slider-response`` trials;
* ``psychopy/``: one Builder CSV per participant (with the ``.log`` and ``.psydat`` files
  PsychoPy writes beside it), a practice loop, instruction rows, ``slider.response``;
* ``gforms.csv``: Google Forms responses (Timestamp, Email Address, Participant ID, 52
  linear-scale questions, the questionnaire as grid rows);
* ``gforms_questionnaire.csv``: a Google Forms questionnaire on its own (for PsychoPy);
* ``gforms.questionnaire-map.csv``: its question titles mapped onto codebook items.
"""

from __future__ import annotations

import csv
import io
import json
import shutil
import sys
from pathlib import Path

import pandas as pd

REPO = Path(__file__).resolve().parents[1]
OUT = Path(__file__).resolve().parent / "fixtures" / "exports"
LIKERT_ITEMS = ["q_position", "q_sequence", "q_force", "q_speed", "q_prefer_humanlike", "q_predictability",
                "q_willingness", "q_trust"]
LABELS = {"q_position": "Geometric positioning", "q_sequence": "Trajectory sequence", "q_force": "Applied force",
          "q_speed": "Speed of motion", "q_prefer_humanlike": "I prefer robots that behave like humans",
          "q_predictability": "Human-like motion makes a robot predictable",
          "q_willingness": "I would collaborate with a robot that moves like this",
          "q_trust": "I would trust a robot that moves like this"}


def truth() -> tuple[pd.DataFrame, pd.DataFrame]:
    """The shipped simulated cohort: ratings (rater, char_id, raw, trial) and questionnaire."""
    folder = REPO / "ratings" / "simulated-paper"
    ratings = pd.read_csv(folder / "ratings.csv", dtype={"raw": str})
    questionnaire = pd.read_csv(folder / "questionnaire.csv")
    return ratings[["rater", "char_id", "raw", "trial"]], questionnaire


def _glyph_text(char_id: str) -> str:
    letter, case = char_id.split("_")
    return f"{letter if case == 'Uppercase' else letter.lower()} ({case.lower()})"


def _csv(rows: list[list[object]], delimiter: str = ",") -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, delimiter=delimiter, lineterminator="\n")
    writer.writerows(rows)
    return buffer.getvalue()


# ---------------------------------------------------------------- Qualtrics
QUALTRICS_META = [
    ("StartDate", "Start Date", '{"ImportId":"startDate","timeZone":"Europe/Paris"}'),
    ("EndDate", "End Date", '{"ImportId":"endDate","timeZone":"Europe/Paris"}'),
    ("Status", "Response Type", '{"ImportId":"status"}'),
    ("IPAddress", "IP Address", '{"ImportId":"ipAddress"}'),
    ("Progress", "Progress", '{"ImportId":"progress"}'),
    ("Duration (in seconds)", "Duration (in seconds)", '{"ImportId":"duration"}'),
    ("Finished", "Finished", '{"ImportId":"finished"}'),
    ("RecordedDate", "Recorded Date", '{"ImportId":"recordedDate","timeZone":"Europe/Paris"}'),
    ("ResponseId", "Response ID", '{"ImportId":"_recordId"}'),
    ("RecipientLastName", "Recipient Last Name", '{"ImportId":"recipientLastName"}'),
    ("RecipientFirstName", "Recipient First Name", '{"ImportId":"recipientFirstName"}'),
    ("RecipientEmail", "Recipient Email", '{"ImportId":"recipientEmail"}'),
    ("ExternalReference", "External Data Reference", '{"ImportId":"externalDataReference"}'),
    ("LocationLatitude", "Location Latitude", '{"ImportId":"locationLatitude"}'),
    ("LocationLongitude", "Location Longitude", '{"ImportId":"locationLongitude"}'),
    ("DistributionChannel", "Distribution Channel", '{"ImportId":"distributionChannel"}'),
    ("UserLanguage", "User Language", '{"ImportId":"userLanguage"}'),
]


def _qualtrics_columns(with_participant: bool) -> list[tuple[str, str, str]]:
    from hlstudy.characters import CHAR_IDS

    columns = list(QUALTRICS_META)
    columns.append(("Q1", "I have read the information sheet and agree to take part.", '{"ImportId":"QID1"}'))
    if with_participant:
        columns.append(("Q2", "Participant ID", '{"ImportId":"QID2_TEXT"}'))
    for i, char_id in enumerate(CHAR_IDS, start=1):
        columns.append((f"Q10_{i}", f"How human-like was the robot's writing? - {_glyph_text(char_id)}",
                        f'{{"ImportId":"QID10_{i}"}}'))
    for i, item in enumerate(LIKERT_ITEMS[:4], start=1):
        columns.append((f"Q20_{i}", f"How much did each of these influence your judgements? - {LABELS[item]}",
                        f'{{"ImportId":"QID20_{i}"}}'))
    for i, item in enumerate(LIKERT_ITEMS[4:], start=1):
        columns.append((f"Q21_{i}", f"How far do you agree? - {LABELS[item]}", f'{{"ImportId":"QID21_{i}"}}'))
    columns.append(("Q22", "What is your age?", '{"ImportId":"QID22_TEXT"}'))
    columns.append(("Q23", "What is your gender?", '{"ImportId":"QID23_TEXT"}'))
    return columns


def _qualtrics_row(k: int, rater: str | None, values: dict[str, str], answers: pd.Series | None,
                   status: str, finished: str, progress: int) -> list[str]:
    from hlstudy.characters import CHAR_IDS

    stamp = f"2025-03-{1 + k // 8:02d} {9 + k % 8:02d}:{(7 * k) % 60:02d}:11"
    row = [stamp, stamp.replace(":11", ":59"), status, f"192.0.2.{10 + k}", str(progress), str(600 + 13 * k),
           finished, stamp.replace(":11", ":59"), f"R_{k:02d}AbCdEfGhIjKl", "", "", "", "",
           f"48.{8500 + k}", f"2.{3500 + k}", "anonymous", "EN", "1"]
    if rater is not None:
        row.append(rater)
    row += [values.get(c, "") for c in CHAR_IDS]
    if answers is not None:
        row += [str(int(answers[item])) for item in LIKERT_ITEMS] + [str(int(answers["age"])), str(answers["gender"])]
    else:
        row += [""] * 10
    return row


def qualtrics(ratings: pd.DataFrame, questionnaire: pd.DataFrame, legacy: bool = False) -> bytes:
    """The Qualtrics export (3 header rows, CSV, UTF-8 BOM) or its legacy TSV form (UTF-16)."""
    columns = _qualtrics_columns(with_participant=not legacy)
    rows = [[c[0] for c in columns], [c[1] for c in columns]]
    if not legacy:
        rows.append([c[2] for c in columns])
    ok, preview = ("IP Address", "Survey Preview") if legacy else ("0", "1")
    yes, no = ("True", "False") if legacy else ("1", "0")
    by_rater = {r: dict(zip(g["char_id"], g["raw"], strict=True)) for r, g in ratings.groupby("rater", sort=False)}
    answers = questionnaire.set_index("rater")
    k = 0
    for p in range(2):  # the researchers' previews come first, as they usually do
        rows.append(_qualtrics_row(k, None if legacy else f"test{p}", by_rater["R01"], answers.loc["R01"], preview,
                                   yes, 100))
        k += 1
    for r, (rater, values) in enumerate(by_rater.items()):
        rows.append(_qualtrics_row(k, None if legacy else rater, values, answers.loc[rater], ok, yes, 100))
        k += 1
        if r == 10:  # someone who gave up half way
            partial = dict(list(values.items())[:20])
            rows.append(_qualtrics_row(k, None if legacy else "R99", partial, None, ok, no, 41))
            k += 1
    if legacy:
        return "\ufeff".encode("utf-16-le") + _csv(rows, "\t").encode("utf-16-le")
    return b"\xef\xbb\xbf" + _csv(rows).encode("utf-8")


def qualtrics_questionnaire_map() -> str:
    rows = [["column", "item"], ["Q1", "ignore"]]
    rows += [[f"Q20_{i}", item] for i, item in enumerate(LIKERT_ITEMS[:4], start=1)]
    rows += [[f"Q21_{i}", item] for i, item in enumerate(LIKERT_ITEMS[4:], start=1)]
    rows += [["Q22", "age"], ["Q23", "gender"]]
    return _csv(rows)


# ---------------------------------------------------------------- jsPsych
def _jspsych_trials(rater: str, group: pd.DataFrame, answers: pd.Series, plugin: str) -> list[dict]:
    def stimulus(char_id: str) -> object:
        path = f"stimuli/RL_{char_id}.mp4"
        if plugin == "video-slider-response":
            return [path, path.replace(".mp4", ".webm")]
        return f'<video src="{path}" autoplay muted playsinline></video>'

    trials: list[dict] = []
    elapsed = 0

    def add(trial: dict, rt: int) -> None:
        nonlocal elapsed
        elapsed += rt + 350
        node = f"0.0-{len(trials)}.0"
        trials.append({"rt": rt, **trial, "trial_index": len(trials), "time_elapsed": elapsed,
                       "internal_node_id": node, "subject": rater})

    add({"stimulus": "<p>Welcome. Press the button to start.</p>", "response": 0, "trial_type": "html-button-response",
         "phase": "instructions"}, 4100)
    add({"stimulus": stimulus("O_Lowercase"), "response": 0.5, "slider_start": 0.5, "trial_type": plugin,
         "phase": "practice"}, 3900)
    ordered = group.sort_values("trial")
    for row in ordered.itertuples():
        add({"stimulus": stimulus(row.char_id), "response": float(row.raw), "slider_start": 0.5,
             "trial_type": plugin, "phase": "main"}, 2500 + 17 * int(row.trial))
    add({"response": {item: int(answers[item]) - 1 for item in LIKERT_ITEMS}, "trial_type": "survey-likert",
         "phase": "questionnaire"}, 30000)
    add({"response": {"age": str(int(answers["age"])), "gender": str(answers["gender"])}, "trial_type": "survey-text",
         "phase": "questionnaire"}, 12000)
    return trials


def _jspsych_csv(trials: list[dict]) -> str:
    columns = list(dict.fromkeys(k for t in trials for k in t))

    def cell(value: object) -> str:
        if isinstance(value, (dict, list)):
            return json.dumps(value, separators=(",", ":"))
        if isinstance(value, float) and value.is_integer():
            return str(int(value))
        return "" if value is None else str(value)

    return _csv([columns] + [[cell(t.get(c)) for c in columns] for t in trials])


def jspsych_files(ratings: pd.DataFrame, questionnaire: pd.DataFrame) -> dict[str, str]:
    answers = questionnaire.set_index("rater")
    return {f"{rater}.csv": _jspsych_csv(_jspsych_trials(rater, g, answers.loc[rater], "video-slider-response"))
            for rater, g in ratings.groupby("rater", sort=False)}


def jatos_export(ratings: pd.DataFrame, questionnaire: pd.DataFrame) -> str:
    answers = questionnaire.set_index("rater")
    results = [json.dumps(_jspsych_trials(rater, g, answers.loc[rater], "html-slider-response"),
                          separators=(",", ":"))
               for rater, g in ratings.groupby("rater", sort=False)]
    return "\n".join(results) + "\n"


# ---------------------------------------------------------------- PsychoPy
PSYCHOPY_COLUMNS = ["stimulus", "trials.thisRepN", "trials.thisTrialN", "trials.thisN", "trials.thisIndex",
                    "practice.thisRepN", "practice.thisTrialN", "practice.thisN", "practice.thisIndex",
                    "thisRow.t", "notes", "key_resp.keys", "key_resp.rt", "slider.response", "slider.rt",
                    "slider.started", "slider.stopped", "participant", "session", "date", "expName",
                    "psychopyVersion", "frameRate", "expStart"]


def psychopy_files(ratings: pd.DataFrame) -> dict[str, bytes]:
    from hlstudy.characters import CHAR_IDS

    files: dict[str, bytes] = {}
    for k, (rater, group) in enumerate(ratings.groupby("rater", sort=False)):
        date = f"2025-03-{1 + k // 8:02d}_{9 + k % 8:02d}h{(7 * k) % 60:02d}.11.{100 + k}"
        session = [rater, "001", date, "handwriting", "2023.2.3", "60.0", f"2025-03-0{1 + k // 8} 09:00:00.000+01:00"]
        rows = [PSYCHOPY_COLUMNS]
        rows.append(["", "", "", "", "", "", "", "", "", "3.21", "", "space", "3.2", "", "", "", "", *session])
        for n in range(2):
            rows.append(["movies/RL_o_Lowercase.mp4", "", "", "", "", "0", str(n), str(n), "0", "", "", "", "",
                         "0.5", "2.9", "1.02", "None", *session])
        order = group.sort_values("trial")
        for n, row in enumerate(order.itertuples()):
            index = CHAR_IDS.index(row.char_id)
            rt = (2500 + 17 * int(row.trial)) / 1000
            rows.append([f"movies/RL_{row.char_id}.mp4", "0", str(n), str(n), str(index), "", "", "", "", "", "",
                         "", "", row.raw, f"{rt:g}", "1.02", "None", *session])
        stem = f"{rater}_handwriting_{date}"
        files[f"{stem}.csv"] = _csv(rows).encode("utf-8")
        files[f"{stem}.log"] = f"3.2100 \tEXP \tStarted {rater}\n".encode()
        files[f"{stem}.psydat"] = b"\x80\x04\x95psydat"
    return files


# ---------------------------------------------------------------- Google Forms
def gforms(ratings: pd.DataFrame, questionnaire: pd.DataFrame, with_ratings: bool = True) -> str:
    from hlstudy.characters import CHAR_IDS

    header = ["Timestamp", "Email Address", "Participant ID"]
    if with_ratings:
        header += [f"How human-like was the robot's writing? [{_glyph_text(c)}]" for c in CHAR_IDS]
    header += [f"How much did each of these influence your judgements? [{LABELS[i]}]" for i in LIKERT_ITEMS[:4]]
    header += [f"How far do you agree? [{LABELS[i]}]" for i in LIKERT_ITEMS[4:]]
    header += ["What is your age?", "What is your gender?"]
    rows = [header]
    answers = questionnaire.set_index("rater")
    for k, (rater, group) in enumerate(ratings.groupby("rater", sort=False)):
        values = dict(zip(group["char_id"], group["raw"], strict=True))
        row = [f"2025/03/{1 + k // 8:02d} {9 + k % 8}:{(7 * k) % 60:02d}:11 AM GMT+1",
               f"rater{k + 1}@example.org", rater]
        if with_ratings:
            row += [str(int(round(10 * float(values[c])))) for c in CHAR_IDS]
        a = answers.loc[rater]
        row += [str(int(a[i])) for i in LIKERT_ITEMS] + [str(int(a["age"])), str(a["gender"])]
        rows.append(row)
    return _csv(rows)


def gforms_questionnaire_map() -> str:
    rows = [["column", "item"]]
    rows += [[f"How much did each of these influence your judgements? [{LABELS[i]}]", i] for i in LIKERT_ITEMS[:4]]
    rows += [[f"How far do you agree? [{LABELS[i]}]", i] for i in LIKERT_ITEMS[4:]]
    rows += [["What is your age?", "age"], ["What is your gender?", "gender"]]
    return _csv(rows)


def build() -> dict[str, bytes]:
    """Every fixture file (relative path -> bytes)."""
    ratings, questionnaire = truth()
    files: dict[str, bytes] = {
        "qualtrics.csv": qualtrics(ratings, questionnaire),
        "qualtrics_legacy.tsv": qualtrics(ratings, questionnaire, legacy=True),
        "qualtrics.questionnaire-map.csv": qualtrics_questionnaire_map().encode(),
        "jspsych_jatos.txt": jatos_export(ratings, questionnaire).encode(),
        "gforms.csv": gforms(ratings, questionnaire).encode(),
        "gforms_questionnaire.csv": gforms(ratings, questionnaire, with_ratings=False).encode(),
        "gforms.questionnaire-map.csv": gforms_questionnaire_map().encode(),
    }
    files.update({f"jspsych/{name}": text.encode() for name, text in jspsych_files(ratings, questionnaire).items()})
    files.update({f"psychopy/{name}": data for name, data in psychopy_files(ratings).items()})
    return files


def write(out: Path = OUT) -> list[Path]:
    """Rewrite ``out`` with :func:`build`'s files."""
    if out.exists():
        shutil.rmtree(out)
    written = []
    for name, data in build().items():
        path = out / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
        written.append(path)
    return written


if __name__ == "__main__":
    sys.path.insert(0, str(REPO))
    paths = write()
    print(f"wrote {len(paths)} files into {OUT}")
