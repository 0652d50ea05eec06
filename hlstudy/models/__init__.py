"""Mixed-effects models of the ratings: the crossed-LMM engine, small-sample inference,
reliability.

:func:`fit_rating_model` fits ``score ~ case [+ cohort] [+ covariates] + (1|rater) +
(1|character)`` by REML with the package's engine (:mod:`hlstudy.models.crossed`), adds
Satterthwaite df and t-test p-values (:mod:`hlstudy.models.inference`), and the same model
on the logit scale as a sensitivity analysis.
"""

from __future__ import annotations

import platform
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.characters import CHAR_IDS, parse_character
from hlstudy.errors import HlstudyError, InputFileError
from hlstudy.models.crossed import CrossedFit, fit_crossed
from hlstudy.models.design import ModelError, design_matrix
from hlstudy.models.inference import parametric_bootstrap_lrt, satterthwaite, z_pvalues


def logit_scores(scores: np.ndarray) -> np.ndarray:
    """logit of score/100 after Smithson & Verkuilen's (2006) squeeze (s (n - 1) + 0.5) / n,
    n = number of ratings, so that 0 and 100 stay finite.

    >>> logit_scores(np.array([0.0, 50.0, 100.0])).round(3).tolist()
    [-1.609, 0.0, 1.609]
    """
    n = len(scores)
    p = (np.asarray(scores, float) / 100.0 * (n - 1) + 0.5) / n
    return np.log(p / (1 - p))


@dataclass(frozen=True)
class ModelResult:
    """A fitted rating model with its inference; ``notes`` say how the model was reduced."""

    terms: tuple[str, ...]
    fit: CrossedFit
    fixed: pd.DataFrame          # estimate, se, df, t, p, p_z, ci95_low, ci95_high
    logit_fit: CrossedFit
    logit_fixed: pd.DataFrame
    bootstrap: dict | None
    simulated: bool
    notes: tuple[str, ...] = ()

    @property
    def formula(self) -> str:
        """The model in lme4 notation."""
        rhs = " + ".join(self.terms) if self.terms else "1"
        return f"score ~ {rhs} + (1 | rater) + (1 | character)"


def _fixed_table(fit: CrossedFit) -> pd.DataFrame:
    from scipy import stats

    df, p = satterthwaite(fit)
    table = fit.fixed_frame()
    table["df"] = df
    table["t"] = table["estimate"] / table["se"]
    table["p"] = p
    table["p_z"] = z_pvalues(fit)
    half = stats.t.ppf(0.975, df) * table["se"]
    table["ci95_low"] = table["estimate"] - half
    table["ci95_high"] = table["estimate"] + half
    return table


REGISTRY_COLUMNS = ("case", "letter", "glyph")


def read_covariates(path: str | Path) -> pd.DataFrame:
    """A per-character covariate CSV (a character column and numeric columns).

    >>> read_covariates("no/such.csv")
    Traceback (most recent call last):
    hlstudy.errors.InputFileError: no/such.csv: cannot read the covariates: no such file
    """
    path = Path(path)
    if not path.is_file():
        raise InputFileError(path, "cannot read the covariates: " + ("no such file" if not path.exists()
                                                                     else "not a file"))
    try:
        frame = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, ValueError) as exc:
        raise InputFileError(path, f"cannot read the covariates: {exc}") from None
    if frame.empty:
        raise InputFileError(path, "the covariate file has no rows")
    return frame


