"""Assemble the rating experiment: every file of the jsPsych 8 folder, as bytes.

The folder (written by ``hlstudy experiment build``)::

    index.html          the page (open it, or host the folder)
    experiment.js       the procedure (consent, instructions, practice, ratings, questionnaire)
    config.js           everything study-specific, as one JSON object (texts, characters, items)
    experiment.css      layout
    stimuli/            one animation per character and stimuli.json (from `hlstudy stimuli`)
    jspsych/            jsPsych and its plugins at pinned versions, LICENSE.txt, versions.json
    experiment.json     what was built: characters, practice, slider, items, versions
    HOW-TO-RUN.md       running it locally or on JATOS, Pavlovia, Cognition.run; reading the data

With ``--task forced-choice`` the judged trials ask instead "Was this written by a human or by
a robot?" of each robot drawing and of one human demonstration per character drawn the same
way (two buttons, the answer recorded as ``human``/``robot`` with the drawing's ``source``),
optionally followed by a confidence slider; consent, practice, progress saving and the
questionnaire are the rating task's.

The procedure follows the paper's second study: information and consent, instructions, a
familiarisation block on practice stimuli that are never rated (human demonstrations the robot
draws, from ``hlstudy stimuli``; ``phase: practice``, left out by ``cohort add``), every character once
in the participant's own order (:func:`hlstudy.experiment.order.trial_order`, seeded by the
participant id), each drawing played once with a slider from "original font" (left) to
"human writing" (right) that must be moved before Continue, then the codebook's Likert
items, one page per table, with the codebook's answer labels, and its demographic items on
one form.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

from hlstudy.characters import parse_character
from hlstudy.cohorts.forced_choice import CONFIDENCE_LABELS
from hlstudy.cohorts.normalise import SLIDER_LABELS
from hlstudy.cohorts.questionnaires import LIKERT_TABLES, Item
from hlstudy.cohorts.simulate_forced_choice import stimulus_id
from hlstudy.display import counted
from hlstudy.errors import HlstudyError, InputFileError
from hlstudy.escaping import html_text

DEFAULT_NAME = "hlstudy-rating"
#: The two tasks: the paper's slider ratings, and human or robot? (a forced choice).
TASKS = ("rating", "forced-choice")
DEFAULT_NAMES = {"rating": DEFAULT_NAME, "forced-choice": "hlstudy-forced-choice"}
#: The slider of the paper's raters: left "original font", right "human writing", 0-100.
SLIDER = {"min": 0, "max": 100, "step": 1, "start": 50, "width_px": 500,
          "labels": list(SLIDER_LABELS)}
#: The forced choice's optional confidence slider: left a guess, right certain, 0-100.
CONFIDENCE = {"min": 0, "max": 100, "step": 1, "start": 50, "width_px": 500, "labels": list(CONFIDENCE_LABELS)}
#: URL parameters that may carry the participant id, in this order (else JATOS' worker id,
#: else a random code); the data always call it ``participant``.
PARTICIPANT_PARAMETERS = ("participant", "PROLIFIC_PID", "workerId", "SONA_ID", "id")
PLACEHOLDER = "["

#: Above a table's page when its codebook gives no ``[tables.<table>] preamble``: a question the
#: agree/disagree anchors answer.
DEFAULT_PREAMBLE = "How much do you agree with each statement?"


def data_file_name(name: str, participant: str) -> str:
    """The CSV a browser downloads for this participant (experiment.js names it the same way:
    every character but letters, digits, ``.``, ``_`` and ``-`` becomes ``_``).

    >>> data_file_name("hlstudy-rating", "Zoë 3")
    'hlstudy-rating_Zo__3.csv'
    """
    import re

    return f"{name}_{re.sub(r'[^A-Za-z0-9._-]', '_', participant)}.csv"


class ExperimentError(HlstudyError):
    """An experiment that cannot be built from these inputs."""


@dataclass(frozen=True)
class Texts:
    """What the participant reads (HTML allowed); ``consent`` comes from the lab's template."""

    consent: str
    instructions: str = ""
    question: str = "How human-like is this handwriting?"
    practice_counter: str = "Practice {n} of {total}"
    rating_counter: str = "Character {n} of {total}"
    practice_done: str = ""
    loading: str = "Loading the drawings: {n} of {total}"
    thanks: str = ("<p>Thank you for taking part. Your answers have been saved.</p>"
                   "<p>You may close this window now.</p>")
    declined: str = "<p>You chose not to take part; nothing was recorded. You may close this window now.</p>"
    agree: str = "I agree"
    decline: str = "I do not agree"
    start_practice: str = "Start the practice"
    start_rating: str = "Start"
    continue_: str = field(default="Continue")
    wait_drawing: str = "Continue waits until the drawing has finished playing."
    wait_slider: str = "Move the slider to your rating to continue."
    choice_question: str = "Was this written by a human or by a robot?"
    human_label: str = "Human"
    robot_label: str = "Robot"
    choice_counter: str = "Drawing {n} of {total}"
    wait_choice: str = "The buttons wait until the drawing has finished playing."
    confidence_question: str = "How sure are you?"
    wait_confidence: str = "Move the slider to how sure you are to continue."

    def as_config(self, n_practice: int, n_characters: int, task: str = "rating") -> dict[str, str]:
        """The texts as config.js holds them, the defaults filled in for this design
        (``n_characters``: the drawings to judge).

        >>> Texts(consent="<p>ok</p>").as_config(0, 52)["practice_done"][:45]
        '<p>The practice is over. Now you will rate 52'
        >>> Texts(consent="<p>ok</p>").as_config(0, 104, "forced-choice")["instructions"][:62]
        '<p>In this study you will see 104 drawings of letters, one at '
        """
        practice = (f"<p>First, {n_practice} practice drawing{'s' if n_practice != 1 else ''} let you get used to "
                    f"the {'question' if task == 'forced-choice' else 'scale'}; they are not analysed.</p>"
                    if n_practice else "")
        if task == "forced-choice":
            instructions = self.instructions or (
                f"<p>In this study you will see {n_characters} drawings of letters, one at a time. Some were "
                "written by people on a touchscreen, some by a robot that learned from them; all are shown the same "
                "way, by a simulated marker whose trace is thicker and darker where it presses harder.</p>"
                "<p>Watch each drawing to its end, then answer: <em>was this written by a human or by a "
                "robot?</em> There is no feedback. Each drawing is played once.</p>" + practice)
            done = f"judge {n_characters} drawings"
        else:
            instructions = self.instructions or (
                "<p>In this study a simulated robot draws letters of the Latin alphabet with a marker. The trace is "
                "thicker and darker where the robot presses harder.</p>"
                "<p>Watch each drawing: judge both how the robot moves and the character it writes. Then rate it on "
                "the scale below the drawing, from <em>original font</em> (left: like the typeface the robot was "
                "given) to <em>human writing</em> (right: as if a person had written it). Move the slider to your "
                "rating and click Continue. There are no right or wrong answers. Each drawing is played once.</p>"
                + practice)
            done = f"rate {n_characters} characters"
        practice_done = self.practice_done or (
            f"<p>The practice is over. Now you will {done}, one at a time, in random order.</p>")
        out = {k: v for k, v in self.__dict__.items() if k != "continue_"}
        out.update(instructions=instructions, practice_done=practice_done, **{"continue": self.continue_})
        return out


