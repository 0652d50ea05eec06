"""Simulated quantile residuals of a generalised linear mixed model (Dunn & Smyth 1996; the method of
DHARMa's ``simulateResiduals``): for each observation, where its answer falls among answers
simulated from the fitted model.

    r_i = F_i(y_i-) + U_i (F_i(y_i) - F_i(y_i-)),   U_i ~ Uniform(0, 1)

with F_i the empirical distribution of the ``n_sim`` simulated answers of row i (new random
effects each time: DHARMa's unconditional default for lme4), randomised between its two steps
for a discrete answer.  Under the model the residuals are uniform on (0, 1), whatever the family;
a Q-Q plot against the uniform, a Kolmogorov-Smirnov test, residuals against the (rank of the)
population-level prediction and DHARMa's dispersion test (the SD of y - mu observed against its
simulated distribution; mu the population-level prediction) read them.  Seeded: the same fit and
seed give the same residuals.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from hlstudy.models.design import ModelError
from hlstudy.results import Result, json_ready

#: DHARMa's default number of simulations.
N_SIM = 250


@dataclass(frozen=True, repr=False)
class SimulatedResiduals(Result):
    """:func:`simulated_residuals`' result: ``residuals`` (uniform under the model), ``predicted``
    (the population-level prediction, response scale), the uniformity (KS) and dispersion tests."""

    residuals: np.ndarray
    predicted: np.ndarray
    ks_statistic: float
    ks_p: float
    dispersion: float          # observed SD of y - mu over its simulated mean (1: as the model expects)
    dispersion_p: float
    simulated_dispersion: np.ndarray   # each simulation's SD of y - mu over their mean (the test's distribution)
    n_sim: int
    seed: int
    simulated: bool = False

    def display(self) -> str:
        """As DHARMa prints ``testUniformity`` and ``testDispersion``."""
        lines = ["SIMULATED DATA"] if self.simulated else []
        lines += [f"Simulated quantile residuals ({self.n_sim} simulations, seed {self.seed}; DHARMa's method)", "",
                  "\tAsymptotic one-sample Kolmogorov-Smirnov test", "",
                  f"D = {self.ks_statistic:.5g}, p-value = {self.ks_p:.4g}",
                  "alternative hypothesis: two-sided", "",
                  "\tDHARMa nonparametric dispersion test via sd of residuals fitted vs. simulated", "",
                  f"dispersion = {self.dispersion:.5g}, p-value = {self.dispersion_p:.4g}",
                  "alternative hypothesis: two.sided"]
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return json_ready({"ks_statistic": self.ks_statistic, "ks_p": self.ks_p, "dispersion": self.dispersion,
                           "dispersion_p": self.dispersion_p, "n_sim": self.n_sim, "seed": self.seed,
                           "simulated": self.simulated})


def quantile_residuals(observed: np.ndarray, simulations: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Each row's randomised position among its simulations (rows x n_sim).

    >>> rng = np.random.default_rng(0)
    >>> quantile_residuals(np.array([2.0, 0.0]), np.array([[0.0, 1, 1, 3], [1.0, 1, 2, 2]]), rng).tolist()
    [0.75, 0.0]
    """
    below = np.mean(simulations < observed[:, None], axis=1)
    at_or_below = np.mean(simulations <= observed[:, None], axis=1)
    return below + rng.random(len(observed)) * (at_or_below - below)


def simulated_residuals(fit, *, n_sim: int = N_SIM, seed: int = 0) -> SimulatedResiduals:
    """Simulated quantile residuals of a :func:`hlstudy.glmer` fit and DHARMa's two tests.

    Examples
    --------
    >>> import pandas as pd, hlstudy as hl
    >>> cbpp = pd.read_csv("tests/R/lme4_data/cbpp.csv", dtype={"period": str, "herd": str})
    >>> r = simulated_residuals(hl.glmer("cbind(incidence, size - incidence) ~ period + (1 | herd)", cbpp))
    >>> bool(0 <= r.residuals.min() and r.residuals.max() <= 1), r.ks_p > 0.05
    (True, True)
    """
    from hlstudy.models.glmer import GeneralizedLinearMixedFit

    if not isinstance(fit, GeneralizedLinearMixedFit):
        raise ModelError(f"simulated quantile residuals are computed here for hl.glmer fits, not a "
                         f"{type(fit).__name__} (a linear mixed model's residuals are on the response's scale)")
    if int(n_sim) < 10:
        raise ModelError(f"n_sim={n_sim}: the residuals need at least 10 simulations (DHARMa uses 250)")
    rng = np.random.default_rng(seed)
    simulations = np.column_stack([fit.simulate(rng) for _ in range(int(n_sim))])
    observed = fit.family.y
    residuals = quantile_residuals(observed, simulations, rng)
    predicted = fit.predict(type="response", re_form="NA")
    ks = stats.kstest(residuals, "uniform")
    spread = np.std(observed - predicted, ddof=1)
    simulated_spread = np.std(simulations - predicted[:, None], axis=0, ddof=1)
    p = 2 * min(np.mean(simulated_spread >= spread), np.mean(simulated_spread <= spread))
    return SimulatedResiduals(residuals, predicted, float(ks.statistic), float(ks.pvalue),
                              float(spread / simulated_spread.mean()), float(min(p, 1.0)),
                              simulated_spread / simulated_spread.mean(), int(n_sim), int(seed),
                              fit.provenance.simulated)
