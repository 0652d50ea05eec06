"""The study's Likert answers as a cumulative link mixed model: ``answer ~ item + (1 | rater)``
fitted by :func:`hlstudy.clmm` (``ordinal::clmm``'s model, Laplace or adaptive Gauss-Hermite).

:func:`likert_model` is the study's use of :func:`hlstudy.clmm`: one item factor in the
codebook's order (its first item the reference), one random intercept per rater, answers as
ordered numbers.  ``tests/R/likert.R`` checks it against ordinal 2022.11.16.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from hlstudy.models.clmm import CumulativeLinkMixedFit, clmm
from hlstudy.models.design import ModelError
from hlstudy.provenance import Provenance, provenance_of
from hlstudy.results import Result

#: The normal quantile of a two-sided 95 % interval.
Z_95 = 1.959964


@dataclass(frozen=True)
class LikertModel(Result):
    """A cumulative link mixed model of Likert answers, ``answer ~ item + (1 | rater)``.

    Attributes
    ----------
    thresholds : DataFrame
        ``estimate``, ``se``, ``z``, ``p`` per threshold (``1|2``, ``2|3``, ...), logit scale.
    items : DataFrame
        Per item other than the reference (R's names, ``item<name>``): ``estimate`` (log
        odds of a higher answer than the reference item), ``se``, ``z``, ``p``, ``ci_low``,
        ``ci_high``.
    """

    fit: CumulativeLinkMixedFit
    thresholds: pd.DataFrame
    items: pd.DataFrame
    item_column: str
    item_levels: tuple[str, ...]
    notes: tuple[str, ...] = ()
    provenance: Provenance = Provenance()

    @property
    def reference(self) -> str:
        """The reference item (the first of the codebook's order)."""
        return self.item_levels[0]

    @property
    def sd_rater(self) -> float:
        """The SD of the raters' random intercepts (logit scale)."""
        return float(self.fit.fit.theta[0])

    @property
    def loglik(self) -> float:
        """The Laplace (or adaptive Gauss-Hermite) log-likelihood, as clmm's ``logLik``."""
        return self.fit.loglik

    @property
    def n_raters(self) -> int:
        return next(iter(self.fit.ngroups.values()))

    def predicted_shares(self) -> pd.DataFrame:
        """The model's share of each answer per item for a new rater (rows: items in order,
        columns: the answer levels), to set beside the observed shares."""
        items = pd.DataFrame({self.item_column: pd.Categorical(list(self.item_levels), categories=self.item_levels)})
        probs = self.fit.predict(items, type="prob", random="average")
        return pd.DataFrame(probs.to_numpy(), index=pd.Index(list(self.item_levels), name=self.item_column),
                            columns=list(self.fit.levels))

    def to_dict(self) -> dict:
        """The fit as plain numbers (the ``hlstudy likert --json`` document)."""
        def rows(frame: pd.DataFrame) -> dict:
            return {str(k): {"estimate": float(r.estimate), "se": float(r.se), "p": float(r.p)}
                    for k, r in frame.iterrows()}

        return {"model": f"answer ~ {self.item_column} + (1 | rater), logit link",
                "approximation": ("Laplace" if self.fit.fit.nagq <= 1
                                  else f"adaptive Gauss-Hermite, {self.fit.fit.nagq} nodes"),
                "reference": self.reference, "n": self.fit.nobs, "n_raters": self.n_raters,
                "thresholds": rows(self.thresholds), "items": rows(self.items), "sd_rater": self.sd_rater,
                "loglik": self.loglik, "notes": list(self.notes), "simulated": self.provenance.simulated}

    def summary(self) -> str:
        """The fit as text laid out like ``summary(clmm(...))``."""
        nagq = self.fit.fit.nagq
        approx = "Laplace" if nagq <= 1 else f"Adaptive Gauss-Hermite quadrature ({nagq} nodes)"
        lines = ["Cumulative Link Mixed Model fitted with the " + approx, "",
                 f"formula: answer ~ {self.item_column} + (1 | rater)", "",
                 " link  threshold nobs logLik", f" logit flexible  {self.fit.nobs:<4} {self.loglik:.2f}", "",
                 "Random effects:", " Groups Name        Variance Std.Dev.",
                 f" rater  (Intercept) {self.sd_rater ** 2:.4f}   {self.sd_rater:.4f}",
                 f"Number of groups:  rater {self.n_raters}", "", "Coefficients:",
                 f"{'':<22}{'Estimate':>9} {'Std. Error':>10} {'z value':>8} {'Pr(>|z|)':>9}"]
        for name, r in self.items.iterrows():
            lines.append(f"{str(name):<22}{r.estimate:>9.4f} {r.se:>10.4f} {r.z:>8.3f} {r.p:>9.3g}")
        lines += ["", "Threshold coefficients:", f"{'':<6}{'Estimate':>9} {'Std. Error':>10} {'z value':>8}"]
        for name, r in self.thresholds.iterrows():
            lines.append(f"{str(name):<6}{r.estimate:>9.4f} {r.se:>10.4f} {r.z:>8.3f}")
        lines += [f"Note: {n}" for n in self.notes]
        return "\n".join(lines)


def likert_model(data: pd.DataFrame, *, answer: str = "answer", item: str = "item", rater: str = "rater",
                 items: list[str] | None = None, nagq: int = 1) -> LikertModel:
    """Fit ``answer ~ item + (1 | rater)``, a cumulative logit mixed model (``ordinal::clmm``).

    Parameters
    ----------
    data : DataFrame
        One row per answer (a questionnaire frame: ``hl.load_questionnaires()``).
    answer, item, rater : str
        The columns of the answer (ordered numbers, e.g. 1-5), the item, the rater.
    items : list of str, optional
        The items in order; the first is the reference (default: the order in which the
        items first appear, the codebook's order for a loaded questionnaire).
    nagq : int
        1: the Laplace approximation (clmm's default); more: adaptive Gauss-Hermite
        quadrature with that many nodes per rater.

    Returns
    -------
    LikertModel
        ``.thresholds``, ``.items``, ``.sd_rater``, ``.loglik``, ``.predicted_shares()``,
        ``.summary()``, ``.to_dict()``.  Rows without an answer are left out, and a note says
        how many.

    Examples
    --------
    >>> import hlstudy as hl
    >>> q = hl.load_questionnaires()
    >>> m = hl.likert_model(q[q["table"] == "influencing_factors"])
    >>> m.reference, m.items.index.tolist()
    ('q_position', ['itemq_sequence', 'itemq_force', 'itemq_speed'])
    >>> round(float(m.items.loc["itemq_speed", "estimate"]), 2)
    -2.21
    """
    for column in (answer, item, rater):
        if column not in data.columns:
            raise ModelError(f"no column {column!r} in the data (columns: {list(data.columns)})")
    values = pd.to_numeric(data[answer], errors="coerce")
    bad = data[answer].notna() & values.isna()
    if bad.any():
        i = int(np.flatnonzero(bad.to_numpy())[0])
        raise ModelError(f"answer {data[answer].iloc[i]!r} (row {i + 1}, column {answer!r}) is not a number")
    notes = []
    keep = values.notna().to_numpy()
    if not keep.all():
        notes.append(f"{int((~keep).sum())} row(s) without an answer are left out")
    frame = data.loc[keep].assign(**{answer: values[keep]})
    order = list(items) if items is not None else list(dict.fromkeys(frame[item].astype(str)))
    unknown = sorted(set(frame[item].astype(str)) - set(order))
    if unknown:
        raise ModelError(f"item(s) {unknown} are not in the given order {order}")
    order = [i for i in order if i in set(frame[item].astype(str))]
    if len(order) < 2:
        raise ModelError(f"{len(order)} item: the model compares at least two items")
    frame = frame.assign(**{item: pd.Categorical(frame[item].astype(str), categories=order, ordered=True)})
    levels = sorted(frame[answer].unique().tolist())
    if len(levels) < 2:
        raise ModelError(f"every answer is {levels[0]:g}: there is no variation to model")
    if frame[rater].astype(str).nunique() < 2:
        raise ModelError("1 rater: the rater variance needs at least 2 raters")
    # the codebook's item order as an ordered factor; answers as ordered numbers
    data_used = pd.DataFrame({"answer": frame[answer].to_numpy(),
                              "item": pd.Categorical(frame[item].astype(str), categories=order, ordered=True),
                              "rater": frame[rater].astype(str).to_numpy()})
    fit = clmm("answer ~ item + (1 | rater)", data_used, nagq=nagq)
    coefficients = fit.coefficients
    thresholds = coefficients.iloc[:len(fit.threshold_names)][["estimate", "se", "z", "p"]]
    items_table = coefficients.iloc[len(fit.threshold_names):][["estimate", "se", "z", "p"]].copy()
    items_table["ci_low"] = items_table["estimate"] - Z_95 * items_table["se"]
    items_table["ci_high"] = items_table["estimate"] + Z_95 * items_table["se"]
    return LikertModel(fit, thresholds, items_table, item, tuple(order), tuple(notes + fit.notes()),
                       provenance_of(data))
