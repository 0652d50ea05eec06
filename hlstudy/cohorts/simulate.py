"""The project's own simulated rater cohort, calibrated to the paper's published numbers.

The study's rating and questionnaire files are not public, so everything runs out of the box
on a cohort drawn from this documented, seeded generative model.  Everything computed from
it is marked SIMULATED.

Ratings: a logit-normal model with crossed rater and character effects,

    z[r, c] = mu + case_effect * (+1/2 Uppercase, -1/2 Lowercase) + u[r] + v[c] + e[r, c]
    score   = 100 * sigmoid(z),   raw = raw_min + score / 100 * (raw_max - raw_min)

* u[r]: rater leniency; the normal quantiles (Blom) times ``sd_rater`` in a seeded random
  order over raters (so one cohort of 21 is not pushed around by the luck of 21 draws).
* v[c]: character effect; the normal quantiles (Blom) times ``sd_character``, placed so that
  the paper's three highest characters (o, S, c) and three lowest (F, j, k) get the extreme
  quantiles in the paper's order, the other 46 in a seeded random order.
* e[r, c]: N(0, ``sd_residual``) noise, double-centred (zero mean for every rater and every
  character), so the design alone sets the ranking of raters and characters on the logit
  scale and the paper's named extremes stay the extremes.

Questionnaire answers: each Likert item has a latent normal cut at 1.5, 2.5, 3.5, 4.5
(ordinal thresholds) whose location and scale give the paper's mean and SD (Tables III,
IV) exactly in expectation; a cohort's answers are the item's quantiles at stratified
probabilities, handed to raters in the order of a latent attitude (loading
``attitude_loading``) so that items correlate as questionnaire items do.

Calibration: :func:`calibrate` minimises, over (mu, case_effect, sd_rater, sd_character,
sd_residual), the squared standardised distance between the *expected* cohort statistics
(the mean over ``n_seeds`` simulated cohorts with common random numbers) and the paper's
numbers.  The defaults below are its result, ``calibrate()`` with 100 seeds
(``tests/test_simulate.py`` checks that they are a minimum of its misfit).  Expected values
at the defaults: mean 71.9, SD 22.6, 81.5 % above 50, character means 57.5-84.1, case
difference 1.0 points.  The one target it cannot reach is the rater-mean range: the
paper's 50.02-96.15 is skewed to the top, and a normal rater effect gives about 43-92.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.special import expit

from hlstudy.characters import CHAR_IDS, CHARACTERS
from hlstudy.paper import PAPER_DEMOGRAPHICS, PAPER_LIKERT, PAPER_RATINGS
from hlstudy.paths import ProjectPaths
from hlstudy.scale import NEUTRAL_SCORE

SIMULATED_COHORT = "simulated-paper"  # the cohort the project ships
SIMULATED_FORCED_CHOICE = "simulated-forced-choice"  # its forced-choice cohort (hlstudy.cohorts.simulate_forced_choice)
THRESHOLDS = np.array([1.5, 2.5, 3.5, 4.5])


@dataclass(frozen=True)
class SimulationParameters:
    """Parameters of the simulated cohort (logit scale unless stated)."""

    n_raters: int = 21
    mu: float = 1.2824
    case_effect: float = 0.0798
    sd_rater: float = 0.882
    sd_character: float = 0.3964
    sd_residual: float = 1.1312
    attitude_loading: float = 0.7
    raw_min: float = 0.0
    raw_max: float = 1.0
    raw_decimals: int = 4
    seed: int = 20260314


def character_effects(sd_character: float, rng: np.random.Generator) -> np.ndarray:
    """v[c] in registry order: Blom quantiles * sd, paper's extremes placed at the ends."""
    n = len(CHAR_IDS)
    quantiles = blom_quantiles(n) * sd_character
    lowest = list(PAPER_RATINGS["lowest"])          # F, j, k  -> lowest three, in order
    highest = list(PAPER_RATINGS["highest"])[::-1]  # c, S, o  -> highest three, o on top
    middle = [c for c in CHAR_IDS if c not in lowest + highest]
    order = lowest + [middle[i] for i in rng.permutation(len(middle))] + highest
    effects = dict(zip(order, quantiles, strict=True))
    return np.array([effects[c] for c in CHAR_IDS])


def blom_quantiles(n: int) -> np.ndarray:
    """Standard normal quantiles at the Blom plotting positions (i - 3/8) / (n + 1/4).

    >>> blom_quantiles(3).round(3).tolist()
    [-0.869, 0.0, 0.869]
    """
    from scipy import special  # stats.norm.ppf's own function: importing scipy.stats costs 1-2 s

    return special.ndtri((np.arange(1, n + 1) - 0.375) / (n + 0.25))


