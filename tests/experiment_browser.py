"""A scripted participant of the built rating experiment, in a real headless Chromium.

Used by ``tests/test_experiment.py`` and ``docs/make_screenshots.py``.  The participant
answers as a person would: clicks the buttons, moves each slider with the keyboard (Home,
then one arrow press per step: exact positions, real input events) and ticks the Likert
options; the browser then downloads the jsPsych CSV as it would for a lab.
"""

from __future__ import annotations

import contextlib
import functools
import http.server
import os
import shutil
import threading
import time
from collections.abc import Iterator
from pathlib import Path

CHROMIUM = os.environ.get("HLSTUDY_CHROMIUM", "/usr/bin/chromium")
CHROMEDRIVER = os.environ.get("HLSTUDY_CHROMEDRIVER", "/usr/bin/chromedriver")


def browser_missing() -> str | None:
    """Why no browser test can run here (None if it can)."""
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed (pip install -e '.[test]')"
    for program in (CHROMIUM, CHROMEDRIVER):
        if not (Path(program).is_file() or shutil.which(program)):
            return f"{program} is missing (Debian: apt-get install chromium chromium-driver)"
    return None


def browser_or_skip() -> None:
    """Skip a browser test where no browser can run, or fail it where one must
    (``HLSTUDY_REQUIRE_BROWSER``, as CI sets)."""
    import pytest

    missing = browser_missing()
    if missing:
        if os.environ.get("HLSTUDY_REQUIRE_BROWSER"):
            pytest.fail(f"the browser test must run here (HLSTUDY_REQUIRE_BROWSER): {missing}")
        pytest.skip(missing)


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args) -> None:  # noqa: D102 - the test's output stays readable
        pass


@contextlib.contextmanager
def serve(folder: Path) -> Iterator[str]:
    """The folder on a loopback web server (as a host would serve it); yields its address."""
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_Quiet, directory=str(folder)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()


@contextlib.contextmanager
def chromium(downloads: Path, width: int = 1100, height: int = 1000):
    """A headless Chromium that saves downloads into ``downloads`` without asking."""
    from selenium import webdriver

    downloads.mkdir(parents=True, exist_ok=True)
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for argument in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu",
                     f"--window-size={width},{height}", "--hide-scrollbars"):
        options.add_argument(argument)
    options.add_experimental_option("prefs", {"download.default_directory": str(downloads),
                                              "download.prompt_for_download": False})
    driver = webdriver.Chrome(service=webdriver.ChromeService(executable_path=CHROMEDRIVER), options=options)
    try:
        driver.execute_cdp_cmd("Browser.setDownloadBehavior", {"behavior": "allow", "downloadPath": str(downloads)})
        yield driver
    finally:
        driver.quit()


#: How often a wait looks again (selenium's default is 0.5 s: half a second lost on every
#: screen change that is not there at the first look, which was most of a session's time).
POLL_S = 0.02


def waiting(driver, timeout_s: float):
    """A WebDriverWait that looks every ``POLL_S`` seconds, up to ``timeout_s``."""
    from selenium.webdriver.support.ui import WebDriverWait

    return WebDriverWait(driver, timeout_s, poll_frequency=POLL_S)


