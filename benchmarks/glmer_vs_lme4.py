"""hl.glmer beside lme4's glmer on a forced-choice design of 100,000 answers, side by side, run by run
(``.venv/bin/python benchmarks/glmer_vs_lme4.py [--rounds N] [--raters R]``; needs R with lme4).

The design: R raters (default 1,000) each judge 100 stimuli (52 robot trajectories, 48 human
demonstrations) as human or robot, answers drawn from a seeded logistic model with crossed rater
and stimulus intercepts; ``answer ~ source + (1 | rater) + (1 | stimulus)``, binomial, Laplace.
Each round fits it in both, alternating which goes first (lme4 with its default control, timed
by ``system.time`` around ``glmer`` alone), and prints the times, the log-likelihoods and the
largest differences in the estimates and SEs.  The data are written to a temporary folder only.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
from lmer_vs_lmertest import run_r  # noqa: E402 - the benchmarks' own R runner

FORMULA = "answer ~ source + (1 | rater) + (1 | stimulus)"
FIT = r"""
suppressPackageStartupMessages(library(lme4))
d <- read.csv(commandArgs(TRUE)[1])
t <- system.time(m <- glmer(answer ~ source + (1 | rater) + (1 | stimulus), d, family = binomial))[["elapsed"]]
co <- summary(m)$coefficients
cat(jsonlite::toJSON(list(time = t, loglik = as.numeric(logLik(m)), estimate = co[, 1], se = co[, 2]),
                     digits = NA, auto_unbox = TRUE), "\n")
"""


def forced_choice_design(n_raters: int, n_stimuli: int = 100, seed: int = 20261224) -> pd.DataFrame:
    """Seeded answers (1 = judged human) of ``n_raters`` raters to ``n_stimuli`` stimuli, 52 of them robot."""
    rng = np.random.default_rng(seed)
    rater, stimulus = np.repeat(np.arange(n_raters), n_stimuli), np.tile(np.arange(n_stimuli), n_raters)
    source = np.where(stimulus < 52, "robot", "human")
    eta = (0.3 - 0.8 * (source == "robot") + rng.normal(0, 0.7, n_raters)[rater]
           + rng.normal(0, 0.5, n_stimuli)[stimulus])
    answer = (rng.random(len(eta)) < 1 / (1 + np.exp(-eta))).astype(int)
    return pd.DataFrame({"answer": answer, "source": source, "rater": [f"r{i:04d}" for i in rater],
                         "stimulus": [f"s{i:03d}" for i in stimulus]})


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--raters", type=int, default=1000)
    args = parser.parse_args(argv)
    if shutil.which("Rscript") is None:
        print("Rscript not found: install R with lme4 to run this comparison")
        return 1
    import hlstudy as hl

    data = forced_choice_design(args.raters)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "answers.csv"
        data.to_csv(path, index=False)
        print(f"{len(data):,} answers ({args.raters:,} raters x 100 stimuli): {FORMULA}")
        for round_ in range(args.rounds):
            order = ("hlstudy", "lme4") if round_ % 2 == 0 else ("lme4", "hlstudy")
            times = {}
            for who in order:
                if who == "hlstudy":
                    start = time.perf_counter()
                    fit = hl.glmer(FORMULA, data)
                    times[who] = time.perf_counter() - start
                else:
                    ref = json.loads(run_r(FIT, str(path)).strip().splitlines()[-1])
                    times[who] = ref["time"]
            gap = {k: float(np.max(np.abs(fit.fixed[k].to_numpy() - np.asarray(ref[k])) / np.abs(ref[k])))
                   for k in ("estimate", "se")}
            print(f"  round {round_ + 1}: hlstudy {times['hlstudy']:.2f} s, lme4 {times['lme4']:.2f} s: "
                  f"{times['lme4'] / times['hlstudy']:.1f}x; logLik {fit.loglik:.6f} vs {ref['loglik']:.6f}; "
                  f"max rel. difference estimate {gap['estimate']:.1e}, SE {gap['se']:.1e}")
            sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