def default_consent() -> str:
    """The information and consent template (HTML) that a lab copies and edits.

    >>> "[ethics committee, reference number]" in default_consent()
    True
    """
    return resources.files("hlstudy.experiment").joinpath("templates/consent.html").read_text(encoding="utf-8")


def read_consent(path: str | Path | None) -> str:
    """The lab's information and consent text (HTML) from ``path``, or the template when None.

    >>> read_consent(None) == default_consent()
    True
    """
    if path is None:
        return default_consent()
    path = Path(path)
    try:
        consent = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputFileError(path, f"cannot read the consent text: {exc}") from None
    if not consent.strip():
        raise InputFileError(path, "the consent text is empty (start from `hlstudy experiment consent`)")
    return consent


def _without_comments(html: str) -> str:
    """HTML without its comments (the template's notes are for the lab, not the data)."""
    import re

    return re.sub(r"<!--.*?-->\s*", "", html, flags=re.S).strip()


def unedited_placeholders(consent_html: str) -> list[str]:
    """The ``[BRACKETED]`` parts of the template still in a consent text.

    >>> unedited_placeholders("<p>Run by [name of the researcher] at Lab X</p>")
    ['[name of the researcher]']
    """
    import re

    return re.findall(r"\[[^\]\n]{2,80}\]", _without_comments(consent_html))