def _click(driver, wait, text: str):
    """Click the button that says ``text`` once it can be clicked; returns it."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions as ec

    button = wait.until(ec.element_to_be_clickable((By.XPATH, f"//button[normalize-space()={text!r}]")))
    button.click()
    return button


#: What the participant sees now, in one call: null while ``arguments[0]`` (the previous
#: screen's element) is still on the page or nothing can be done yet.
SCREEN_JS = """
const previous = arguments[0];
if (previous && document.contains(previous)) return null;
const slider = document.getElementById('jspsych-html-slider-response-response');
if (slider) {
  const next = document.getElementById('jspsych-html-slider-response-next');
  const stimulus = document.querySelector('.hlstudy-stimulus');
  const phase = document.querySelector('.hlstudy-phase');
  if (!next || !stimulus || !phase) return null;
  return {kind: 'rating', slider: slider, next: next, file: stimulus.getAttribute('data-file'),
          counter: phase.textContent.trim(), next_enabled: !next.disabled};
}
if (document.getElementById('jspsych-survey-likert-form')) return {kind: 'likert'};
const button = document.querySelector('.jspsych-btn');
if (button && !button.disabled) return {kind: 'button', button: button};
return null;
"""


def shown_stimulus_sha256(driver) -> str:
    """SHA-256 of the bytes the page shows as the current stimulus (read back by the page)."""
    return driver.execute_async_script("""
        const done = arguments[arguments.length - 1];
        const src = document.querySelector(".hlstudy-stimulus").src;
        fetch(src).then(r => r.arrayBuffer()).then(b => crypto.subtle.digest("SHA-256", b)).then(d =>
            done(Array.from(new Uint8Array(d)).map(x => x.toString(16).padStart(2, "0")).join("")));""")


def _screen_after(driver, previous):
    """:data:`SCREEN_JS` once ``previous`` has left the page (a removed element cannot even
    be passed to the page: WebDriver calls it stale)."""
    from selenium.common.exceptions import StaleElementReferenceException

    try:
        return driver.execute_script(SCREEN_JS, previous)
    except StaleElementReferenceException:
        return driver.execute_script(SCREEN_JS, None)


def take_part(driver, url: str, participant: str | None, positions: dict[str, int], answers: dict[str, int], *,
              practice_position: int = 50, screenshots: dict[str, Path] | None = None,
              wait_drawing_s: float = 0.0, digests: dict[str, str] | None = None,
              demographics: dict[str, str] | None = None, on_screen=None) -> list[str]:
    """One participant from consent to the end; returns the characters in the order shown.

    ``participant``: the id given in the address (None: none given, as on a host that
    supplies its own).
    ``positions``: slider position (0-100) per character; ``answers``: the Likert answer
    (1-5) per codebook item; ``screenshots``: ``{"rating": path, "likert": path}`` to save
    the 5th rating trial (after ``wait_drawing_s`` seconds) and the first questionnaire page;
    ``digests``: filled with the SHA-256 of the bytes each rated stimulus was shown from;
    ``demographics``: what to enter on the demographics form (by field name);
    ``on_screen(driver, kind, button_selector)``: called on each screen as it appears (kind
    ``button``, ``rating``, ``likert``, ``form``), before anything is clicked.
    """
    from selenium.webdriver.common.keys import Keys
    wait = waiting(driver, 30)
    driver.get(f"{url}/index.html" + (f"?participant={participant}" if participant is not None else ""))
    previous = _click(driver, wait, "I agree")
    shown: list[str] = []
    rated = 0
    while True:
        # the next screen (once the previous one is gone): a slider trial, a button page whose
        # button is enabled (it may wait, e.g. for the stimuli to load) or the questionnaire;
        # read in one call, since every WebDriver call costs tens of milliseconds
        screen = wait.until(lambda d, gone=previous: _screen_after(d, gone))
        if screen["kind"] == "likert":
            break
        if screen["kind"] == "button":
            if on_screen:
                on_screen(driver, "button", ".jspsych-btn")
            screen["button"].click()
            previous = screen["button"]
            continue
        slider, next_button = screen["slider"], screen["next"]
        character = Path(screen["file"]).stem
        practice = screen["counter"].startswith("Practice")
        value = practice_position if practice else positions[character]
        assert not screen["next_enabled"], "Continue must wait until the slider is moved"
        if on_screen:
            on_screen(driver, "rating", "#jspsych-html-slider-response-next")
        # as a keyboard user would: Home, then Page Up (a tenth of the range) and arrows, which
        # is 19 key presses at most where arrows alone took up to 100 (seconds per participant)
        slider.send_keys(Keys.HOME + Keys.PAGE_UP * (value // 10) + Keys.ARROW_RIGHT * (value % 10))
        if not practice:
            shown.append(character)
            if digests is not None:
                digests[character] = shown_stimulus_sha256(driver)
            rated += 1
            if screenshots and rated == 5 and "rating" in screenshots:
                time.sleep(wait_drawing_s)
                driver.save_screenshot(str(screenshots["rating"]))
        # enabled by the slider's input and, by default, the drawing's end; the click itself
        # fails if the button is hidden or covered
        wait.until(lambda d, button=next_button: d.execute_script("return !arguments[0].disabled;", button))
        next_button.click()
        previous = slider
    questionnaire(driver, wait, answers, demographics, on_screen, screenshots)
    wait.until(lambda d: "Thank you" in d.page_source)
    return shown


def questionnaire(driver, wait, answers: dict[str, int], demographics: dict[str, str] | None, on_screen=None,
                  screenshots: dict[str, Path] | None = None) -> None:
    """The Likert pages (``answers``: 1-5 per codebook item) and the demographics form, as a
    participant fills them in (the form first sent empty: the browser refuses it)."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions as ec

    page = 0
    while driver.find_elements(By.ID, "jspsych-survey-likert-form"):
        form = driver.find_element(By.ID, "jspsych-survey-likert-form")
        for options in driver.find_elements(By.CSS_SELECTOR, "ul.jspsych-survey-likert-opts"):
            item = options.get_attribute("data-name")
            options.find_element(By.CSS_SELECTOR, f"input[value='{answers[item] - 1}']").click()
        if on_screen:
            on_screen(driver, "likert", "#jspsych-survey-likert-next")
        if screenshots and page == 0 and "likert" in screenshots:
            driver.save_screenshot(str(screenshots["likert"]))
        driver.find_element(By.ID, "jspsych-survey-likert-next").click()
        wait.until(ec.staleness_of(form))
        page += 1
        wait.until(lambda d: d.find_elements(By.ID, "jspsych-survey-likert-form")
                   or d.find_elements(By.ID, "jspsych-survey-html-form") or "Thank you" in d.page_source)
    if driver.find_elements(By.ID, "jspsych-survey-html-form"):
        from selenium.webdriver.support.ui import Select

        form = driver.find_element(By.ID, "jspsych-survey-html-form")
        submit = driver.find_element(By.ID, "jspsych-survey-html-form-next")
        if on_screen:
            on_screen(driver, "form", "#jspsych-survey-html-form-next")
        submit.click()  # nothing filled in: the browser refuses the form (required fields)
        assert driver.find_elements(By.ID, "jspsych-survey-html-form")
        for name, value in (demographics or {}).items():
            # looked up by the attribute's value, not a selector: a codebook key may hold quotes
            field = driver.execute_script("return Array.from(arguments[0].querySelectorAll('[name]'))"
                                          ".find(e => e.getAttribute('name') === arguments[1]);", form, name)
            if field.tag_name == "select":
                Select(field).select_by_visible_text(value)
            else:
                field.send_keys(value)
        submit.click()
        wait.until(ec.staleness_of(form))


