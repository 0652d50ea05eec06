"""Writes the README's pictures of the rating experiment: a rating trial and a questionnaire
page as a participant sees them (headless Chromium), and one stimulus GIF.

    .venv/bin/python docs/make_screenshots.py      # needs chromium + chromium-driver, selenium

Everything is built from the published trajectories into a temporary folder; only the three
pictures are written into docs/.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))

from experiment_browser import browser_missing, chromium, serve, take_part  # noqa: E402

from hlstudy.characters import CHAR_IDS  # noqa: E402
from hlstudy.cli import main  # noqa: E402
from hlstudy.cohorts.questionnaires import read_codebook  # noqa: E402

STIMULUS = "A_Lowercase"


def run() -> int:
    missing = browser_missing()
    if missing:
        print(f"cannot take the screenshots: {missing}", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        if main(["--root", str(REPO), "experiment", "build", "--out", str(tmp / "experiment")]) != 0:
            return 1
        codebook = read_codebook(REPO / "questionnaires" / "codebook.toml")
        answers = {c: 4 for c, item in codebook.items() if item.kind == "likert"}
        with serve(tmp / "experiment") as url, chromium(tmp / "downloads", width=900, height=860) as driver:
            take_part(driver, url, "P01", dict.fromkeys(CHAR_IDS, 73), answers, wait_drawing_s=4.5,
                      demographics={"age": "34", "gender": "Female"},
                      screenshots={"rating": REPO / "docs" / "rating_trial.png",
                                   "likert": REPO / "docs" / "likert_page.png"})
        if main(["--root", str(REPO), "stimuli", "--out", str(tmp / "small"), "--size", "240"]) != 0:
            return 1
        shutil.copy(tmp / "small" / f"{STIMULUS}.gif", REPO / "docs" / f"stimulus_{STIMULUS}.gif")
    print("wrote docs/rating_trial.png, docs/likert_page.png and docs/stimulus_A_Lowercase.gif")
    return 0


if __name__ == "__main__":
    raise SystemExit(run())