def questionnaire_pages(codebook: dict[str, Item]) -> list[dict]:
    """The Likert items, one page per table (the paper's Tables III and IV first), each item
    with its statement and answer labels.

    >>> from hlstudy.paths import ProjectPaths
    >>> from hlstudy.cohorts.questionnaires import read_codebook
    >>> pages = questionnaire_pages(read_codebook(ProjectPaths.discover().codebook))
    >>> [(p["table"], len(p["items"])) for p in pages], pages[0]["items"][0]["anchors"][0]
    ([('influencing_factors', 4), ('collaboration', 4)], 'Strongly disagree')
    """
    likert = [item for item in codebook.values() if item.kind == "likert"]
    missing = [item.column for item in likert if not item.anchors]
    if missing:
        raise ExperimentError(f"the codebook's Likert items {', '.join(missing)} have no answer labels: add "
                              'anchors = ["...", ...] to each, or one [defaults] anchors list')
    tables = list(LIKERT_TABLES) + sorted({i.table for i in likert} - set(LIKERT_TABLES))
    pages = []
    for table in tables:
        items = [i for i in likert if i.table == table]
        if items:
            pages.append({"table": table,
                          "preamble": f"<p>{html_text(items[0].preamble or DEFAULT_PREAMBLE)}</p>",
                          # jsPsych shows a prompt and its labels as HTML: a lab's text stays text unless
                          # its codebook item says html = true.
                          "items": [{"item": i.column, "prompt": i.statement if i.html else html_text(i.statement),
                                     "anchors": [a if i.html else html_text(a) for a in i.anchors],
                                     "scale": list(i.scale)} for i in items]})
    return pages


def demographics_form(codebook: dict[str, Item]) -> dict | None:
    """The demographic items as one form (HTML the browser validates: a number within the
    item's range, one of its options), or None without such items.

    >>> from hlstudy.paths import ProjectPaths
    >>> from hlstudy.cohorts.questionnaires import read_codebook
    >>> form = demographics_form(read_codebook(ProjectPaths.discover().codebook))
    >>> form["items"], 'type="number" min="16" max="120"' in form["html"], "<option>Non-binary</option>" in form["html"]
    (['age', 'gender'], True, True)
    """
    items = [i for i in codebook.values() if i.table == "demographics" and i.kind in ("numeric", "categorical")]
    if not items:
        return None
    fields = []
    for item in items:
        # Every interpolated value escaped (an item key like 'x" onfocus=...' stays an attribute's text).
        key, statement = html_text(item.column), item.statement if item.html else html_text(item.statement)
        label = f'<label for="hlstudy-{key}">{statement}</label> '
        name = f'id="hlstudy-{key}" name="{key}" required'
        if item.kind == "numeric":
            bounds = (f' min="{item.range[0]:g}" max="{item.range[1]:g}"' if item.range else "")
            fields.append(f'{label}<input type="number"{bounds} step="1" {name}>')
        elif item.options:
            choices = "".join(f"<option>{html_text(option)}</option>" for option in item.options)
            fields.append(f'{label}<select {name}><option value="" disabled selected></option>{choices}</select>')
        else:
            fields.append(f'{label}<input type="text" {name}>')
    html = "".join(f'<p class="hlstudy-question">{field}</p>' for field in fields)
    return {"items": [i.column for i in items], "preamble": "<p>Finally, a little about you.</p>", "html": html}