def attach_covariates(ratings: pd.DataFrame, covariates: pd.DataFrame, source: str = "covariates") -> pd.DataFrame:
    """Join per-character covariates (a ``character`` column in any registry spelling).

    The registry's own columns win: a ``case``, ``letter`` or ``glyph`` column (as a
    features table has) is checked against the registry and dropped; one that contradicts
    it is an error naming the row.  A covariate named like a column of the ratings
    (``score``, ``rater``, ...) is an error.

    >>> from hlstudy.characters import registry_frame
    >>> r = pd.DataFrame({"char_id": pd.Categorical(["A_Uppercase"]), "case": ["Uppercase"], "score": [50.0]})
    >>> list(attach_covariates(r, registry_frame().assign(x=1.0)).columns)
    ['char_id', 'case', 'score', 'order', 'x']
    """
    from hlstudy.characters import get_character, normalise_case

    column = next((c for c in covariates.columns if str(c).lower() in ("character", "char_id", "char")), None)
    if column is None:
        raise InputFileError(source, f"no character column; found {list(covariates.columns)}")
    table = covariates.copy()
    try:
        table["char_id"] = [parse_character(v) for v in table[column]]
    except HlstudyError as exc:
        raise InputFileError(source, str(exc), column=column) from None
    if table["char_id"].duplicated().any():
        first = int(np.flatnonzero(table["char_id"].duplicated())[0]) + 1
        raise InputFileError(source, "a character appears twice", row=first, column=column)
    registry = {c: get_character(c) for c in table["char_id"]}
    for name in REGISTRY_COLUMNS:
        own = next((c for c in table.columns if c != column and str(c).lower() == name), None)
        if own is None:
            continue
        for i, (char_id, value) in enumerate(zip(table["char_id"], table[own], strict=True)):
            expected = {"case": registry[char_id].case, "letter": registry[char_id].letter,
                        "glyph": registry[char_id].glyph}[name]
            given = str(value).strip()
            try:
                given = normalise_case(given) if name == "case" else given
            except HlstudyError:
                pass
            if given != expected and not (name == "letter" and given.upper() == expected):
                raise InputFileError(source, f"{name} {str(value)!r} contradicts the registry ({char_id} is "
                                             f"{expected!r})", row=i + 1, column=own)
        table = table.drop(columns=own)
    table = table.drop(columns=[column] if column != "char_id" else [])
    clashes = [c for c in table.columns if c != "char_id" and c in ratings.columns]
    if clashes:
        raise InputFileError(source, f"covariate column(s) {clashes} have the names of the ratings' own columns; "
                                     "rename them", column=clashes[0])
    merged = ratings.assign(char_id=ratings["char_id"].astype(str)).merge(table, on="char_id", how="left")
    merged["char_id"] = pd.Categorical(merged["char_id"], categories=list(CHAR_IDS), ordered=True)
    return merged


def _check_model_data(ratings: pd.DataFrame, rater_col: str, terms: list[str]) -> tuple[list[str], list[str]]:
    """Refuse data no crossed model can be fitted to; drop a ``case`` term with one case."""
    if ratings.empty:
        raise ModelError("no ratings to model")
    scores = ratings["score"].to_numpy(dtype=float)
    if not np.isfinite(scores).all():
        raise ModelError("some scores are missing or not finite; drop them first")
    if np.ptp(scores) == 0:
        raise ModelError(f"every score is {scores[0]:g}: there is no variation to model")
    n_raters, n_chars = ratings[rater_col].nunique(), ratings["char_id"].astype(str).nunique()
    if n_raters < 2:
        raise ModelError(f"{n_raters} rater: a crossed model needs at least 2 raters to separate the rater "
                         "variance from the residual")
    if n_chars < 2:
        raise ModelError(f"{n_chars} character: a crossed model needs at least 2 characters")
    notes = []
    if "case" in terms and ratings["case"].nunique() < 2:
        only = ratings["case"].iloc[0]
        terms = [t for t in terms if t not in ("case", "case:cohort", "cohort:case")]
        notes.append(f"only {only} characters were rated: the case term is left out (reduced model)")
    return terms, notes


def fit_rating_model(ratings: pd.DataFrame, terms: list[str] | None = None, simulated: bool = False,
                     bootstrap: int = 0, seed: int = 1, bootstrap_terms: list[str] | None = None) -> ModelResult:
    """REML crossed model of ``score`` with Satterthwaite inference (and the logit model).

    ``terms`` default: ``["case"]`` plus ``"cohort"`` when there are several cohorts.

    >>> res = fit_rating_model(study.ratings)  # doctest: +SKIP
    >>> res.fixed.loc["caseUppercase", ["estimate", "df", "p"]]  # doctest: +SKIP
    """
    if terms is None:
        terms = ["case"] + (["cohort"] if "cohort" in ratings and ratings["cohort"].nunique() > 1 else [])
    rater_col = "rater_key" if "rater_key" in ratings.columns else "rater"
    terms, notes = _check_model_data(ratings, rater_col, list(terms))
    for term in terms:
        if term in ratings.columns and ratings[term].isna().any():
            missing = sorted(ratings.loc[ratings[term].isna(), "char_id"].astype(str).unique())
            raise ModelError(f"covariate {term!r} is missing for {missing}")
    design = design_matrix(ratings, terms)
    x = design.to_numpy()
    a = pd.factorize(ratings[rater_col])[0]
    b = pd.factorize(ratings["char_id"].astype(str))[0]
    y = ratings["score"].to_numpy(dtype=float)
    fit = fit_crossed(y, x, a, b, list(design.columns))
    logit_fit = fit_crossed(logit_scores(y), x, a, b, list(design.columns))
    boot = None
    if bootstrap:
        tested = bootstrap_terms or [c for c in design.columns if c != "Intercept"]
        boot = {name: parametric_bootstrap_lrt(y, x, a, b, [list(design.columns).index(name)], bootstrap, seed)
                for name in tested}
    return ModelResult(tuple(terms), fit, _fixed_table(fit), logit_fit, _fixed_table(logit_fit), boot, simulated,
                       tuple(notes))


