"""Any linear mixed model in lme4's formula language: :func:`lmer` and its result,
:class:`LinearMixedFit`.

``hl.lmer("Reaction ~ Days + (Days | Subject)", sleepstudy)`` fits what
``lmerTest::lmer(Reaction ~ Days + (Days | Subject), sleepstudy)`` fits, with lme4's numbers.
The stages, as lme4's:

* the model frame (:mod:`hlstudy.models.frame`, lme4's ``lFormula``): rows, response, the fixed
  design in R's coding, the random terms in lme4's order and its theta;
* the profiled REML criterion (or deviance) by penalised least squares and its exact gradient
  (:mod:`hlstudy.models.pls`), minimised within lme4's bounds (0 for a factor's diagonal) from
  lme4's start (diagonal 1) by :func:`hlstudy.models.optimise.minimise`: L-BFGS-B, then Newton
  steps until the optimum stops moving, so that the fit is the same from any start and on any
  machine (a variance on its boundary exactly 0);
* lmerTest's Satterthwaite df for REML and ML fits alike: the Hessian of the deviance in
  (theta, sigma), here by Richardson-extrapolated differences of its exact gradient, the
  Jacobian of Cov(beta), and the Moore-Penrose inverse of the Hessian (eigenvalues above 1e-8);
* lme4's ``isSingular`` (a theta with lower bound 0 below 1e-4) and ``checkConv`` (a singular
  fit is not checked further; otherwise the scaled gradient within 2e-3).

References: Bates, Maechler, Bolker & Walker (2015), J Stat Softw 67(1); Kuznetsova,
Brockhoff & Christensen (2017), J Stat Softw 82(13).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
import pandas as pd
from scipy import special  # t quantiles and tails without importing scipy.stats

import hlstudy.models.pls as pls
from hlstudy.display import SIGNIF_CODES, agree, counted, named_vector, r_format, stars
from hlstudy.models.blocks import canonical_theta, first_block, redundant_theta
from hlstudy.models.design import ModelError
from hlstudy.models.fitted import MixedFit, p_text
from hlstudy.models.frame import (
    ModelFrame,
    TermLayout,
    linear_predictor,
    model_frame,
    term_covariance,
    varcorr_frame,
)
from hlstudy.models.inference.anova import AnovaTable, anova
from hlstudy.models.inference.ddf import ddf_method
from hlstudy.models.inference.kenward_roger import KenwardRoger, kenward_roger, kr_test
from hlstudy.models.inference.satterthwaite import (
    richardson_jacobian,
    satterthwaite_df,
    varpar_covariance,
)
from hlstudy.models.optimise import OptSummary, minimise
from hlstudy.parallel import blas_threads
from hlstudy.provenance import Provenance, provenance_of
from hlstudy.results import json_ready

#: lme4's ``isSingular`` tolerance: a theta with lower bound 0 below it is on the boundary.
SINGULAR_TOL = 1e-4
#: lme4's ``check.conv.grad`` tolerance on the (scaled) gradient of the criterion at the optimum.
GRADIENT_TOL = 2e-3
#: The deviance's Hessian from its exact gradient: Richardson from a 1e-3 relative step, two levels
#: (the df agree with numDeriv's four levels from 0.1 to ~2e-11, at half the evaluations).
GRADIENT_STEP, GRADIENT_LEVELS = 1e-3, 2
#: From this many columns of the dense part on, its factorisation uses every BLAS thread (the
#: optimum does not depend on the threads); below, one, which small products are faster with.
THREADED_COLUMNS = 300


def _fit_theta(system: pls.System, model: ModelFrame, reml: bool, start: np.ndarray) -> OptSummary:
    n_theta = model.n_theta

    def objective(theta: np.ndarray) -> tuple[float, np.ndarray]:
        try:
            point = pls.solve(system, theta)
        except np.linalg.LinAlgError:
            return np.inf, np.zeros(n_theta)   # far out in theta the system loses precision: never optimal
        return pls.criterion(point, system, reml), pls.criterion_gradient(point, system, reml, n_theta)

    blocks = [g.block for g in model.factors]
    return minimise(objective, start, model.lower, canonical=lambda t: canonical_theta(blocks, t),
                    dependent=lambda held: redundant_theta(blocks, held), hessian=False)


def start_theta(model: ModelFrame, start: np.ndarray | list[float] | dict | None) -> np.ndarray:
    """lme4's start (each factor's diagonal 1, the rest 0), or the user's (lme4's
    ``start = list(theta = ...)``: a vector of theta, or a dict with it under ``"theta"``)."""
    if start is None:
        return np.where(model.lower == 0, 1.0, 0.0)
    values = start.get("theta") if isinstance(start, dict) else start
    values = np.asarray(values, dtype=float).ravel()
    if values.shape != (model.n_theta,) or not np.all(np.isfinite(values)):
        raise ModelError(f"start: {model.n_theta} finite theta values are needed for {model.formula.text!r} "
                         f"(got {values.size}); lme4's order: each term's factor column by column")
    return np.where(model.lower == 0, np.abs(values), values)


def lmer(formula: str, data: pd.DataFrame, *, reml: bool = True, inference: bool = True,
         start: np.ndarray | list[float] | dict | None = None, contrasts: dict[str, str] | None = None
         ) -> LinearMixedFit:
    """Fit a linear mixed model written in lme4's formula language (R: ``lmerTest::lmer``).

    Parameters
    ----------
    formula : str
        ``response ~ fixed terms + (expr | group) + ...``: fixed terms with ``+ * : / ^``,
        ``0 +`` / ``- 1`` for no intercept; random terms ``(1 | g)``, ``(x | g)`` and ``(1 + x | g)``
        (correlated), ``(0 + x | g)``, ``(x || g)`` (uncorrelated), ``(1 | a/b)`` (nested),
        ``(1 | a:b)``; one grouping factor or several, crossed or nested
        (:mod:`hlstudy.models.formula`); R's functions of a column: ``factor(x)``, ``C(x, contr.sum)``,
        ``log(x)``, ``scale(x)``, ``I(x^2)``, ``poly(x, 2)``, ``offset(x)``, ...
        (:mod:`hlstudy.models.transforms`).
    data : DataFrame
        One row per observation; numeric columns enter as numbers, any other as a factor
        (levels sorted, or a Categorical's category order: its first category is the reference).
    reml : bool
        REML (default) or maximum likelihood.
    inference : bool
        False leaves out Satterthwaite's df (NaN; the derivatives of the deviance are most of a
        small fit's time): for the refits of a simulation or a bootstrap.
    start : array or dict, optional
        Starting theta (lme4's ``start``); the optimum does not depend on it.
    contrasts : dict, optional
        A factor's coding by its name, as R's ``contrasts = list(cond = "contr.sum")``:
        ``"treatment"``, ``"sum"`` (type III tests as afex runs them), ``"poly"``
        (:func:`hlstudy.models.design.contrast_kind`).

    Returns
    -------
    LinearMixedFit
        ``.fixed`` (Satterthwaite t tests), ``.varcorr``, ``.ranef``, ``.fitted``, ``.predict``,
        ``.loglik``, ``.aic``, ``.bic``, ``.singular``, ``.summary()``, ``.to_dict()``.

    Raises
    ------
    ModelError
        A formula error (with its position), a missing column, a non-numeric response, a
        grouping factor with one level, more random effects than observations.

    Examples
    --------
    >>> import hlstudy as hl
    >>> m = hl.lmer("score ~ case + (1 | rater_key) + (1 | char_id)", hl.load_ratings())
    >>> m.fixed.loc["caseUppercase", ["estimate", "df"]].round(3).tolist()
    [1.035, 50.0]
    """
    mf = model_frame(formula, data, contrasts=contrasts)
    return _fit(mf, reml, inference, start_theta(mf, start), provenance_of(data))


def _fit(mf: ModelFrame, reml: bool, inference: bool, start: np.ndarray, provenance: Provenance
         ) -> LinearMixedFit:
    x = mf.x.to_numpy(dtype=float)
    system = pls.System.build(mf.y, x, [g.block for g in mf.factors])
    with blas_threads(1 if system.k < THREADED_COLUMNS else None):
        opt = _fit_theta(system, mf, reml, start)
        theta = opt.x
        point = pls.solve(system, theta)
        n, p = system.n, system.p
        sigma = float(np.sqrt(point.pwrss / (n - p if reml else n)))
        cov_beta = sigma**2 * point.rx_inv()
        if inference:
            # one Hessian of the criterion at the optimum (every theta, on its bound too, as
            # lmerTest's): lme4's scaled-gradient check and, through the profile, Satterthwaite's
            criterion_hessian = _criterion_hessian(system, reml, theta, mf.n_theta)
            opt = replace(opt, hessian=criterion_hessian[np.ix_(opt.free, opt.free)])
            hessian = pls.deviance_hessian(point, system, reml, sigma, criterion_hessian, mf.n_theta)
            cov_varpar, flat = varpar_covariance(hessian)
            jacobian = pls.cov_beta_jacobian(point, system, sigma, mf.n_theta)
            df = satterthwaite_df(np.eye(p), cov_beta, jacobian, cov_varpar)
        else:
            hessian = cov_varpar = jacobian = None
            flat, df = 0, np.full(p, np.nan)
        effects = pls.effects(point, system)
    return LinearMixedFit(
        model=mf, reml=reml, theta=theta, sigma=sigma, beta=point.beta.copy(), cov_beta=cov_beta, df=df,
        criterion=float(opt.fmin), effects=effects, optinfo=opt, hessian=hessian, flat_directions=flat,
        provenance=provenance, jacobian=jacobian, cov_varpar=cov_varpar)


def _criterion_hessian(system: pls.System, reml: bool, theta: np.ndarray, n_theta: int) -> np.ndarray:
    """The profiled criterion's Hessian in theta: Richardson-extrapolated differences of its exact
    gradient (two levels from a 1e-3 relative step: rounding ~1e-12 relative, truncation below it)."""

    def gradient(t: np.ndarray) -> np.ndarray:
        return pls.criterion_gradient(pls.solve(system, t), system, reml, n_theta)

    hessian = richardson_jacobian(gradient, theta, GRADIENT_STEP, GRADIENT_LEVELS)
    return (hessian + hessian.T) / 2


@dataclass(frozen=True, repr=False)
class LinearMixedFit(MixedFit):
    """A linear mixed model fitted by :func:`lmer`.

    Attributes
    ----------
    fixed : DataFrame
        One row per coefficient (R's names): ``estimate``, ``se``, ``df`` (Satterthwaite),
        ``t``, ``p``, ``ci_low``, ``ci_high`` (95 %, t with those df).
    varcorr : DataFrame
        R's ``as.data.frame(VarCorr(m))``: ``grp``, ``var1``, ``var2``, ``vcov``, ``sdcor``.
    ranef : DataFrame
        R's ``as.data.frame(ranef(m, condVar = TRUE))``: ``grpvar``, ``term``, ``grp``,
        ``condval``, ``condsd``.
    criterion : float
        The REML criterion (ML: the deviance) at the optimum.
    optinfo : OptSummary
        What the optimiser did (lme4's ``@optinfo``): evaluations, Newton steps, the gradient.
    """

    model: ModelFrame = field(repr=False)
    reml: bool
    theta: np.ndarray
    sigma: float
    beta: np.ndarray
    cov_beta: np.ndarray
    df: np.ndarray
    criterion: float
    effects: pls.Effects = field(repr=False)
    optinfo: OptSummary = field(repr=False)
    hessian: np.ndarray = field(repr=False)
    flat_directions: int = 0
    provenance: Provenance = Provenance()
    jacobian: np.ndarray = field(default=None, repr=False)     # d vec Cov(beta) / d (theta, sigma)
    cov_varpar: np.ndarray = field(default=None, repr=False)   # lmerTest's 2 H^+

    # --- counts and criteria -------------------------------------------------------------
    @property
    def n_parameters(self) -> int:
        """Fixed effects, theta and sigma (the df of ``logLik``)."""
        return int(len(self.beta) + len(self.theta) + 1)

    @property
    def loglik(self) -> float:
        """The log-likelihood (REML fits: the REML log-likelihood, as lme4's ``logLik``)."""
        return -self.criterion / 2

    @property
    def deviance(self) -> float:
        """-2 logLik (REML fits: the REML criterion)."""
        return self.criterion

    @property
    def gradient(self) -> np.ndarray:
        """The criterion's gradient in theta at the optimum (exact)."""
        return self.optinfo.gradient

    @property
    def evaluations(self) -> int:
        """How often the criterion and its gradient were computed."""
        return self.optinfo.evaluations

    @property
    def singular(self) -> bool:
        """lme4's ``isSingular``: a theta with lower bound 0 below 1e-4 (a variance at zero or a
        correlation at +-1)."""
        lower = self.model.lower
        return bool(np.any(self.theta[lower == 0] < SINGULAR_TOL))

    def zero_variances(self) -> list[str]:
        """The random terms' variances at zero (``"rater (Intercept)"``), for saying what a singular fit is."""
        out = []
        for term in self.model.layout:
            sd = np.sqrt(np.diag(self.term_covariance(term)))
            out += [f"{term.name} {column}" for column, s in zip(term.columns, sd, strict=True)
                    if s < SINGULAR_TOL * self.sigma]
        return out

    @property
    def converged(self) -> bool:
        """lme4's ``checkConv``: a singular fit is not checked further; otherwise the scaled
        gradient (the smaller of it and the plain one, component by component) within 2e-3."""
        if self.singular:
            return True
        scaled = self.optinfo.scaled_gradient()
        return bool(np.all(np.isfinite(scaled)) and np.all(scaled < GRADIENT_TOL))

    # --- tables ----------------------------------------------------------------------------
    @property
    def fixed(self) -> pd.DataFrame:
        """Fixed effects with Satterthwaite t tests (lmerTest's ``summary``) and 95 % CIs."""
        return self.fixed_effects()

    def fixed_effects(self, ddf: str = "satterthwaite") -> pd.DataFrame:
        """Fixed effects with t tests and 95 % CIs: ``ddf="satterthwaite"`` (lmerTest's default) or
        ``"kenward-roger"`` (pbkrtest's adjusted covariance, so the SEs change too, and its df;
        REML fits of at most 5,000 observations, :mod:`hlstudy.models.inference.kenward_roger`)."""
        ddf = ddf_method(ddf)
        se = np.sqrt(np.diag(self.covariance(ddf)))
        df = self.df if ddf == "satterthwaite" else self.contrast_df(np.eye(len(self.beta)), ddf)
        t = self.beta / se
        half = special.stdtrit(df, 0.975) * se
        return pd.DataFrame({"estimate": self.beta, "se": se, "df": df, "t": t,
                             "p": 2 * special.stdtr(df, -np.abs(t)),
                             "ci_low": self.beta - half, "ci_high": self.beta + half},
                            index=pd.Index(self.model.x.columns, name="term"))

    def anova(self, type: int = 3, ddf: str = "satterthwaite") -> AnovaTable:  # noqa: A002 - R's name
        """F tests of the fixed terms (lmerTest's ``anova(m, type = 3)``): :func:`hlstudy.anova`."""
        return anova(self, type=type, ddf=ddf)

    def covariance(self, ddf: str = "satterthwaite") -> np.ndarray:
        """Cov(beta): the fit's (``"satterthwaite"``) or pbkrtest's adjusted one (``"kenward-roger"``)."""
        ddf = ddf_method(ddf)
        if ddf == "satterthwaite":
            return self.cov_beta
        if ddf == "kenward-roger":
            return self.kenward_roger().phi_a
        raise ModelError(f"unknown ddf {ddf!r}: choose 'satterthwaite' or 'kenward-roger'")

    def contrast_df(self, contrasts: np.ndarray, ddf: str = "satterthwaite") -> np.ndarray:
        """The df of each linear function l'beta (a row of ``contrasts``) by ``ddf``'s method."""
        ddf = ddf_method(ddf)
        if ddf == "satterthwaite":
            return satterthwaite_df(contrasts, self.cov_beta, self.jacobian, self.cov_varpar)
        if ddf != "kenward-roger":
            raise ModelError(f"unknown ddf {ddf!r}: choose 'satterthwaite' or 'kenward-roger'")
        kr = self.kenward_roger()
        return np.array([kr_test(kr, row, self.beta)["den_df"] for row in contrasts])

    def kenward_roger(self) -> KenwardRoger:
        """pbkrtest's adjusted covariance of the fixed effects and the parts of its df
        (:mod:`hlstudy.models.inference.kenward_roger`; REML fits of at most 5,000 observations), computed
        once per fit."""
        return self._kenward_roger

    @cached_property
    def _kenward_roger(self) -> KenwardRoger:
        if not self.reml:
            raise ModelError("Kenward-Roger's method is defined for REML fits: fit with reml=True (or use "
                             "Satterthwaite's df, which lmerTest gives for ML fits too)")
        matrices, gamma = [], []
        for term in self.model.layout:
            factor = next(g for g in self.model.factors if g.name == term.term.group_name)
            start = dict((id(t), s) for t, s in factor.terms)[id(term.term)]
            z = factor.block.z[:, start:start + len(term.columns)]
            same = factor.block.codes[:, None] == factor.block.codes[None, :]
            cov = self.term_covariance(term)
            for i, j in term.positions:   # dV / d(covariance i, j) of the term, then the residual's
                outer = np.outer(z[:, i], z[:, j])
                matrices.append(same * (outer if i == j else outer + outer.T))
                gamma.append(cov[i, j])
        matrices.append(np.eye(self.nobs))
        gamma.append(self.sigma**2)
        return kenward_roger(self.model.x.to_numpy(dtype=float), self.cov_beta, matrices, np.array(gamma))

    def term_covariance(self, term: TermLayout) -> np.ndarray:
        """sigma^2 Lambda Lambda' of one random term (its columns' covariance matrix)."""
        return self.sigma**2 * term_covariance(term, self.theta)

    @property
    def varcorr(self) -> pd.DataFrame:
        """R's ``as.data.frame(VarCorr(m))``: per term its variances, then its covariances
        (``sdcor``: SDs and correlations), then the residual."""
        return varcorr_frame(self.model.layout, self.term_covariance, residual_sd=self.sigma)

    def _dense_offsets(self) -> list[int | None]:
        """Where each grouping factor's spherical effects start in ``effects.u_dense`` (None for the
        block the engine eliminated level by level, whose effects are ``effects.u_first``)."""
        first = first_block([g.block for g in self.model.factors])
        out, at = [], 0
        for i, g in enumerate(self.model.factors):
            out.append(None if i == first else at)
            at += 0 if i == first else g.block.levels * g.block.q
        return out

    def _modes(self) -> list[np.ndarray]:
        """Conditional modes b (levels x q) of each grouping factor, in ``model.factors`` order."""
        out = []
        for g, at in zip(self.model.factors, self._dense_offsets(), strict=True):
            n_levels, q = g.block.levels, g.block.q
            u = (self.effects.u_first if at is None
                 else self.effects.u_dense[at:at + n_levels * q].reshape(n_levels, q))
            out.append(u @ g.block.factor(self.theta).T)
        return out

    def _mode_variances(self) -> list[np.ndarray]:
        """Conditional covariances (levels x q x q) of each grouping factor's modes."""
        out = []
        for g, at in zip(self.model.factors, self._dense_offsets(), strict=True):
            n_levels, q = g.block.levels, g.block.q
            if at is None:
                var_u = self.effects.var_first
            else:
                full = self.effects.var_dense
                var_u = np.stack([full[at + level * q:at + (level + 1) * q, at + level * q:at + (level + 1) * q]
                                  for level in range(n_levels)])
            lam = g.block.factor(self.theta)
            out.append(self.sigma**2 * np.einsum("ab,lbc,dc->lad", lam, var_u, lam))
        return out

    @property
    def ranef(self) -> pd.DataFrame:
        """Conditional modes and their conditional SDs (given the fixed effects, as lme4's
        ``condVar``), one row per grouping factor, term column and level."""
        frames = []
        for g, modes, variances in zip(self.model.factors, self._modes(), self._mode_variances(), strict=True):
            for j, column in enumerate(g.columns):
                frames.append(pd.DataFrame({"grpvar": g.name, "term": column, "grp": list(g.levels),
                                            "condval": modes[:, j], "condsd": np.sqrt(variances[:, j, j])}))
        return pd.concat(frames, ignore_index=True)

    @property
    def fitted(self) -> np.ndarray:
        """X beta + Z b (+ the offset) for each observation used."""
        out = self.model.x.to_numpy(dtype=float) @ self.beta
        for g, modes in zip(self.model.factors, self._modes(), strict=True):
            out = out + (g.block.z * modes[g.block.codes]).sum(axis=1)
        return out if self.model.offset is None else out + self.model.offset

    @property
    def residuals(self) -> np.ndarray:
        """y minus the fitted values."""
        offset = 0.0 if self.model.offset is None else self.model.offset
        return self.model.y + offset - self.fitted

    def predict(self, newdata: pd.DataFrame | None = None, re_form: str | None = None) -> np.ndarray:
        """Predictions for ``newdata`` (default: the data fitted).

        ``re_form``: None for every random term (lme4's default), ``"NA"`` or ``"~0"`` for the
        population level, or a formula of some of the model's random terms
        (``"~(1 | rater)"``).  A level not seen in the fit gets no random effect (lme4's
        ``allow.new.levels = TRUE``); a fixed factor's unseen level is an error.
        """
        return linear_predictor(self.model, self.beta, self._modes(), newdata, re_form)

    def refit(self, newresp: np.ndarray | None = None, *, reml: bool | None = None, inference: bool = False
              ) -> LinearMixedFit:
        """The same model fitted again (lme4's ``refit``/``refitML``): to a new response for the same
        rows (``newresp``), and/or by ML (``reml=False``), started from this fit's theta.

        >>> import hlstudy as hl
        >>> m = hl.lmer("score ~ case + (1 | rater_key) + (1 | char_id)", hl.load_ratings())
        >>> bool(abs(m.refit(m.model.y).criterion - m.criterion) < 1e-8), m.refit(reml=False).reml
        (True, False)
        """
        model = self.model
        if newresp is not None:
            y = np.asarray(newresp, dtype=float).ravel()
            if y.shape != model.y.shape or not np.all(np.isfinite(y)):
                raise ModelError(f"refit needs {len(model.y)} finite responses, one per row fitted")
            model = replace(model, y=y if model.offset is None else y - model.offset,
                            frame=model.frame.assign(**{model.formula.response: y}))
        return _fit(model, self.reml if reml is None else reml, inference, self.theta, self.provenance)

    def update(self, data: pd.DataFrame | None = None, *, reml: bool | None = None, inference: bool = False
               ) -> LinearMixedFit:
        """The same formula fitted to other data (R's ``update(m, data = d, REML = FALSE)``), with the
        contrasts this fit was given."""
        given = {k: v for k, v in self.model.contrasts.items() if k not in self.model.transforms}
        return lmer(self.formula, self.model.frame if data is None else data,
                    reml=self.reml if reml is None else reml, inference=inference, contrasts=given)

    def simulate(self, rng: np.random.Generator) -> np.ndarray:
        """One response drawn from the fitted model (lme4's ``simulate``): X beta, random effects
        from their fitted covariances, residuals from the fitted sigma, for the rows fitted."""
        y = self.model.x.to_numpy(dtype=float) @ self.beta
        for g in self.model.factors:
            b = self.sigma * rng.standard_normal((g.block.levels, g.block.q)) @ g.block.factor(self.theta).T
            y = y + (g.block.z * b[g.block.codes]).sum(axis=1)
        if self.model.offset is not None:
            y = y + self.model.offset
        return y + rng.normal(0.0, self.sigma, len(y))

    # --- reporting -------------------------------------------------------------------------
    def notes(self) -> list[str]:
        """What a reader must know about this fit: dropped rows and columns, a singular fit, a
        doubtful optimum."""
        out = list(self.model.formula.notes)
        if self.model.dropped_rows:
            out.append(f"{self.model.dropped_rows} observation(s) deleted due to missingness")
        if self.model.aliased:
            out.append(f"fixed-effect model matrix is rank deficient so dropping {len(self.model.aliased)} "
                       f"{agree(len(self.model.aliased), 'column')} / {agree(len(self.model.aliased), 'coefficient')}: "
                       f"{', '.join(self.model.aliased)}")
        if self.singular:
            out.append("boundary (singular) fit: a variance is zero or a correlation is +-1 (see lme4's "
                       "?isSingular); simplify the random effects")
        if not self.converged:
            scaled = self.optinfo.scaled_gradient()
            size = f"{np.nanmax(scaled):.2g}" if np.any(np.isfinite(scaled)) else "not computable"
            out.append(f"the model failed to converge: the criterion's scaled gradient at the best point found is "
                       f"{size} (lme4's tolerance {GRADIENT_TOL:g}); simplify the random effects, or rescale a "
                       "predictor whose values are large")
        if self.flat_directions and not self.singular:
            out.append(f"the deviance's Hessian has {counted(self.flat_directions, 'eigenvalue')} close to zero "
                       "(lmerTest: the model may not have converged)")
        return out

    def to_dict(self) -> dict:
        """The fit as a JSON-ready dict."""
        fixed = {str(k): {c: float(v) for c, v in row.items()} for k, row in self.fixed.iterrows()}
        varcorr = [{"grp": r.grp, "var1": r.var1, "var2": r.var2, "vcov": float(r.vcov),
                    "sdcor": None if pd.isna(r.sdcor) else float(r.sdcor)} for r in self.varcorr.itertuples()]
        return json_ready({
            "formula": self.formula, "method": "REML" if self.reml else "ML",
            "inference": "Satterthwaite df (lmerTest)", "fixed": fixed, "varcorr": varcorr,
            "criterion": self.criterion, "loglik": self.loglik, "aic": self.aic, "bic": self.bic,
            "nobs": self.nobs, "ngroups": self.ngroups, "dropped_rows": self.model.dropped_rows,
            "aliased": list(self.model.aliased), "theta": self.theta.tolist(), "sigma": self.sigma,
            "singular": self.singular, "converged": self.converged,
            "max_abs_gradient": float(np.max(np.abs(self.gradient))) if len(self.gradient) else 0.0,
            "notes": self.notes(), "simulated": self.provenance.simulated,
        })

    def display(self) -> str:
        """The fit as lme4's ``print(m)`` shows it: method, formula, criterion, random-effect SDs,
        counts and the fixed effects (then what a reader must know).  lme4's default optimiser
        stops at a Subject SD of 24.7407 here and prints 24.741; at its exact optimum (bobyqa with
        ``rhoend = 1e-12``) lme4 gives 24.74045, as below.

        >>> import pandas as pd, hlstudy as hl
        >>> print(hl.lmer("Reaction ~ Days + (Days | Subject)", pd.read_csv("tests/R/lme4_data/sleepstudy.csv")))
        Linear mixed model fit by REML ['lmerModLmerTest']
        Formula: Reaction ~ Days + (Days | Subject)
        REML criterion at convergence: 1743.628
        Random effects:
         Groups   Name        Std.Dev. Corr
         Subject  (Intercept) 24.740
                  Days         5.922   0.07
         Residual             25.592
        Number of obs: 180, groups:  Subject, 18
        Fixed Effects:
        (Intercept)         Days
             251.41        10.47
        """
        lines = [f"Linear mixed model fit by {'REML' if self.reml else 'maximum likelihood '} ['lmerModLmerTest']",
                 f"Formula: {self.formula}"]
        if self.provenance.simulated:
            lines.insert(0, "SIMULATED DATA: these ratings come from hlstudy's simulator, not from raters")
        if self.reml:
            lines.append(f"REML criterion at convergence: {r_format([round(self.criterion, 4)], 7)[0]}")
        else:
            cells = r_format(np.round([self.aic, self.bic, self.loglik, self.criterion], 4), 7)
            lines += named_vector(["AIC", "BIC", "logLik", "deviance", "df.resid"],
                                  [c.strip() for c in cells] + [str(self.nobs - self.n_parameters)])
        lines += ["Random effects:", *self.varcorr_lines(), self.obs_line(), "Fixed Effects:",
                  *self.fixed_vector_lines(pd.Series(self.beta, index=self.model.x.columns))]
        lines += [f"note: {n}" for n in self.notes()]
        return "\n".join(lines)

    def summary(self, ddf: str = "satterthwaite") -> str:
        """The fit as text, laid out like lmerTest's ``summary()`` (``ddf``: see :meth:`fixed_effects`)."""
        method = "REML" if self.reml else "maximum likelihood"
        ddf = ddf_method(ddf)
        tests = "Satterthwaite's" if ddf == "satterthwaite" else "Kenward-Roger's"
        lines = [f"Linear mixed model fit by {method}. t-tests use {tests} method [lmerModLmerTest]",
                 f"Formula: {self.formula}", ""]
        if self.provenance.simulated:
            lines[1:1] = ["SIMULATED DATA: these ratings come from hlstudy's simulator, not from raters"]
        if self.reml:
            lines.append(f"REML criterion at convergence: {self.criterion:.1f}")
        else:
            lines += [f"{'AIC':>9} {'BIC':>9} {'logLik':>9} {'deviance':>9} {'df.resid':>9}",
                      f"{self.aic:>9.1f} {self.bic:>9.1f} {self.loglik:>9.1f} {self.criterion:>9.1f} "
                      f"{self.nobs - self.n_parameters:>9d}"]
        r = self.residuals / self.sigma
        quantiles = np.quantile(r, [0, 0.25, 0.5, 0.75, 1])
        lines += ["", "Scaled residuals:", "     Min       1Q   Median       3Q      Max",
                  " ".join(f"{v:>8.4f}" for v in quantiles), "", "Random effects:"]
        vc = self.varcorr
        width = max([len("Groups"), *(len(str(g)) for g in vc["grp"])])
        name_width = max([len("Name"), *(len(str(v)) for v in vc["var1"].dropna())])
        lines.append(f" {'Groups':<{width}} {'Name':<{name_width}} {'Variance':>10} {'Std.Dev.':>9}  Corr")
        for term in self.model.layout:
            cov = self.term_covariance(term)
            sd = np.sqrt(np.diag(cov))
            for i, column in enumerate(term.columns):
                corr = " ".join(f"{cov[i, j] / (sd[i] * sd[j]):>5.2f}" if sd[i] > 0 and sd[j] > 0 else "  NaN"
                                for j in range(i))
                lines.append(f" {term.name if i == 0 else '':<{width}} {column:<{name_width}} {cov[i, i]:>10.4g} "
                             f"{sd[i]:>9.4g}  {corr}".rstrip())
        lines.append(f" {'Residual':<{width}} {'':<{name_width}} {self.sigma**2:>10.4g} {self.sigma:>9.4g}")
        lines.append(self.obs_line())
        lines += ["", "Fixed effects:"]
        fixed = self.fixed_effects(ddf)
        term_width = max(len(str(t)) for t in fixed.index)
        lines.append(f"{'':<{term_width}} {'Estimate':>10} {'Std. Error':>10} {'df':>9} {'t value':>8} "
                     f"{'Pr(>|t|)':>9}")
        for name, row in fixed.iterrows():
            lines.append(f"{str(name):<{term_width}} {row['estimate']:>10.4g} {row['se']:>10.4g} {row['df']:>9.3f} "
                         f"{row['t']:>8.3f} {p_text(row['p']):>9} {stars(row['p'])}".rstrip())
        lines += ["---", SIGNIF_CODES]
        lines += [f"note: {n}" for n in self.notes()]
        return "\n".join(lines)