def _template(name: str) -> bytes:
    return resources.files("hlstudy.experiment").joinpath(f"templates/{name}").read_bytes()


def _how_to_run(name: str, n_characters: int, n_practice: int, task: str = "rating", n_drawings: int = 0) -> str:
    if task == "forced-choice":
        what = (f"a forced choice (human or robot?) on {n_drawings} drawings, the {n_characters} robot drawings and "
                f"{n_drawings - n_characters} human demonstrations drawn the same way")
        order = "drawings"
        add = "hlstudy cohort add DATA --task forced-choice --name NEW-COHORT"
        kept = ("Practice trials are left out, each choice trial is an answer (`answer`: human or robot;\n"
                "`source`: who drew it), a confidence trial after it its confidence")
        unit, slider = "answers", "the confidence slider's"
    else:
        what, order = f"{n_characters} characters", "characters"
        add = "hlstudy cohort add DATA --format jspsych --name NEW-COHORT"
        kept = "Practice trials (their own stimuli, never rated) are left out, the slider value is the rating"
        unit, slider = "ratings", "the slider's"
    return f"""# Running this experiment

Built by hlstudy: {what},
{counted(n_practice, "practice trial")}, jsPsych at the pinned versions in `jspsych/versions.json`.

- **In the lab**: open `index.html?participant=P01` in a browser (or serve the folder:
  `python -m http.server` and open `http://localhost:8000/?participant=P01`). At the end the browser
  downloads `{name}_P01.csv`.
- **JATOS**: import the folder as a study component (`index.html` as its HTML file); JATOS serves
  `jatos.js`, and the data are stored with the study result. Give each participant
  `?participant=ID` in the study link, or JATOS' worker id is used.
- **Pavlovia**: push the folder to a Pavlovia project and add Pavlovia's jsPsych plugin
  (`<script src="lib/jspsych-pavlovia-....js">` in `index.html`); the experiment then runs
  its init and finish trials and Pavlovia stores the CSV.
- **Cognition.run**: upload the files of `stimuli/`, paste `config.js` and then `experiment.js`
  as the task code (set `"stimulus_folder": ""` in `config.js`); Cognition.run saves jsPsych's data.

The order of the {order} depends only on the participant id: the same id always gets
the same order (`hlstudy.experiment.trial_order(id, {order if order == "characters" else "stimuli_ids"})` gives
it in Python).

Read the data (one CSV per participant, or a JATOS export) with

    {add}

(DATA: the folder of the participants' CSV files; NEW-COHORT: a name of yours; {slider}
range is recorded in the data, so no --raw-min/--raw-max is needed; where hlstudy is not on
your PATH, run it as `.venv/bin/hlstudy` from the project folder).

{kept},
the questionnaire's answers go into the cohort's questionnaire.csv.

The data are kept as the participant goes: on JATOS each trial replaces the study result with
the data so far; elsewhere they are kept in the browser's storage until the final download.
A session that stops half way (a closed tab, a crash) is not lost: on JATOS its result holds
what was done; on a lab computer open `index.html?recover=1` in the same browser to download
every stopped session as `{name}_<participant>_stopped.csv`.  `cohort add` keeps their {unit}
and counts the sessions that stopped before the end. Ids from a recruitment platform (`?PROLIFIC_PID=...`,
`?workerId=...`) are personal data: `cohort add` refuses them unless `--drop-personal`, which
turns them into pseudonyms R001, R002, ... Edit the texts in `config.js` if needed; rebuilding
will not overwrite a file you changed (unless `--overwrite`).
"""