def rater_ids(n_raters: int) -> list[str]:
    """Zero-padded rater ids of a simulated cohort.

    >>> rater_ids(3)
    ['R1', 'R2', 'R3']
    """
    width = len(str(n_raters))
    return [f"R{r + 1:0{width}d}" for r in range(n_raters)]


def simulate_scores(params: SimulationParameters, character_shift: np.ndarray | None = None) -> pd.DataFrame:
    """One cohort's scores: rater, char_id, trial (1..52, randomised order), score (0-100).

    ``character_shift`` (logit scale, registry order) is added to every character's effect:
    it plants a known effect, e.g. ``0.3 * z(feature)``, to check that an analysis finds it.

    >>> simulate_scores(SimulationParameters(n_raters=3)).shape
    (156, 4)
    """
    rng = np.random.default_rng(params.seed)
    v = character_effects(params.sd_character, rng)
    u = blom_quantiles(params.n_raters)[rng.permutation(params.n_raters)] * params.sd_rater
    e = rng.standard_normal((params.n_raters, len(CHAR_IDS))) * params.sd_residual
    e = e - e.mean(axis=0, keepdims=True) - e.mean(axis=1, keepdims=True) + e.mean()
    case = np.array([0.5 if c.case == "Uppercase" else -0.5 for c in CHARACTERS])
    if character_shift is not None:
        shift = np.asarray(character_shift, dtype=float)
        if shift.shape != v.shape:
            raise ValueError(f"character_shift needs {v.size} values in registry order, got {shift.shape}")
        v = v + shift
    z = params.mu + params.case_effect * case[None, :] + u[:, None] + v[None, :] + e
    trials = np.argsort(rng.random((params.n_raters, len(CHAR_IDS))), axis=1).argsort(axis=1) + 1
    return pd.DataFrame({
        "rater": np.repeat(rater_ids(params.n_raters), len(CHAR_IDS)),
        "char_id": np.tile(CHAR_IDS, params.n_raters),
        "trial": trials.ravel(),
        "score": 100.0 * expit(z).ravel(),
    })


def cohort_statistics(scores: pd.DataFrame) -> dict[str, float]:
    """The paper's rating statistics of one cohort (mean, sd, share above 50, ranges)."""
    s = scores["score"]
    by_rater = scores.groupby("rater")["score"].mean()
    by_char = scores.groupby("char_id", observed=True)["score"].mean()
    upper = scores["char_id"].astype(str).str.endswith("Uppercase")
    return {
        "mean": float(s.mean()), "sd": float(s.std(ddof=1)), "share_above_50": float((s > NEUTRAL_SCORE).mean()),
        "rater_mean_min": float(by_rater.min()), "rater_mean_max": float(by_rater.max()),
        "character_mean_min": float(by_char.min()), "character_mean_max": float(by_char.max()),
        "case_difference": float(s[upper].mean() - s[~upper].mean()),
    }


# target, scale (how far off counts as one unit of misfit)
CALIBRATION_TARGETS = {
    "mean": (PAPER_RATINGS["mean"], 0.5),
    "sd": (PAPER_RATINGS["sd"], 0.5),
    "share_above_50": (PAPER_RATINGS["share_above_50"], 0.01),
    "rater_mean_min": (PAPER_RATINGS["rater_mean_min"], 3.0),
    "rater_mean_max": (PAPER_RATINGS["rater_mean_max"], 1.5),
    "character_mean_min": (PAPER_RATINGS["character_mean_min"], 1.5),
    "character_mean_max": (PAPER_RATINGS["character_mean_max"], 1.5),
    "case_difference": (PAPER_RATINGS["uppercase_mean"] - PAPER_RATINGS["lowercase_mean"], 0.5),
}


def expected_statistics(params: SimulationParameters, n_seeds: int = 100) -> dict[str, float]:
    """Mean of :func:`cohort_statistics` over cohorts with seeds 0..n_seeds-1."""
    runs = [cohort_statistics(simulate_scores(replace(params, seed=s))) for s in range(n_seeds)]
    return {k: float(np.mean([r[k] for r in runs])) for k in runs[0]}


