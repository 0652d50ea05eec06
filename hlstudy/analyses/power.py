"""Planning the next cohort: simulation-based power of the crossed model.

From a fitted rating model we take the intercept, the case effect and the three variance
components (rater, character, residual).  For each number of raters, ``n_sims`` cohorts
of that size rate all 52 characters; each is fitted by REML and the effect of interest is
tested with the Satterthwaite t test at ``alpha``.  The cohorts are complete and balanced,
where REML and Satterthwaite's df have closed forms (:mod:`hlstudy.models.balanced`; the
general engine agrees on every cohort of a seed, tests/test_power.py), so a cohort costs
microseconds rather than an optimiser run.  Power is the
share of significant tests, with its Monte-Carlo standard error ``sqrt(p (1 - p) / n)``
and a Wilson 95 % interval.

Effects: ``case`` (the uppercase - lowercase difference, in score points) or ``feature``
(points per SD of a per-character covariate, e.g. a trajectory feature's z-score).
Scores are simulated on the model's own (unbounded) scale, as power analyses of LMMs
usually do (Kumle, Vo & Draschkow 2021, Behav Res Methods; the ``simr`` approach).

Each rater count has its own random stream, ``default_rng([seed, n_raters])``, so adding a
count to the list leaves the others unchanged.  Run time: 3 counts x 200 cohorts of up to
42 raters take about 0.1 s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import special

from hlstudy.characters import CHAR_IDS, CHARACTERS
from hlstudy.models.balanced import fit_balanced_crossed
from hlstudy.models.design import INTERCEPT, ModelError
from hlstudy.provenance import Provenance, provenance_of
from hlstudy.results import Result

ALPHA = 0.05
N_SIMS = 200
POWER_SEED = 20261215
DEFAULT_RATERS = (10, 21, 42)
DEFAULT_CASE_DIFFERENCE = 3.0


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
        """The components of a fitted rating model,
        :class:`hlstudy.analyses.rating_model.ModelResult` (score scale).

        >>> from hlstudy.cohorts import load_ratings
        >>> from hlstudy.analyses.rating_model import fit_rating_model
        >>> c = Components.from_model(fit_rating_model(load_ratings()))
        >>> round(c.intercept, 2), round(c.case_effect, 2), round(c.sd_residual, 2)
        (71.52, 1.03, 18.1)
        """
        v = result.variances
        fixed = result.fixed["estimate"]
        case = float(fixed.get("caseUppercase", 0.0))
        intercept = float(fixed[INTERCEPT])
        return cls(intercept, case, float(np.sqrt(v["rater"])), float(np.sqrt(v["character"])),
                   float(np.sqrt(v["residual"])))


def wilson_interval(successes: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a proportion.

    >>> [round(v, 4) for v in wilson_interval(8, 10)]
    [0.4902, 0.9433]
    """
    z = special.ndtri(0.5 + level / 2)  # stats.norm.ppf, without importing scipy.stats
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return float(centre - half), float(centre + half)


def simulated_cohorts(components: Components, char_means: np.ndarray, n_raters: int, n_sims: int,
                      seed: int = POWER_SEED) -> np.ndarray:
    """``n_sims`` complete cohorts of ``n_raters`` raters, shape ``(n_sims, n_raters, 52)`` (score
    points): ``char_means`` (the fixed part per character) plus a rater, a character and a
    residual draw, from the stream ``default_rng([seed, n_raters])`` (per cohort: the raters',
    then the characters', then the residuals' standard normals).

    >>> c = Components(72.0, 1.0, 15.0, 6.0, 18.0)
    >>> simulated_cohorts(c, np.full(52, 72.0), 10, 3).shape
    (3, 10, 52)
    """
    rng = np.random.default_rng([seed, n_raters])
    n_chars = len(char_means)
    cohorts = np.empty((n_sims, n_raters, n_chars))
    for k in range(n_sims):
        rater = rng.standard_normal(n_raters)
        character = rng.standard_normal(n_chars)
        residual = rng.standard_normal(n_raters * n_chars).reshape(n_raters, n_chars)
        cohorts[k] = (char_means + components.sd_rater * rater[:, None] + components.sd_character * character
                      + components.sd_residual * residual)
    return cohorts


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
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(n_raters) * n_sims, desc="power", unit="cohort")
    rows = []
    for raters in n_raters:
        fit = fit_balanced_crossed(simulated_cohorts(components, char_design @ beta, raters, n_sims, seed),
                                   char_design)
        significant = int(np.sum(fit.p_values[:, tested] < alpha))
        power = significant / n_sims
        low, high = wilson_interval(significant, n_sims)
        rows.append({"n_raters": raters, "n_ratings": raters * n_chars, "power": power,
                     "mc_se": float(np.sqrt(power * (1 - power) / n_sims)), "ci95_low": low, "ci95_high": high,
                     "n_sims": n_sims, "mean_estimate": float(np.mean(fit.beta[:, tested])),
                     "median_df": float(np.median(fit.df[:, tested]))})
        if bar is not None:
            bar.update(n_sims)
    if bar is not None:
        bar.close()
    return pd.DataFrame(rows)