def _choice_stimuli(about: dict, characters: list[str], stimuli: dict[str, bytes]) -> list[dict]:
    """The drawings of a forced-choice experiment: each character's robot drawing and the set's human
    stimuli (``about["human"]``, from ``hlstudy stimuli --human``), each with its id, file, duration,
    character and source."""
    human = about.get("human") or []
    if not human:
        raise ExperimentError("the stimulus set has no human stimuli for the forced choice: make it with "
                              "`hlstudy stimuli --human` (one demonstration per character, drawn the same way)")
    robot = [{"id": stimulus_id("robot", c), "file": about["characters"][c]["file"],
              "duration_ms": round(1000 * float(about["characters"][c].get("duration_s", 0.0))), "character": c,
              "source": "robot"} for c in characters]
    people = []
    for k, item in enumerate(human, start=1):
        if not isinstance(item, dict) or item.get("file") not in stimuli:
            raise ExperimentError(f"the human stimulus {k} ({item.get('file') if isinstance(item, dict) else item!r}) "
                                  "is missing")
        people.append({"id": str(item["id"]), "file": item["file"],
                       "duration_ms": round(1000 * float(item.get("duration_s", 0.0))),
                       "character": parse_character(str(item.get("character", ""))), "source": "human"})
    ids = [c["id"] for c in robot + people]
    if len(set(ids)) != len(ids):
        raise ExperimentError("two drawings of the forced choice share an id")
    return robot + people


