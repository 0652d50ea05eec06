"""Joint tests of every model term on the reference grid: emmeans' ``joint_tests(fit)`` for any
fit (``hl.lmer``, ``hl.clmm``, ``hl.ordbeta``).

For each term, the cell means of the reference grid (every factor at its levels, every numeric
variable at its mean -1 and +1, emmeans' ``cov.reduce = meanint``) are averaged over the variables not in
the term, and all the term's interaction contrasts (each variable's consecutive differences,
crossed) are tested at once: a Wald F on as many df as the contrasts have independent rows.
The denominator df: Satterthwaite's or Kenward-Roger's for a linear mixed model, the residual
df for an ordered beta model (emmeans for glmmTMB), infinite (a chi-square over df1) for an
ordinal model.  With numeric covariates these are not the type III tests of :func:`hlstudy.anova`
(which test a factor where the covariate is 0): they test it at the covariates' means, as
emmeans does (a covariate's own test is per unit: the two points are 2 apart).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import special

from hlstudy.models.frame import fixed_design
from hlstudy.models.inference.anova import f_test
from hlstudy.models.inference.ddf import ddf_method
from hlstudy.models.inference.emmeans import grid_variables, means_scale
from hlstudy.models.inference.kenward_roger import kr_test
from hlstudy.models.lmer import LinearMixedFit
from hlstudy.results import Result, json_ready

#: A contrast direction whose singular value is below this share of the largest is not tested.
RANK_TOL = 1e-8


@dataclass(frozen=True, repr=False)
class JointTests(Result):
    """:func:`joint_tests`' result: ``table`` (one row per term: df1, df2, F, p)."""

    formula: str
    table: pd.DataFrame
    simulated: bool = False

    def to_dict(self) -> dict:
        """The table as a JSON-ready dict."""
        return json_ready({"formula": self.formula, "terms": self.table.to_dict(orient="index"),
                           "simulated": self.simulated})

    def display(self) -> str:
        """As emmeans prints ``joint_tests``: the term left-aligned, df2 ``Inf`` or to 2 decimals,
        F to 3, p to 4 (``<.0001`` below).

        >>> import pandas as pd, hlstudy as hl
        >>> wine = pd.read_csv("tests/R/ordinal_data/wine.csv")
        >>> print(joint_tests(hl.clmm("rating ~ temp * contact + (1 | judge)", wine)))
         model term   df1 df2 F.ratio p.value
         temp           1 Inf  26.453  <.0001
         contact        1 Inf  12.797  0.0003
         temp:contact   1 Inf   0.059  0.8082
        """
        columns = [["model term", *map(str, self.table.index)],
                   ["df1", *(str(int(v)) for v in self.table["df1"])],
                   ["df2", *("Inf" if np.isinf(v) else f"{v:.0f}" if float(v).is_integer() else f"{v:.2f}"
                             for v in self.table["df2"])],
                   ["F.ratio", *(f"{v:.3f}" for v in self.table["F"])],
                   ["p.value", *("<.0001" if p < 1e-4 else f"{p:.4f}" for p in self.table["p"])]]
        widths = [max(len(c) for c in column) for column in columns]
        lines = ["SIMULATED DATA"] if self.simulated else []
        for r in range(len(self.table) + 1):
            cells = [columns[0][r].ljust(widths[0])] + [columns[k][r].rjust(widths[k]) for k in range(1, 5)]
            lines.append((" " + " ".join(cells)).rstrip())
        return "\n".join(lines)

    def summary(self) -> str:
        """The table as text (:meth:`display`)."""
        return self.display()

    def html_tables(self) -> list[tuple[str, pd.DataFrame]]:
        return [("", self.table)]


def joint_tests(fit: object, *, ddf: str = "satterthwaite") -> JointTests:
    """emmeans' ``joint_tests`` of every term of ``fit``'s fixed part (module docstring).

    >>> import pandas as pd, hlstudy as hl
    >>> wine = pd.read_csv("tests/R/ordinal_data/wine.csv")
    >>> t = joint_tests(hl.clmm("rating ~ temp * contact + (1 | judge)", wine)).table
    >>> t.index.tolist(), t["df2"].tolist()
    (['temp', 'contact', 'temp:contact'], [inf, inf, inf])
    """
    ddf = ddf_method(ddf)
    scale = means_scale(fit, None, None, ddf)
    model = fit.model
    factors, numeric = grid_variables(fit)
    values = dict(factors)
    for v in numeric:   # emmeans' cov.reduce = meanint: mean(x) + c(-1, 1)
        centre = float(model.frame[v].astype(float).mean())
        values[v] = [centre - 1.0, centre + 1.0]
    grid = pd.DataFrame(list(itertools.product(*values.values())), columns=list(values))
    x = fixed_design(model, grid)
    rows = np.vstack([scale.cell(x[[r]])[1] for r in range(len(grid))])   # each grid row's gradient
    originals = {v: (model.transforms[v].variables if v in model.transforms else (v,))
                 for term in model.formula.fixed for v in term}
    out = {}
    for term in model.formula.fixed:
        variables = list(dict.fromkeys(u for v in term for u in originals[v] if u in values))
        combos = list(itertools.product(*(range(len(values[v])) for v in variables)))
        positions = {v: grid[v].map({value: k for k, value in enumerate(values[v])}).to_numpy() for v in variables}
        averaged = np.vstack([rows[np.all([positions[v] == k for v, k in zip(variables, combo, strict=True)],
                                          axis=0)].mean(axis=0) for combo in combos])
        contrast = np.ones((1, 1))
        for v in variables:
            contrast = np.kron(contrast, np.diff(np.eye(len(values[v])), axis=0))
        hypotheses = contrast @ averaged
        _, singular, vt = np.linalg.svd(hypotheses, full_matrices=False)
        basis = vt[singular > RANK_TOL * max(singular.max(initial=0.0), 1e-300)]
        label = ":".join(term)
        if isinstance(fit, LinearMixedFit):
            test = f_test(fit, basis) if ddf == "satterthwaite" else kr_test(fit.kenward_roger(), basis, fit.beta)
            out[label] = {"df1": int(test["num_df"]), "df2": float(test["den_df"]), "F": float(test["F"]),
                          "p": float(special.fdtrc(test["num_df"], test["den_df"], test["F"]))}
            continue
        estimate = basis @ scale.params
        q = len(basis)
        f_value = float(estimate @ np.linalg.solve(basis @ scale.cov @ basis.T, estimate) / q)
        df2 = float(scale.df(basis[:1])[0])
        p = float(special.chdtrc(q, q * f_value)) if np.isinf(df2) else float(special.fdtrc(q, df2, f_value))
        out[label] = {"df1": q, "df2": df2, "F": f_value, "p": p}
    table = pd.DataFrame.from_dict(out, orient="index", columns=["df1", "df2", "F", "p"])
    table.index.name = "term"
    return JointTests(fit.formula, table, fit.provenance.simulated)