def calibrate(n_seeds: int = 100, start: SimulationParameters | None = None) -> SimulationParameters:
    """The documented search behind the default parameters (Nelder-Mead, common random numbers).

    Takes about 55 s with the default 100 seeds; ``calibrate()`` gives the defaults.
    """
    from scipy import optimize  # lazily: the command line starts faster

    start = start or SimulationParameters()
    names = ("mu", "case_effect", "sd_rater", "sd_character", "sd_residual")

    def misfit(x: np.ndarray) -> float:
        if min(x[2:]) <= 0:
            return 1e9
        got = expected_statistics(replace(start, **dict(zip(names, x, strict=True))), n_seeds)
        return float(sum(((got[k] - t) / w) ** 2 for k, (t, w) in CALIBRATION_TARGETS.items()))

    x0 = np.array([getattr(start, n) for n in names])
    result = optimize.minimize(misfit, x0, method="Nelder-Mead",
                               options={"xatol": 1e-4, "fatol": 1e-3, "maxiter": 400})
    return replace(start, **{n: round(float(v), 4) for n, v in zip(names, result.x, strict=True)})


def likert_latent(mean: float, sd: float) -> tuple[float, float]:
    """Location and scale of the latent normal whose 1-5 categories have this mean and SD."""
    from scipy import optimize, stats  # lazily: the command line starts faster

    def moments(p: np.ndarray) -> np.ndarray:
        cdf = stats.norm.cdf((THRESHOLDS - p[0]) / abs(p[1]))
        probs = np.diff(np.concatenate([[0.0], cdf, [1.0]]))
        k = np.arange(1, 6)
        m = probs @ k
        return np.array([m - mean, np.sqrt(probs @ (k - m) ** 2) - sd])

    solution = optimize.fsolve(moments, x0=np.array([mean, sd]), full_output=True)
    loc, scale = solution[0]
    return float(loc), float(abs(scale))


def simulate_questionnaire(params: SimulationParameters) -> pd.DataFrame:
    """One row per rater: rater, the eight Likert items (1-5), age (years), gender."""
    from scipy import stats  # lazily: the command line starts faster

    rng = np.random.default_rng([params.seed, 1])
    n = params.n_raters
    raters = rater_ids(n)
    probs = (np.arange(n) + rng.random(n)) / n  # stratified: one draw per n-tile
    attitude = rng.standard_normal(n)
    columns: dict[str, object] = {"rater": raters}
    lam = params.attitude_loading
    for column, (_, _, mean, sd) in PAPER_LIKERT.items():
        loc, scale = likert_latent(mean, sd)
        answers = np.searchsorted(THRESHOLDS, loc + scale * stats.norm.ppf(np.sort(rng.permutation(probs)))) + 1
        latent = lam * attitude + np.sqrt(1 - lam**2) * rng.standard_normal(n)
        ranks = np.argsort(np.argsort(latent))
        columns[column] = answers[ranks]
    d = PAPER_DEMOGRAPHICS
    spread = d["age_mean"] - d["age_min"]
    sigma = np.sqrt(np.log1p((d["age_sd"] / spread) ** 2))
    excess = np.exp(np.log(spread) - sigma**2 / 2 + sigma * stats.norm.ppf(rng.permutation(probs)))
    columns["age"] = np.clip(np.round(d["age_min"] + excess), d["age_min"], d["age_max"]).astype(int)
    gender = np.array(["male"] * round(d["male"] * n / d["n"]) + ["female"] * n)[:n]
    columns["gender"] = gender[rng.permutation(n)]
    return pd.DataFrame(columns)


def simulated_ratings(params: SimulationParameters) -> pd.DataFrame:
    """A simulated cohort's canonical ratings: rater, char_id, raw (``raw_decimals``
    decimals on [raw_min, raw_max]), score (0-100 from raw), trial."""
    from hlstudy.cohorts.normalise import normalise_slider

    scores = simulate_scores(params)
    raw = (params.raw_min + scores["score"] / 100.0 * (params.raw_max - params.raw_min)).round(params.raw_decimals)
    return pd.DataFrame({"rater": scores["rater"], "char_id": scores["char_id"], "raw": raw,
                         "score": normalise_slider(raw.to_numpy(), params.raw_min, params.raw_max).scores,
                         "trial": scores["trial"]})


