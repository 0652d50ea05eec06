"""The study's Likert answers as a cumulative link mixed model: ``answer ~ item + (1 | rater)``
fitted by :func:`hlstudy.clmm` (``ordinal::clmm``'s model, Laplace or adaptive Gauss-Hermite).

:func:`likert_model` is the study's use of :func:`hlstudy.clmm`: one item factor in the
codebook's order (its first item the reference), one random intercept per rater, answers as
ordered numbers; it returns the clmm fit itself.  :func:`predicted_shares` gives the answer
shares that fit predicts for a new rater, :func:`likert_summary` the fit in the plain numbers
the questionnaire tables show.  ``tests/R/likert.R`` checks it against ordinal 2022.11.16.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from hlstudy.display import agree, counted
from hlstudy.models.clmm import CumulativeLinkMixedFit, clmm
from hlstudy.models.design import ModelError

__all__ = ["LIKERT_FORMULA", "likert_model", "likert_summary", "predicted_shares", "reference_item"]

#: The model, on the columns :func:`likert_model` lays out.
LIKERT_FORMULA = "answer ~ item + (1 | rater)"


def likert_model(data: pd.DataFrame, *, answer: str = "answer", item: str = "item", rater: str = "rater",
                 items: list[str] | None = None, nagq: int = 1) -> CumulativeLinkMixedFit:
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
    CumulativeLinkMixedFit
        ``.thresholds``, ``.fixed`` (the items' log odds against the reference, with Wald 95 %
        intervals), ``.varcorr``, ``.loglik``, ``.summary()``; rows without an answer are left
        out and a note says how many.

    Examples
    --------
    >>> import hlstudy as hl
    >>> q = hl.load_questionnaires()
    >>> m = hl.likert_model(q[q["table"] == "influencing_factors"])
    >>> reference_item(m), m.fixed.index.tolist()
    ('q_position', ['itemq_sequence', 'itemq_force', 'itemq_speed'])
    >>> round(float(m.fixed.loc["itemq_speed", "estimate"]), 2)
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
    frame = data.assign(**{answer: values})
    answered = frame[frame[answer].notna()]
    order = list(items) if items is not None else list(dict.fromkeys(answered[item].astype(str)))
    unknown = sorted(set(answered[item].astype(str)) - set(order))
    if unknown:
        raise ModelError(f"{agree(len(unknown), 'item')} {unknown} {agree(len(unknown), 'is', 'are')} not in "
                         f"the given order {order}")
    order = [i for i in order if i in set(answered[item].astype(str))]
    if answered.empty:
        raise ModelError("no questionnaire answers to model (a cohort added without --questionnaire has none)")
    if len(order) < 2:
        raise ModelError(f"{counted(len(order), 'item')} answered: the model compares at least two items")
    levels = sorted(answered[answer].unique().tolist())
    if len(levels) < 2:
        raise ModelError(f"every answer is {levels[0]:g}: there is no variation to model")
    if answered[rater].astype(str).nunique() < 2:
        raise ModelError("1 rater: the rater variance needs at least 2 raters")
    # the codebook's item order as the factor's levels (its first the reference; unordered, so treatment
    # contrasts, as R's factor(levels = ) gives); answers as ordered numbers; a row without an answer
    # is left out by clmm, which says so
    data_used = pd.DataFrame({"answer": frame[answer].to_numpy(),
                              "item": pd.Categorical(frame[item].astype(str), categories=order),
                              "rater": frame[rater].astype(str).to_numpy()}, index=frame.index)
    data_used.attrs = dict(data.attrs)
    return clmm(LIKERT_FORMULA, data_used, nagq=nagq)


def reference_item(fit: CumulativeLinkMixedFit) -> str:
    """The reference item of a :func:`likert_model` fit (the first of the codebook's order)."""
    return fit.model.levels["item"][0]


def predicted_shares(fit: CumulativeLinkMixedFit) -> pd.DataFrame:
    """The share of each answer a :func:`likert_model` fit predicts per item for a new rater
    (averaged over the raters' intercepts), to set beside the observed shares: rows the items in
    order, columns the answer levels.

    >>> import hlstudy as hl
    >>> q = hl.load_questionnaires()
    >>> shares = predicted_shares(hl.likert_model(q[q["table"] == "collaboration"]))
    >>> shares.columns.tolist(), bool(np.allclose(shares.sum(axis=1), 1))
    (['1', '2', '3', '4', '5'], True)
    """
    order = fit.model.levels["item"]
    items = pd.DataFrame({"item": pd.Categorical(order, categories=order)})
    probs = fit.predict(items, type="prob", random="average")
    return pd.DataFrame(probs.to_numpy(), index=pd.Index(order, name="item"), columns=list(fit.levels))


def likert_summary(fit: CumulativeLinkMixedFit) -> dict:
    """A :func:`likert_model` fit as the plain numbers the questionnaire tables and ``hlstudy
    likert --json`` show: the model, approximation, reference item, counts, thresholds and items
    (estimate, se, p), the raters' SD, logLik, notes.

    >>> import hlstudy as hl
    >>> q = hl.load_questionnaires()
    >>> s = likert_summary(hl.likert_model(q[q["table"] == "collaboration"]))
    >>> s["reference"], s["n_raters"], sorted(s)[:3]
    ('q_prefer_humanlike', 21, ['approximation', 'items', 'loglik'])
    """
    def rows(frame: pd.DataFrame) -> dict:
        return {str(k): {"estimate": float(r.estimate), "se": float(r.se), "p": float(r.p)}
                for k, r in frame.iterrows()}

    nagq = fit.fit.nagq
    sd = fit.varcorr
    return {"model": f"{LIKERT_FORMULA}, {fit.link} link",
            "approximation": "Laplace" if nagq <= 1 else f"adaptive Gauss-Hermite, {nagq} nodes", "nagq": int(nagq),
            "reference": reference_item(fit), "n": fit.nobs, "n_raters": fit.ngroups["rater"],
            "thresholds": rows(fit.thresholds), "items": rows(fit.fixed),
            "sd_rater": float(sd.loc[sd["grp"] == "rater", "sdcor"].iloc[0]), "loglik": float(fit.loglik),
            "notes": fit.notes(), "simulated": fit.simulated}
