"""hl.lmer beside lmerTest on the two shapes where a crossed-intercept engine is slow, side by side,
run by run (``.venv/bin/python benchmarks/lmer_vs_lmertest.py [--rounds N]``; needs R with lme4,
lmerTest and nlme, e.g. Debian's r-cran-lmertest):

* two large crossed factors: lme4's ``InstEval`` (73,421 ratings, 2,972 students x 1,128
  lecturers, a 28-level department x service interaction),
  ``y ~ service + (1 | s) + (1 | d) + (1 | dept:service)``, and a 20,000-row subset of it;
* a correlated random slope: nlme's ``MathAchieve`` (7,185 pupils in 160 schools),
  ``MathAch ~ SES + MEANSES + (1 + SES | School)``.

Each round fits each model in both (lmerTest: ``lmer`` + ``summary``, Satterthwaite df; hlstudy:
``hl.lmer`` with its Satterthwaite df), alternating which goes first, and prints the times, the
criteria and the largest difference in the fixed effects, SEs and df.  The data come from R's
packages at run time and are never written into the repository.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

EXPORT = r"""
suppressPackageStartupMessages({library(lme4); library(nlme)})
out <- commandArgs(TRUE)[1]
data(InstEval, package = "lme4"); write.csv(InstEval, file.path(out, "insteval.csv"), row.names = FALSE)
data(MathAchieve, package = "nlme")
write.csv(as.data.frame(MathAchieve), file.path(out, "mathach.csv"), row.names = FALSE)
"""
FIT = r"""
suppressPackageStartupMessages({library(lme4); library(lmerTest)})
args <- commandArgs(TRUE)
d <- read.csv(args[1])
for (v in strsplit(args[3], ",")[[1]]) d[[v]] <- factor(d[[v]])
t <- system.time({m <- lmerTest::lmer(as.formula(args[2]), data = d, REML = TRUE); s <- summary(m)})[["elapsed"]]
co <- coef(s)
cat(jsonlite::toJSON(list(time = t, criterion = REMLcrit(m), estimate = co[, 1], se = co[, 2], df = co[, 3],
                          evaluations = m@optinfo$feval), digits = NA, auto_unbox = TRUE), "\n")
"""
CASES = {
    "InstEval (73,421 ratings; 2,972 x 1,128 crossed, 28-level interaction)":
        ("insteval.csv", "y ~ service + (1 | s) + (1 | d) + (1 | dept:service)", ["s", "d", "dept", "service"], None),
    "InstEval, first 20,000 rows":
        ("insteval.csv", "y ~ service + (1 | s) + (1 | d) + (1 | dept:service)", ["s", "d", "dept", "service"], 20000),
    "MathAchieve (7,185 pupils; correlated slope over 160 schools)":
        ("mathach.csv", "MathAch ~ SES + MEANSES + (1 + SES | School)", ["School"], None),
}


def run_r(script: str, *args: str) -> str:
    """Run an R script with arguments; its standard output (a failure ends the benchmark with R's error)."""
    with tempfile.NamedTemporaryFile("w", suffix=".R", delete=False) as f:
        f.write(script)
    run = subprocess.run(["Rscript", f.name, *args], capture_output=True, text=True, check=False)
    Path(f.name).unlink()
    if run.returncode != 0:
        raise SystemExit(f"Rscript failed: {run.stderr.strip()[-500:]}")
    return run.stdout


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args(argv)
    if shutil.which("Rscript") is None:
        print("Rscript not found: install R with lme4, lmerTest and nlme to run this comparison")
        return 1
    import hlstudy as hl

    with tempfile.TemporaryDirectory() as tmp:
        run_r(EXPORT, tmp)
        for label, (file, formula, factors, rows) in CASES.items():
            data = pd.read_csv(Path(tmp) / file)
            if rows:
                data = data.iloc[:rows]
            for v in factors:
                data[v] = data[v].astype(str)
            path = Path(tmp) / f"case_{len(data)}_{file}"
            data.to_csv(path, index=False)
            print(f"\n{label}: {formula}")
            for round_ in range(args.rounds):
                order = ("hlstudy", "lmerTest") if round_ % 2 == 0 else ("lmerTest", "hlstudy")
                times = {}
                for who in order:
                    if who == "hlstudy":
                        start = time.perf_counter()
                        fit = hl.lmer(formula, data)
                        times[who] = time.perf_counter() - start
                    else:
                        ref = json.loads(run_r(FIT, str(path), formula, ",".join(factors)).strip().splitlines()[-1])
                        times[who] = ref["time"]
                fixed = fit.fixed
                gaps = {k: float(np.max(np.abs(fixed[c].to_numpy() - np.asarray(ref[k], dtype=float))
                                        / np.abs(np.asarray(ref[k], dtype=float))))
                        for k, c in (("estimate", "estimate"), ("se", "se"), ("df", "df"))}
                print(f"  round {round_ + 1}: hlstudy {times['hlstudy']:.2f} s ({fit.evaluations} evaluations), "
                      f"lmerTest {times['lmerTest']:.2f} s ({ref['evaluations']} evaluations): "
                      f"{times['lmerTest'] / times['hlstudy']:.1f}x; criterion {fit.criterion:.6f} vs "
                      f"{ref['criterion']:.6f}; max rel. difference estimate {gaps['estimate']:.1e}, "
                      f"SE {gaps['se']:.1e}, df {gaps['df']:.1e}")
                sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