def write_simulated_cohort(paths: ProjectPaths, name: str = SIMULATED_COHORT,
                           params: SimulationParameters | None = None, replace_existing: bool = False) -> list[Path]:
    """Write ``ratings/NAME/`` (cohort.toml, ratings.csv, questionnaire.csv, provenance.json)
    atomically, as ``cohort add`` writes a cohort; every rating row carries ``data = SIMULATED``.

    >>> import tempfile
    >>> from dataclasses import replace
    >>> project = ProjectPaths.at(tempfile.mkdtemp())
    >>> [p.name for p in write_simulated_cohort(project, "demo", replace(SimulationParameters(), n_raters=3))]
    ['cohort.toml', 'provenance.json', 'questionnaire.csv', 'ratings.csv']
    """
    from hlstudy.cohorts.folders import CohortMeta, write_cohort

    params = params or SimulationParameters()
    settings = ", ".join(f"{k}={v}" for k, v in asdict(params).items())
    meta = CohortMeta(
        name=name, raw_min=params.raw_min, raw_max=params.raw_max, simulated=True,
        lab="hlstudy simulator (no real raters)", site="", date="", questionnaire=True,
        notes="SIMULATED cohort from hlstudy.cohorts.simulate, calibrated to the paper's published "
              f"summary numbers; not real data. Parameters: {settings}",
    )
    provenance = {"format_version": 1, "simulated": {"flag": True, "why": "written by hlstudy simulate"},
                  "ratings": {"source": "hlstudy.cohorts.simulate", "parameters": asdict(params)},
                  "questionnaire": {"source": "hlstudy.cohorts.simulate", "parameters": asdict(params)}}
    return write_cohort(paths, meta, simulated_ratings(params), simulate_questionnaire(params), provenance,
                        replace_existing=replace_existing)


def resemblance_to_simulated(ratings: pd.DataFrame, references: dict[str, pd.DataFrame]) -> str | None:
    """Why ``ratings`` look like a simulated cohort's, or None.

    A rater matches a simulated rater when at least half of their ratings (and at least
    five) equal that rater's, on the 0-100 score or on the raw value (to 1e-9 of the
    range), whatever the raters are called; the cohort resembles the reference when at
    least half of its raters match.  So a copy, a renamed copy or an edited copy of the
    simulator's output is recognised, and real ratings (which share values only by
    chance, never for half of a rater's 52 characters at once) are not.

    >>> ref = simulated_ratings(SimulationParameters(n_raters=4))
    >>> resemblance_to_simulated(ref.assign(rater=ref["rater"] + "x"), {"sim": ref})
    '4 of 4 raters rated exactly as raters of sim'
    """
    incoming = _matrices(ratings)
    for label, reference in references.items():
        theirs = _matrices(reference)
        matched = np.zeros(incoming["score"].shape[0], dtype=bool)
        for key, tolerance in (("score", 1e-7), ("raw", None)):
            a, b = incoming[key], theirs[key]
            tol = tolerance if tolerance is not None else 1e-9 * max(1.0, float(np.nanmax(np.abs(b))))
            present = np.isfinite(a).sum(axis=1)
            for start in range(0, a.shape[0], 1000):  # blocks keep memory at ~1000 x refs x 52
                block = a[start:start + 1000]
                equal = np.abs(block[:, None, :] - b[None, :, :]) <= tol  # NaN compares False
                best = equal.sum(axis=2).max(axis=1)
                matched[start:start + 1000] |= best >= np.maximum(5, 0.5 * present[start:start + 1000])
        if matched.size and matched.sum() >= 0.5 * matched.size:
            return f"{int(matched.sum())} of {matched.size} raters rated exactly as raters of {label}"
    return None


def _matrices(ratings: pd.DataFrame) -> dict[str, np.ndarray]:
    frame = ratings.assign(char_id=ratings["char_id"].astype(str), rater=ratings["rater"].astype(str))
    out = {}
    for key in ("score", "raw"):
        out[key] = (frame.pivot_table(index="rater", columns="char_id", values=key, aggfunc="first", sort=False)
                    .reindex(columns=list(CHAR_IDS)).to_numpy(dtype=float))
    return out


def simulated_references(paths: ProjectPaths) -> dict[str, pd.DataFrame]:
    """What a new cohort is compared with: the simulator's default output and every
    simulated cohort of the project (read leniently: an unreadable one is skipped)."""
    from hlstudy.cohorts.folders import load_cohort, scan_cohorts
    from hlstudy.errors import HlstudyError

    references = {"the simulator's default output": simulated_ratings(SimulationParameters())}
    for entry in scan_cohorts(paths):
        if not entry.of_kind("rating") or not entry.meta.simulated:
            continue
        try:
            references[f"the simulated cohort {entry.name!r}"] = load_cohort(paths.ratings / entry.name).ratings
        except HlstudyError:
            continue
    return references
