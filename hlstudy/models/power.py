"""Planning the next cohort: simulation-based power of the crossed model.

From a fitted rating model we take the intercept, the case effect and the three variance
components (rater, character, residual).  For each number of raters, ``n_sims`` cohorts
of that size rate all 52 characters; each is fitted with the package's REML engine and the
effect of interest is tested with the Satterthwaite t test at ``alpha``.  Power is the
share of significant tests, with its Monte-Carlo standard error ``sqrt(p (1 - p) / n)``
and a Wilson 95 % interval.

Effects: ``case`` (the uppercase - lowercase difference, in score points) or ``feature``
(points per SD of a per-character covariate, e.g. a trajectory feature's z-score).
Scores are simulated on the model's own (unbounded) scale, as power analyses of LMMs
usually do (Kumle, Vo & Draschkow 2021, Behav Res Methods; the ``simr`` approach).

Each rater count has its own random stream, ``default_rng([seed, n_raters])``, so adding a
count to the list leaves the others unchanged.  Run time: about 20 ms per simulated
cohort of 21 raters (1,092 ratings) on this machine, so 3 counts x 200 cohorts take
about 15 s.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from hlstudy.characters import CHARACTERS
from hlstudy.models.crossed import fit_crossed
from hlstudy.models.inference import satterthwaite

ALPHA = 0.05
N_SIMS = 200
POWER_SEED = 20261215


@dataclass(frozen=True)
class Components:
    """What the simulation draws from: fixed effects (points) and SDs (points)."""

    intercept: float
    case_effect: float
    sd_rater: float
    sd_character: float
    sd_residual: float

    @classmethod
    def from_model(cls, result) -> Components:
        """The components of a :class:`hlstudy.models.ModelResult` (score scale).

        >>> Components.from_model(fit_rating_model(study.ratings))  # doctest: +SKIP
        """
        v = result.fit.variances
        fixed = result.fixed["estimate"]
        case = float(fixed.get("caseUppercase", 0.0))
        intercept = float(fixed["Intercept"])
        return cls(intercept, case, float(np.sqrt(v["rater"])), float(np.sqrt(v["character"])),
                   float(np.sqrt(v["residual"])))


def wilson_interval(successes: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a proportion.

    >>> [round(v, 4) for v in wilson_interval(8, 10)]
    [0.4902, 0.9433]
    """
    z = stats.norm.ppf(0.5 + level / 2)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return float(centre - half), float(centre + half)


def simulate_power(components: Components, n_raters: list[int], effect: float, kind: str = "case",
                   covariate: np.ndarray | None = None, n_sims: int = N_SIMS, alpha: float = ALPHA,
                   seed: int = POWER_SEED, progress: bool = False) -> pd.DataFrame:
    """Power to detect ``effect`` for each rater count: one row per count.

    ``kind="case"``: ``effect`` replaces the case difference (points).  ``kind="feature"``:
    ``effect`` is points per unit of ``covariate`` (52 values in registry order, default a
    seeded standard-normal draw, standardised).

    >>> c = Components(72.0, 1.0, 15.0, 6.0, 18.0)
    >>> simulate_power(c, [21], 10.0, n_sims=20)["power"].item() > 0.9
    True
    """
    if kind not in ("case", "feature"):
        raise ValueError(f"kind must be 'case' or 'feature', not {kind!r}")
    n_chars = len(CHARACTERS)
    case = np.array([1.0 if c.case == "Uppercase" else 0.0 for c in CHARACTERS])
    if kind == "feature":
        if covariate is None:
            covariate = np.random.default_rng([seed, 0]).standard_normal(n_chars)
        covariate = np.asarray(covariate, dtype=float)
        if covariate.shape != (n_chars,) or not np.isfinite(covariate).all():
            raise ValueError(f"the covariate needs {n_chars} finite values in registry order")
        covariate = (covariate - covariate.mean()) / covariate.std(ddof=1)
    columns = [np.ones(n_chars), case] + ([covariate] if kind == "feature" else [])
    char_design = np.column_stack(columns)
    tested = 1 if kind == "case" else 2
    beta = np.array([components.intercept, effect if kind == "case" else components.case_effect]
                    + ([effect] if kind == "feature" else []))
    start = [np.array([components.sd_rater, components.sd_character]) / components.sd_residual]
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(n_raters) * n_sims, desc="power", unit="cohort")
    rows = []
    for raters in n_raters:
        rng = np.random.default_rng([seed, raters])
        a = np.repeat(np.arange(raters), n_chars)
        b = np.tile(np.arange(n_chars), raters)
        x = np.tile(char_design, (raters, 1))
        mean = x @ beta
        significant, estimates, dfs = 0, [], []
        for _ in range(n_sims):
            y = (mean + components.sd_rater * rng.standard_normal(raters)[a]
                 + components.sd_character * rng.standard_normal(n_chars)[b]
                 + components.sd_residual * rng.standard_normal(raters * n_chars))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                fit = fit_crossed(y, x, a, b, [f"b{j}" for j in range(x.shape[1])], starts=start)
                df, p = satterthwaite(fit)
            significant += bool(p[tested] < alpha)
            estimates.append(fit.beta[tested])
            dfs.append(df[tested])
            if bar is not None:
                bar.update()
        power = significant / n_sims
        low, high = wilson_interval(significant, n_sims)
        rows.append({"n_raters": raters, "n_ratings": raters * n_chars, "power": power,
                     "mc_se": float(np.sqrt(power * (1 - power) / n_sims)), "ci95_low": low, "ci95_high": high,
                     "n_sims": n_sims, "mean_estimate": float(np.mean(estimates)),
                     "median_df": float(np.median(dfs))})
    if bar is not None:
        bar.close()
    return pd.DataFrame(rows)


