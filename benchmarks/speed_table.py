"""One table of hlstudy's speed beside the reference tools, measured in the same invocation
(`make bench` runs it after the pytest benchmarks; alone: `.venv/bin/python benchmarks/speed_table.py`).

Rows: the rating model's REML fit and fit + Satterthwaite df (``hl.lmer``) on 104,000 and 1,040,000 seeded ratings
(2,000 and 20,000 raters x 52 characters) beside lme4 / lmerTest through ``Rscript`` (when R
with lme4 and lmerTest is installed; otherwise the row says the reference was not run);
``hl.lmer`` with by-rater case slopes, ``score ~ case + (1 + case | rater) + (1 | character)``,
and with intercepts only, on about as many ratings with 5 % of the cells missing
(benchmarks/study_design.py) beside ``lmerTest::lmer`` + ``summary()``; then
then the whole commands of issue 27 (the report, ``model --cohort big --json`` on 104,000
ratings, ``learn --all``, ``features --human``, ``cohort add`` of a 104,000-row long CSV) on
a scratch project, with ``--before REV`` beside the same commands run with the package of
commit REV (no reference tool exists for those).  ``--quick`` leaves out the
1,040,000-rating rows and the report.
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
    import hlstudy as hl

    frame = _ratings(n_raters)
    formula = "score ~ case + (1 | rater) + (1 | char_id)"
    fit_time = _best_of(lambda: hl.lmer(formula, frame, inference=False), rounds)
    both_time = _best_of(lambda: hl.lmer(formula, frame), rounds)
    ref = _r_times(frame)
    n = f"{len(frame):,}"
    return [(f"REML fit, {n} ratings", ref and ref["fit"], "lme4", fit_time, "<= 0.1 x lme4"),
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


def _command_time(argv: list[str], rounds: int = 1, env: dict | None = None, cwd: Path | None = None) -> float:
    return _best_of(lambda: subprocess.run(argv, check=True, capture_output=True, env=env, cwd=cwd), rounds)


def _project(root: Path, big: bool = True) -> Path:
    """A scratch project: the shipped cohort and codebook, the dataset linked in, (``big``) a
    simulated 2,000-rater cohort ``big`` (104,000 ratings), and a 104,000-row long CSV of
    another seed."""
    from hlstudy.cohorts.simulate import SimulationParameters, simulate_scores

    for name in ("ratings", "questionnaires"):
        shutil.copytree(REPO / name, root / name)
    data = Path(__import__("os").environ.get("HLSTUDY_DATA_DIR") or REPO / "demonstrations")
    (root / "demonstrations").symlink_to(data.resolve(), target_is_directory=True)
    if big:
        subprocess.run([sys.executable, "-m", "hlstudy.cli", "--root", str(root), "simulate", "--name", "big",
                        "--raters", "2000"], check=True, capture_output=True)
    scores = simulate_scores(replace(SimulationParameters(), n_raters=2000, seed=2))
    long = pd.DataFrame({"participant": "lab-" + scores["rater"].astype(str), "character": scores["char_id"],
                         "trial": scores["trial"], "rating": scores["score"].round(2)})
    long.to_csv(root / "export_104000.csv", index=False)
    return root


def _whole_commands(root: Path, fresh: Path, shipped: Path, codes: dict[str, Path | None],
                    quick: bool) -> dict[str, dict[str, float]]:
    """Wall time (s) of the issue-27 commands, whole (start-up and imports included), per
    package in ``codes`` (label -> a source tree, e.g. an older commit's, or None: the
    installed one); ``cohort add`` into ``fresh`` (a project holding the shipped cohort only: no
    other large cohort to check the new one against), the report on ``shipped`` (the shipped
    cohort only, as ``make report`` runs on a fresh clone).  The packages take turns round by
    round (before, after, before, after ...), so that a machine whose speed drifts (a shared
    VM's can by 1.7x within an hour) slows both alike.  The commands run from the project folder,
    so that ``python -m`` does not find this repository's package before ``code``."""
    import os

    for code in codes.values():
        # Every tree byte-compiled, as Python leaves it after a first run (unless
        # PYTHONDONTWRITEBYTECODE is set, as on some CI machines): start-up is then the imports.
        subprocess.run([sys.executable, "-m", "compileall", "-q", str((code or REPO) / "hlstudy")], check=True)
    hl = [sys.executable, "-m", "hlstudy.cli"]
    times: dict[str, dict[str, float]] = {label: {} for label in codes}
    with tempfile.TemporaryDirectory() as tmp:
        commands = [
            ("model", [*hl, "model", "--cohort", "big", "--json"], 3, root),
            ("cohort_add", [*hl, "cohort", "add", str(root / "export_104000.csv"), "--name", "lab-b",
                            "--raw-min", "0", "--raw-max", "100", "--replace"], 3, fresh),
            ("learn", [*hl, "learn", "--all", "--out", str(Path(tmp) / "learned")], 1, root),
            ("features", [*hl, "features", "--human", "--out", str(Path(tmp) / "features"), "--overwrite"], 3, root),
        ]
        if not quick:
            commands.append(("report", [*hl, "report", "--force", "--out", str(Path(tmp) / "report")], 1, shipped))
        for key, argv, rounds, project in commands:
            for _ in range(rounds):
                for label, code in codes.items():
                    env = dict(os.environ, HLSTUDY_ROOT=str(project), **({"PYTHONPATH": str(code)} if code else {}))
                    took = _command_time(argv, 1, env, project)
                    times[label][key] = min(took, times[label].get(key, took))
    return times


COMMAND_ROWS = (("report", "hlstudy report --force", "<= 20 s"),
                ("model", "hlstudy model --cohort big --json (104,000)", "<= 1.5 s"),
                ("learn", "hlstudy learn --all (52 characters)", "<= 5 s"),
                ("features", "hlstudy features --human --out DIR", "<= 1.5 s"),
                ("cohort_add", "hlstudy cohort add, 104,000-row long CSV", "<= 2 s"))


def _source_of(rev: str, into: Path) -> Path | None:
    """The package source of commit ``rev`` (git archive), to time the commands as they were;
    None (and why, on stderr) when this clone does not have it (a shallow clone)."""
    archive = subprocess.run(["git", "-C", str(REPO), "archive", rev, "hlstudy"], capture_output=True)
    if archive.returncode != 0:
        print(f"no before column: {rev} is not in this clone ({archive.stderr.decode().strip()})", file=sys.stderr)
        return None
    into.mkdir(parents=True, exist_ok=True)
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive.stdout, check=True)
    return into


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="leave out the 1,040,000-rating rows and the report")
    parser.add_argument("--commands", action="store_true", help="the whole commands only (no model rows, no R)")
    parser.add_argument("--before", metavar="REV",
                        help="also time the whole commands with the package of commit REV (e.g. f43d6ca, before "
                             "issue 27) on the same scratch project: a before -> after table")
    args = parser.parse_args()
    rows = [] if args.commands else _model_rows(2000, 3) + _lmer_rows(2000, 3)
    if not args.quick and not args.commands:
        rows += _model_rows(20000, 1) + _lmer_rows(20000, 1)
    with tempfile.TemporaryDirectory() as tmp:
        root, fresh = _project(Path(tmp) / "project"), _project(Path(tmp) / "fresh", big=False)
        shipped = _project(Path(tmp) / "shipped", big=False)
        code = _source_of(args.before, Path(tmp) / "before") if args.before else None
        timed = _whole_commands(root, fresh, shipped, {"before": code, "after": None} if code else {"after": None},
                                args.quick)
        after, before = timed["after"], timed.get("before", {})
    if rows:
        print(f"{'work':<44} {'reference':>10} {'hlstudy':>9} {'ratio':>7}  target")
    for name, ref_time, ref_name, ours, target in rows:
        reference = f"{ref_time:.2f} s" if ref_time else ("not run" if ref_name in ("lme4", "lmerTest") else "-")
        ratio = f"{ref_time / ours:.1f}x" if ref_time else ""
        print(f"{name:<44} {reference:>10} {ours:>7.2f} s {ratio:>7}  {target}")
    print()
    print(f"{'whole command (wall, best of 3, taking turns; report, learn: 1)':<58} {'before':>9} {'after':>9}  target")
    for key, label, target in COMMAND_ROWS:
        if key in after:
            was = f"{before[key]:.2f} s" if key in before else "-"
            print(f"{label:<58} {was:>9} {after[key]:>7.2f} s  {target}")
    if before:
        print(f"before: the package of {args.before}; after: this checkout; the same project, machine and run, "
              "the two taking turns.")
    print("The authors' MATLAB learner took 252-279 s under Octave (REFERENCES.md).")
    if shutil.which("Rscript") is None:
        print("R (lme4, lmerTest) is not installed: the reference rows were not run.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