@dataclass(frozen=True, repr=False)
class PowerResult(Result):
    """A power analysis with what it was computed from.

    Attributes
    ----------
    table : DataFrame
        One row per rater count: ``n_raters``, ``n_ratings``, ``power``, ``mc_se``,
        ``ci95_low``, ``ci95_high`` (Wilson), ``n_sims``, ``mean_estimate``, ``median_df``.
    components : Components
        Intercept, case effect and SDs the cohorts were drawn from.
    """

    table: pd.DataFrame
    components: Components
    effect: float
    kind: str
    feature: str | None
    alpha: float
    seed: int
    provenance: Provenance = Provenance()

    @property
    def simulated(self) -> bool:
        """True if the components come from simulated ratings."""
        return self.provenance.simulated

    @property
    def label(self) -> str:
        """Legend label of the planned effect."""
        if self.kind == "case":
            return f"case difference {self.effect:g} points"
        return f"{self.feature or 'covariate'}: {self.effect:g} points/SD"

    def to_dict(self) -> dict:
        """The ``hlstudy power --json`` object."""
        return {"kind": self.kind, "effect": self.effect, "feature": self.feature, "alpha": self.alpha,
                "seed": self.seed, "components": self.components.__dict__, "cohorts": list(self.provenance.cohorts),
                "simulated": self.simulated, "rows": self.table.to_dict(orient="records")}

    def summary(self) -> str:
        """The power per rater count as a text table, under what was planned."""
        mark = "SIMULATED DATA. " if self.simulated else ""
        head = f"{mark}Power to detect a {self.label} at alpha {self.alpha:g} (seed {self.seed}):"
        shown = self.table[["n_raters", "n_ratings", "power", "mc_se", "ci95_low", "ci95_high", "n_sims"]]
        return head + "\n" + shown.to_string(index=False, float_format=lambda v: f"{v:.3f}")


def _covariate_values(covariate: pd.Series | np.ndarray | None, feature: str | None) -> np.ndarray | None:
    """A covariate in registry order (a Series indexed by character id, or 52 values)."""
    if covariate is None:
        return None
    if isinstance(covariate, pd.Series):
        values = covariate.set_axis(covariate.index.astype(str)).reindex(list(CHAR_IDS)).to_numpy(float)
    else:
        values = np.asarray(covariate, dtype=float)
    name = f"feature {feature!r}" if feature else "the covariate"
    if values.shape != (len(CHAR_IDS),):
        raise ModelError(f"{name} needs one value per character ({len(CHAR_IDS)}), got {values.size}")
    if not np.isfinite(values).all():
        raise ModelError(f"{name} is NaN for some characters; choose one defined for all {len(CHAR_IDS)}")
    return values


def power_analysis(ratings: pd.DataFrame, *, n_raters: list[int] | tuple[int, ...] = DEFAULT_RATERS,
                   effect: float = DEFAULT_CASE_DIFFERENCE, kind: str = "case",
                   covariate: pd.Series | np.ndarray | None = None, feature: str | None = None,
                   score: str = "score", rater: str = "rater_key", character: str = "char_id",
                   n_sims: int = N_SIMS, alpha: float = ALPHA, seed: int = POWER_SEED,
                   progress: bool = False) -> PowerResult:
    """Simulation-based power of the next cohort, from the crossed model fitted to ``ratings``.

    Parameters
    ----------
    ratings : DataFrame
        One row per rating (``score``, ``rater``, ``character`` and ``case`` columns).
    n_raters : list of int
        Rater counts of the planned cohort.
    effect : float
        The effect to detect, in score points: the uppercase - lowercase difference
        (``kind="case"``) or the change per SD of ``covariate`` (``kind="feature"``).
    kind : {"case", "feature"}
        Which effect.
    covariate : Series or array, optional
        Per-character values of the feature (a Series indexed by character id, or 52
        values in registry order); default a seeded standard-normal draw.
    feature : str, optional
        The covariate's name (for labels).
    score, rater, character : str
        The ratings' columns.
    n_sims, alpha, seed : int, float, int
        Simulated cohorts per count, significance level, seed.
    progress : bool
        Show a progress bar.

    Returns
    -------
    PowerResult
        ``.table`` (one row per rater count), ``.components``, ``.label``.

    Notes
    -----
    See the module docstring (Kumle, Vo & Draschkow 2021's simulation approach).

    References
    ----------
    Kumle, Vo & Draschkow (2021), Behav Res Methods 53.

    Examples
    --------
    >>> import hlstudy as hl
    >>> result = hl.power_analysis(hl.load_ratings(), n_raters=[10], effect=10.0, n_sims=20)
    >>> result.table[["n_raters", "power"]].values.tolist()
    [[10.0, 1.0]]
    """
    from hlstudy.analyses.rating_model import fit_rating_model

    if kind not in ("case", "feature"):
        raise ModelError(f"kind must be 'case' or 'feature', not {kind!r}")
    values = _covariate_values(covariate, feature) if kind == "feature" else None
    model = fit_rating_model(ratings, ["case"], score=score, rater=rater, character=character)
    components = Components.from_model(model)
    table = simulate_power(components, list(n_raters), effect, kind, values, n_sims, alpha, seed, progress)
    return PowerResult(table, components, effect, kind, feature, alpha, seed, provenance_of(ratings))