def power_tables(table: pd.DataFrame, components: Components, effect: float, kind: str, alpha: float,
                 seed: int, simulated: bool, name: str = "power") -> list:
    """The power table with the simulation's assumptions as notes."""
    from hlstudy.tables import Table

    unit = "points (uppercase - lowercase)" if kind == "case" else "points per SD of the feature"
    display = pd.DataFrame({
        "Raters": table["n_raters"].astype(str),
        "Ratings": table["n_ratings"].astype(str),
        "Power": table["power"].map("{:.3f}".format),
        "MC SE": table["mc_se"].map("{:.3f}".format),
        "95% CI (Wilson)": [f"[{lo:.2f}, {hi:.2f}]" for lo, hi in zip(table["ci95_low"], table["ci95_high"],
                                                                      strict=True)],
        "Median df": table["median_df"].map("{:.1f}".format),
    })
    note = (f"Effect {effect:g} {unit}; alpha {alpha:g}, Satterthwaite t test; {int(table['n_sims'].iloc[0])} "
            f"simulated cohorts per row (seed {seed}), all 52 characters rated by every rater. Drawn from the "
            f"fitted model: intercept {components.intercept:.2f}, case {components.case_effect:.2f}, SD rater "
            f"{components.sd_rater:.2f}, SD character {components.sd_character:.2f}, SD residual "
            f"{components.sd_residual:.2f}.")
    caption = f"Simulation-based power for a {'case difference' if kind == 'case' else 'feature effect'}"
    return [Table(name, caption, table, display, simulated, (note,))]


@dataclass(frozen=True)
class PowerPlan:
    """A power analysis with what it was computed from, ready to print or write."""

    table: pd.DataFrame
    components: Components
    effect: float
    kind: str
    feature: str | None
    alpha: float
    seed: int
    simulated: bool
    cohorts: tuple[str, ...]

    @property
    def label(self) -> str:
        """Legend label of the planned effect."""
        if self.kind == "case":
            return f"case difference {self.effect:g} points"
        return f"{self.feature or 'covariate'}: {self.effect:g} points/SD"

    def as_json(self) -> dict:
        """The ``hlstudy power --json`` object."""
        return {"kind": self.kind, "effect": self.effect, "feature": self.feature, "alpha": self.alpha,
                "seed": self.seed, "components": self.components.__dict__, "cohorts": list(self.cohorts),
                "simulated": self.simulated, "rows": self.table.to_dict(orient="records")}

    def write(self, out, name: str = "power", figure: bool = True) -> list:
        """Table (CSV, Markdown, LaTeX) and, unless ``figure=False``, the power-against-raters figure."""
        from hlstudy.figures.scores import power_figure
        from hlstudy.figures.style import save_figure
        from hlstudy.outputs import OutputFolder
        from hlstudy.tables import write_tables

        folder = OutputFolder.of(out)
        written = write_tables(power_tables(self.table, self.components, self.effect, self.kind, self.alpha,
                                            self.seed, self.simulated, name), folder)
        if figure:
            written += save_figure(power_figure({self.label: self.table}, self.simulated), folder, name)
        return written


def plan_power(paths, n_raters: list[int], effect: float, kind: str = "case", feature: str | None = None,
               n_sims: int = N_SIMS, alpha: float = ALPHA, seed: int = POWER_SEED, cohorts: list[str] | None = None,
               allow_mixed: bool = False, progress: bool = False) -> PowerPlan:
    """Fit the crossed model to the chosen cohorts and simulate the power of the next one.

    ``feature`` names a column of the generated trajectories' feature table; its values
    across the 52 characters become the covariate of a ``kind="feature"`` effect.

    >>> plan = plan_power(ProjectPaths.at("."), [10, 21], 3.0)  # doctest: +SKIP
    """
    from hlstudy.characters import CHAR_IDS
    from hlstudy.cohorts import load_study
    from hlstudy.errors import HlstudyError
    from hlstudy.kinematics.features import FEATURE_DICTIONARY
    from hlstudy.models import fit_rating_model

    if kind == "feature" and feature and feature not in FEATURE_DICTIONARY:
        raise HlstudyError(f"unknown feature {feature!r}; see features_dictionary.csv")
    study = load_study(paths, cohorts, allow_mixed=allow_mixed)
    components = Components.from_model(fit_rating_model(study.ratings, ["case"], simulated=study.simulated))
    covariate = None
    if kind == "feature" and feature:
        from hlstudy.data import load_generated
        from hlstudy.kinematics.features import trajectory_features

        table = trajectory_features(load_generated(paths.generated))
        if feature not in table.columns:
            raise HlstudyError(f"unknown feature {feature!r}; see features_dictionary.csv")
        covariate = table.set_index(table["char_id"].astype(str))[feature].reindex(list(CHAR_IDS)).to_numpy(float)
        if not np.isfinite(covariate).all():
            raise HlstudyError(f"feature {feature!r} is NaN for some characters; choose one defined for all 52")
    result = simulate_power(components, n_raters, effect, kind, covariate, n_sims, alpha, seed, progress)
    return PowerPlan(result, components, effect, kind, feature, alpha, seed, study.simulated, study.cohorts)