def model_json(result: ModelResult, icc: dict | None) -> dict:
    """The ``hlstudy model --json`` object."""

    def fixed(table: pd.DataFrame) -> dict:
        return {name: {"estimate": float(r.estimate), "se": float(r.se), "df": float(r.df), "p": float(r.p),
                       "p_z": float(r.p_z)} for name, r in table.iterrows()}

    payload = {
        "formula": result.formula,
        "fixed": fixed(result.fixed),
        "variance": result.fit.variances,
        "icc": icc,
        "logit_fixed": fixed(result.logit_fixed),
        "logit_variance": result.logit_fit.variances,
        "reml_criterion": result.fit.criterion,
        "singular": result.fit.singular,
        "n": result.fit.n,
        "n_raters": result.fit.levels[0],
        "n_characters": result.fit.levels[1],
        "simulated": result.simulated,
        "notes": list(result.notes),
    }
    if result.bootstrap:
        payload["bootstrap_lrt"] = result.bootstrap
    return payload


def software_versions() -> str:
    """``Python x, numpy y, scipy z, pingouin w`` for the methods statement."""
    import pingouin
    import scipy

    return f"hlstudy crossed-REML engine; Python {platform.python_version()}, numpy {np.__version__}, " \
           f"scipy {scipy.__version__}, pingouin {pingouin.__version__}"


def model_tables(result: ModelResult, icc: dict | None, cohorts: list[str]) -> list:
    """The fixed-effects tables (score and logit scale) with the methods statement as notes."""
    from hlstudy.tables import Table

    v = result.fit.variances
    methods = (f"Model: {result.formula}; REML; Satterthwaite df (lmerTest method) for t tests, z-test "
               f"p shown for comparison; random intercepts for rater and character (crossed). "
               f"Variance components: rater {v['rater']:.2f}, character {v['character']:.2f}, residual "
               f"{v['residual']:.2f}; n = {result.fit.n} ratings, {result.fit.levels[0]} raters, "
               f"{result.fit.levels[1]} characters{'; SINGULAR FIT' if result.fit.singular else ''}. "
               f"Software: {software_versions()}.")
    notes = [methods, *result.notes]
    if icc:
        notes.append(f"ICC(2,1) = {icc['ICC2_1']['value']:.3f} [{icc['ICC2_1']['ci95'][0]:.3f}, "
                     f"{icc['ICC2_1']['ci95'][1]:.3f}], ICC(2,k) = {icc['ICC2_k']['value']:.3f} "
                     f"[{icc['ICC2_k']['ci95'][0]:.3f}, {icc['ICC2_k']['ci95'][1]:.3f}] ({icc['method_text']}).")
    tables = []
    for name, table, scale in (("model_fixed_effects", result.fixed, "score points (0-100)"),
                               ("model_fixed_effects_logit", result.logit_fixed, "logit of score/100")):
        display = pd.DataFrame({
            "Term": table.index,
            "Estimate": table["estimate"].map("{:.3f}".format),
            "SE": table["se"].map("{:.3f}".format),
            "df": table["df"].map("{:.1f}".format),
            "t": table["t"].map("{:.2f}".format),
            "p (Satterthwaite)": table["p"].map("{:.3g}".format),
            "p (z)": table["p_z"].map("{:.3g}".format),
            "95% CI": [f"[{lo:.2f}, {hi:.2f}]" for lo, hi in zip(table["ci95_low"], table["ci95_high"], strict=True)],
        })
        values = table.copy()
        values.index.name = "term"
        tables.append(Table(name, f"Crossed mixed model of human-likeness, {scale} ({', '.join(cohorts)}).",
                            values, display, result.simulated, tuple(notes)))
    return tables