def experiment_files(stimuli: dict[str, bytes], about: dict, codebook: dict[str, Item], jspsych: dict[str, bytes],
                     *, texts: Texts, practice: int | None = None, name: str = DEFAULT_NAME,
                     wait_for_drawing: bool = True, version: str = "", task: str = "rating",
                     confidence: bool = False) -> dict[str, bytes]:
    """Every file of the experiment folder (relative path -> bytes).

    ``stimuli``: file name -> bytes, and ``about`` their description (``stimuli.json`` as
    :func:`hlstudy.stimuli.stimulus_set` writes it); ``jspsych``: from
    :func:`hlstudy.experiment.jspsych.jspsych_files`; ``wait_for_drawing``: Continue waits
    until the drawing has played to its end (and the slider was moved).  ``task``:
    ``"rating"`` (the paper's slider) or ``"forced-choice"`` (each robot drawing and each of the
    set's human stimuli once, "Was this written by a human or by a robot?" with two buttons,
    and with ``confidence`` a slider "How sure are you?" after each answer).  The same inputs
    give the same bytes.

    >>> about = {"format": "gif", "size_px": 8, "fps": 5,
    ...          "characters": {"A_Uppercase": {"file": "A_Uppercase.gif"}}}
    >>> files = experiment_files({"A_Uppercase.gif": b"GIF89a"}, about, {}, {"jspsych.js": b""},
    ...                          texts=Texts(consent="<p>ok</p>"), practice=0)
    >>> sorted(files)[:4]
    ['HOW-TO-RUN.md', 'config.js', 'experiment.css', 'experiment.js']
    """
    from hlstudy.experiment.stimulus_folder import check_description

    check_description(about)
    if task not in TASKS:
        raise ExperimentError(f"task {task!r} is not one of {', '.join(TASKS)}")
    characters = [parse_character(c) for c in about.get("characters", {})]
    if not characters:
        raise ExperimentError("the stimulus set describes no character")
    for char in characters:
        if about["characters"][char]["file"] not in stimuli:
            raise ExperimentError(f"the stimulus of {char} ({about['characters'][char]['file']}) is missing")
    available = list(about.get("practice") or [])
    practice = len(available) if practice is None else practice
    if not 0 <= practice <= len(available):
        raise ExperimentError(f"--practice {practice}: the stimulus set has {len(available)} practice stimuli (never "
                              "rated; `hlstudy stimuli --practice N` draws N human demonstrations for them): choose 0 "
                              f"to {len(available)}")
    chosen = available[:practice]
    for item in chosen:
        if item.get("file") not in stimuli:
            raise ExperimentError(f"the practice stimulus {item.get('id')!r} ({item.get('file')}) is missing")
    texts = replace(texts, consent=_without_comments(texts.consent))
    pages = questionnaire_pages(codebook) if codebook else []
    choices = _choice_stimuli(about, characters, stimuli) if task == "forced-choice" else []
    config = {
        "name": name, "built_with": f"hlstudy {version}".strip(), "format": about["format"],
        "size_px": int(about["size_px"]), "stimulus_folder": "stimuli/",
        "stimuli": {c: {"file": about["characters"][c]["file"],
                        "duration_ms": round(1000 * float(about["characters"][c].get("duration_s", 0.0)))}
                    for c in characters},
        "wait_for_drawing": wait_for_drawing,
        "characters": characters, "slider": SLIDER,
        "practice": [{"id": p["id"], "file": p["file"], "duration_ms": round(1000 * float(p.get("duration_s", 0.0)))}
                     for p in chosen],
        "participant_parameters": list(PARTICIPANT_PARAMETERS), "file_prefix": f"{name}_",
        "questionnaire": pages, "demographics": demographics_form(codebook) if codebook else None,
        "texts": texts.as_config(practice, len(choices) if choices else len(characters), task),
        "task": task, "choice_stimuli": choices,
        "confidence": CONFIDENCE if task == "forced-choice" and confidence else None,
    }
    config_js = ("/* Written by `hlstudy experiment build`: the study's settings and texts (edit here). */\n"
                 f"window.HLSTUDY_EXPERIMENT = {json.dumps(config, indent=1, ensure_ascii=False)};\n")
    versions = json.loads(jspsych.get("versions.json", b"[]"))
    jspsych_version = next((p["version"] for p in versions if p["name"] == "jspsych"), "")
    described = {"name": name, "built_with": config["built_with"], "characters": characters,
                 "practice": [{"id": p["id"], "from": p.get("from", "")} for p in chosen],
                 "wait_for_drawing": wait_for_drawing,
                 "slider": SLIDER, "stimuli": {k: about[k] for k in ("format", "size_px", "fps") if k in about},
                 "questionnaire_items": [i["item"] for p in pages for i in p["items"]]
                 + (config["demographics"]["items"] if config["demographics"] else []),
                 "jspsych": versions, "order": "hlstudy.experiment.trial_order(participant, characters)",
                 "read_with": "hlstudy cohort add DATA --format jspsych --name NEW-COHORT"}
    if task == "forced-choice":
        described.update(task=task, stimuli_ids=[c["id"] for c in choices], confidence=config["confidence"],
                         order="hlstudy.experiment.trial_order(participant, stimuli_ids)",
                         read_with="hlstudy cohort add DATA --task forced-choice --name NEW-COHORT")
    files = {
        "index.html": _template("index.html").replace(b"__JSPSYCH_VERSION__", jspsych_version.encode()),
        "experiment.js": _template("experiment.js"),
        "experiment.css": _template("experiment.css"),
        "config.js": config_js.encode("utf-8"),
        "HOW-TO-RUN.md": _how_to_run(name, len(characters), practice, task, len(choices)).encode(),
        "stimuli/stimuli.json": (json.dumps(about, indent=2) + "\n").encode(),
    }
    files.update({f"stimuli/{file}": data for file, data in stimuli.items()})
    files.update({f"jspsych/{file}": data for file, data in jspsych.items()})
    # the list lets a rebuild remove what an earlier build wrote and this one does not
    described["files"] = sorted([*files, "experiment.json"])
    files["experiment.json"] = (json.dumps(described, indent=2) + "\n").encode()
    return dict(sorted(files.items()))