def wait_for_download(folder: Path, name: str, timeout_s: float = 30) -> Path:
    """The downloaded file once the browser has finished writing it."""
    target = folder / name
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if target.is_file() and not (folder / f"{name}.crdownload").exists():
            return target
        time.sleep(0.1)
    raise AssertionError(f"{target} was not downloaded; the folder holds {sorted(p.name for p in folder.iterdir())}")


#: The forced choice's screens: a drawing with its two buttons, the confidence slider, a page.
CHOICE_SCREEN_JS = """
const previous = arguments[0];
if (previous && document.contains(previous)) return null;
const stimulus = document.querySelector('.hlstudy-stimulus');
const buttons = Array.from(document.querySelectorAll('.jspsych-btn'));
if (stimulus && buttons.length === 2) {
  const phase = document.querySelector('.hlstudy-phase');
  return {kind: 'choice', buttons: buttons, file: stimulus.getAttribute('data-file'),
          counter: phase ? phase.textContent.trim() : '', enabled: buttons.every(b => !b.disabled)};
}
const slider = document.getElementById('jspsych-html-slider-response-response');
const next = document.getElementById('jspsych-html-slider-response-next');
if (slider && next) return {kind: 'confidence', slider: slider, next: next};
if (document.getElementById('jspsych-survey-likert-form')) return {kind: 'likert'};
const button = document.querySelector('.jspsych-btn');
if (button && !button.disabled) return {kind: 'button', button: button};
return null;
"""


def take_choice_part(driver, url: str, participant: str, answers: dict[str, str], confidence: dict[str, int] | None,
                     likert: dict[str, int], demographics: dict[str, str] | None = None) -> list[str]:
    """One participant of the forced-choice experiment from consent to the end; returns the files of
    the drawings judged, in the order shown.  ``answers``: "human" or "robot" per stimulus file
    stem; ``confidence``: the confidence slider's position (0-100) per stimulus file stem."""
    from selenium.common.exceptions import StaleElementReferenceException
    from selenium.webdriver.common.keys import Keys

    def screen_after(previous):
        try:
            return driver.execute_script(CHOICE_SCREEN_JS, previous)
        except StaleElementReferenceException:
            return driver.execute_script(CHOICE_SCREEN_JS, None)

    wait = waiting(driver, 30)
    driver.get(f"{url}/index.html?participant={participant}")
    previous = _click(driver, wait, "I agree")
    shown: list[str] = []
    last = None
    while True:
        screen = wait.until(lambda d, gone=previous: screen_after(gone))
        if screen["kind"] == "likert":
            break
        if screen["kind"] == "button":
            screen["button"].click()
            previous = screen["button"]
            continue
        if screen["kind"] == "choice":
            stem = Path(screen["file"]).stem
            practice = screen["counter"].startswith("Practice")
            label = "Human" if (practice or answers[stem] == "human") else "Robot"
            if not practice:
                shown.append(stem)
                last = stem
            wait.until(lambda d, b=screen["buttons"]: d.execute_script("return arguments[0].every(x => !x.disabled);",
                                                                       b))
            button = next(b for b in screen["buttons"] if b.text.strip() == label)
            button.click()
            previous = button
            continue
        value = confidence[last]
        slider = screen["slider"]
        slider.send_keys(Keys.HOME + Keys.PAGE_UP * (value // 10) + Keys.ARROW_RIGHT * (value % 10))
        screen["next"].click()
        previous = slider
    questionnaire(driver, wait, likert, demographics)
    wait.until(lambda d: "Thank you" in d.page_source)
    return shown
