"""One table of hlstudy's speed beside the reference tools, measured in the same invocation
(`make bench` runs it after the pytest benchmarks; alone: `.venv/bin/python benchmarks/speed_table.py`).

Rows: the crossed REML fit and fit + Satterthwaite df on 104,000 and 1,040,000 seeded ratings
(2,000 and 20,000 raters x 52 characters) beside lme4 / lmerTest through ``Rscript`` (when R
with lme4 and lmerTest is installed; otherwise the row says the reference was not run);
``hl.lmer`` with by-rater case slopes, ``score ~ case + (1 + case | rater) + (1 | character)``,
and with intercepts only, on about as many ratings with 5 % of the cells missing
(benchmarks/study_design.py) beside ``lmerTest::lmer`` + ``summary()``; then
the learner on all 52 characters, the human features command and the whole report (no
reference tool exists for those; the authors' MATLAB learner took 252-279 s under Octave,
REFERENCES.md).  ``--quick`` leaves out the 1,040,000-rating rows and the report.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

REPO = Path(__file__).resolve().parents[1]
R_SCRIPT = r"""
suppressPackageStartupMessages({library(lme4); library(lmerTest)})
d <- read.csv(commandArgs(TRUE)[1])
d$rater <- factor(d$rater); d$char_id <- factor(d$char_id)
fit <- system.time(m <- lme4::lmer(score ~ case + (1 | rater) + (1 | char_id), data = d, REML = TRUE))[["elapsed"]]
both <- system.time({m2 <- lmerTest::lmer(score ~ case + (1 | rater) + (1 | char_id), data = d, REML = TRUE);
                     s <- summary(m2, ddf = "Satterthwaite")})[["elapsed"]]
cat(sprintf('{"fit": %.4f, "satterthwaite": %.4f}\n', fit, both))
"""


def _ratings(n_raters: int) -> pd.DataFrame:
    from hlstudy.cohorts.simulate import SimulationParameters, simulate_scores

    scores = simulate_scores(replace(SimulationParameters(), n_raters=n_raters, seed=1))
    return scores.assign(case=np.where(scores["char_id"].str.endswith("Uppercase"), "Uppercase", "Lowercase"))


def _best_of(fn, rounds: int) -> float:
    times = []
    for _ in range(rounds):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def _r_times(frame: pd.DataFrame) -> dict | None:
    if shutil.which("Rscript") is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        data, script = Path(tmp) / "d.csv", Path(tmp) / "t.R"
        frame[["rater", "char_id", "case", "score"]].to_csv(data, index=False)
        script.write_text(R_SCRIPT)
        run = subprocess.run(["Rscript", str(script), str(data)], capture_output=True, text=True, check=False)
    if run.returncode != 0:
        return None
    return json.loads(run.stdout.strip().splitlines()[-1])


def _model_rows(n_raters: int, rounds: int) -> list[tuple[str, float | None, str, float, str]]:
    from hlstudy.models.crossed import fit_crossed
    from hlstudy.models.inference import satterthwaite

    frame = _ratings(n_raters)
    a = pd.factorize(frame["rater"])[0]
    b = pd.factorize(frame["char_id"])[0]
    x = np.column_stack([np.ones(len(frame)), (frame["case"] == "Uppercase").to_numpy(float)])
    y = frame["score"].to_numpy()
    fit_time = _best_of(lambda: fit_crossed(y, x, a, b, ["(Intercept)", "caseUppercase"]), rounds)
    both_time = _best_of(lambda: satterthwaite(fit_crossed(y, x, a, b, ["(Intercept)", "caseUppercase"])), rounds)
    ref = _r_times(frame)
    n = f"{len(frame):,}"
    return [(f"crossed REML fit, {n} ratings", ref and ref["fit"], "lme4", fit_time, "<= 0.1 x lme4"),
            (f"fit + Satterthwaite, {n}", ref and ref["satterthwaite"], "lmerTest", both_time, "<= 0.1 x lmerTest")]


LMER_SCRIPT = r"""
suppressPackageStartupMessages({library(lme4); library(lmerTest)})
d <- read.csv(commandArgs(TRUE)[1]); d$rater <- factor(d$rater); d$character <- factor(d$character)
f <- as.formula(commandArgs(TRUE)[2])
t <- system.time({m <- lmerTest::lmer(f, data = d, REML = TRUE); s <- summary(m, ddf = "Satterthwaite")})
cat(sprintf('{"time": %.4f, "criterion": %.8f}\n', t[["elapsed"]], REMLcrit(m)))
"""


def _lmer_rows(n_raters: int, rounds: int) -> list[tuple[str, float | None, str, float, str]]:
    import hlstudy as hl

    sys.path.insert(0, str(Path(__file__).parent))
    from study_design import slope_ratings

    frame = slope_ratings(n_raters)
    rows = []
    for label, formula in (("slopes", "score ~ case + (1 + case | rater) + (1 | character)"),
                           ("intercepts", "score ~ case + (1 | rater) + (1 | character)")):
        ours = _best_of(lambda f=formula: hl.lmer(f, frame), rounds)
        ref = None
        if shutil.which("Rscript") is not None:
            with tempfile.TemporaryDirectory() as tmp:
                data, script = Path(tmp) / "d.csv", Path(tmp) / "t.R"
                frame.to_csv(data, index=False)
                script.write_text(LMER_SCRIPT)
                run = subprocess.run(["Rscript", str(script), str(data), formula], capture_output=True, text=True,
                                     check=False)
            if run.returncode == 0:
                ref = json.loads(run.stdout.strip().splitlines()[-1])["time"]
        rows.append((f"hl.lmer {label}, {len(frame):,}", ref, "lmerTest", ours, "<= 0.1 x lmerTest"))
    return rows


def _command_time(argv: list[str], rounds: int = 1) -> float:
    return _best_of(lambda: subprocess.run(argv, check=True, capture_output=True), rounds)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="leave out the 1,040,000-rating rows and the report")
    args = parser.parse_args()
    hl = str(REPO / ".venv" / "bin" / "hlstudy")
    rows = _model_rows(2000, 3) + _lmer_rows(2000, 3)
    if not args.quick:
        rows += _model_rows(20000, 1) + _lmer_rows(20000, 1)
    with tempfile.TemporaryDirectory() as tmp:
        rows.append(("hlstudy learn --all (52 characters)", None, "authors' MATLAB under Octave: 252-279 s",
                     _command_time([hl, "learn", "--all", "--out", str(Path(tmp) / "learned")]), "<= 5 s"))
        rows.append(("hlstudy features --human --out DIR", None, "-",
                     _command_time([hl, "features", "--human", "--out", str(Path(tmp) / "features"),
                                    "--overwrite"], 3), "<= 1.5 s"))
        if not args.quick:
            rows.append(("hlstudy report --force", None, "-",
                         _command_time([hl, "report", "--force", "--out", str(Path(tmp) / "report")]), "<= 20 s"))
    print(f"{'work':<40} {'reference':>10} {'hlstudy':>9} {'ratio':>7}  target")
    for name, ref_time, ref_name, ours, target in rows:
        reference = f"{ref_time:.2f} s" if ref_time else ("not run" if ref_name in ("lme4", "lmerTest") else "-")
        ratio = f"{ref_time / ours:.1f}x" if ref_time else ""
        print(f"{name:<40} {reference:>10} {ours:>7.2f} s {ratio:>7}  {target}"
              + (f"  ({ref_name})" if ref_name not in ("lme4", "lmerTest", "-") else ""))
    if shutil.which("Rscript") is None:
        print("R (lme4, lmerTest) is not installed: the reference rows were not run.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
