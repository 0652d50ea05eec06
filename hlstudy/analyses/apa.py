"""Numbers as an APA-style results section prints them (Publication Manual of the American
Psychological Association, 7th ed., sec. 6.36-6.46), and the study's results paragraph.

* p: exact to two decimals (three where two would blur it: below .01, or near .05), ``p < .001``
  below that, no leading zero (``p = .47``);
* statistics that cannot exceed 1 (p, R², an ICC, a correlation) lose the leading zero
  (``R² = .03``); others keep it (``b = 1.04``, ``SE = 0.72``);
* a t or F test with its df: ``t(50.0) = 0.60``, ``F(1, 50.0) = 0.36``.

:func:`results_paragraph` builds the paragraph from the tables' numbers, each rounded as shown,
so that every number in it can be found in a table.
"""

from __future__ import annotations

import math


def apa_number(value: float, digits: int = 2, bounded: bool = False) -> str:
    """``value`` to ``digits`` decimals; ``bounded`` (at most 1 in size) drops the leading zero.

    >>> apa_number(1.0345), apa_number(0.0349, 3, bounded=True), apa_number(-0.5, bounded=True)
    ('1.03', '.035', '-.50')
    """
    text = f"{value:.{digits}f}"
    if bounded:
        text = text.replace("0.", ".", 1) if text.startswith(("0.", "-0.")) else text
    return text


def apa_p(p: float) -> str:
    """A p value as APA prints it, with its relation sign.

    >>> apa_p(0.4712), apa_p(0.0496), apa_p(0.0042), apa_p(0.00002)
    ('p = .47', 'p = .050', 'p = .004', 'p < .001')
    """
    if not math.isfinite(p):
        return "p = n/a"
    if p < 0.001:
        return "p < .001"
    digits = 3 if p < 0.01 or 0.045 <= p < 0.055 else 2
    return f"p = {apa_number(p, digits, bounded=True)}"


def apa_t(t: float, df: float) -> str:
    """``t(df) = t`` with one decimal of df.

    >>> apa_t(0.5961, 49.96)
    't(50.0) = 0.60'
    """
    return f"t({df:.1f}) = {t:.2f}"


def apa_f(f: float, num_df: int, den_df: float) -> str:
    """``F(num, den) = F``.

    >>> apa_f(0.3553, 1, 49.96)
    'F(1, 50.0) = 0.36'
    """
    return f"F({int(num_df)}, {den_df:.1f}) = {f:.2f}"


def effect_sentence(name: str, estimate: float, se: float, t: float, df: float, p: float, alpha: float = 0.05) -> str:
    """One effect's sentence: significant or not, b, SE, t and p.

    >>> effect_sentence("case", 1.0345, 1.7359, 0.596, 50.0, 0.554)
    'The case effect was not significant, b = 1.03, SE = 1.74, t(50.0) = 0.60, p = .55.'
    """
    verdict = "was significant" if p < alpha else "was not significant"
    return f"The {name} effect {verdict}, b = {estimate:.2f}, SE = {se:.2f}, {apa_t(t, df)}, {apa_p(p)}."


def results_paragraph(*, formula: str, structure: str, fixed: dict, f_test: dict, means: list[dict],
                      contrast: dict, r2: dict, icc: dict, simulated: bool, singular: str = "") -> str:
    """The study's results paragraph from its tables' numbers.

    ``fixed``: the case coefficient (estimate, se, t, df, p); ``f_test``: its F test (F, num_df,
    den_df, p); ``means``: each case's marginal mean (case, emmean, se, ci_low, ci_high);
    ``contrast``: their difference (contrast, estimate, se, df, t, p); ``r2``: marginal and
    conditional (NaN: not defined); ``icc``: ICC2 and ICC2k with their bounds; ``structure``: why
    this model; ``singular``: the variance at zero when the reported fit is singular (what it means
    is said).
    """
    parts = []
    if simulated:
        parts.append("SIMULATED DATA: these numbers come from hlstudy's simulated cohort, not from raters.")
    parts.append(f"Human-likeness scores were analysed with a linear mixed model, {formula}, fitted by REML; "
                 f"t and F tests use Satterthwaite's degrees of freedom. {structure}")
    if singular:
        parts.append(f"The fit was singular: the {singular} variance was estimated at zero, so the data show no "
                     "variation of that kind beyond the residual (with few levels it cannot be told apart from it); "
                     "the fixed effects' tests stand, but the random part is at its boundary.")
    parts.append(effect_sentence("case", fixed["estimate"], fixed["se"], fixed["t"], fixed["df"], fixed["p"])
                 + f" The type III test gave {apa_f(f_test['F'], f_test['num_df'], f_test['den_df'])}, "
                 f"{apa_p(f_test['p'])}.")
    shown = "; ".join(f"{m['case']} M = {m['emmean']:.2f}, SE = {m['se']:.2f}, 95% CI [{m['ci_low']:.2f}, "
                      f"{m['ci_high']:.2f}]" for m in means)
    parts.append(f"Estimated marginal means: {shown}; the difference ({contrast['contrast']}) was "
                 f"{contrast['estimate']:.2f}, SE = {contrast['se']:.2f}, {apa_t(contrast['t'], contrast['df'])}, "
                 f"{apa_p(contrast['p'])}.")
    if not math.isnan(r2["conditional"]):
        parts.append(f"The fixed effects explained R²m = {apa_number(r2['marginal'], 3, True)} of the variance, "
                     f"fixed and random effects together R²c = {apa_number(r2['conditional'], 3, True)} (Nakagawa & "
                     "Schielzeth, 2013).")
    else:
        parts.append(f"The fixed effects explained R²m = {apa_number(r2['marginal'], 3, True)} of the variance "
                     "(without the random variances); R²c is not defined for a singular fit (Nakagawa & "
                     "Schielzeth, 2013; performance's r2_nakagawa).")
    parts.append(f"Agreement between raters was ICC(2,1) = {apa_number(icc['ICC2']['value'], 3, True)}, 95% CI "
                 f"[{apa_number(icc['ICC2']['low'], 3, True)}, {apa_number(icc['ICC2']['high'], 3, True)}], and for "
                 f"the mean of the raters ICC(2,k) = {apa_number(icc['ICC2k']['value'], 3, True)}, 95% CI "
                 f"[{apa_number(icc['ICC2k']['low'], 3, True)}, {apa_number(icc['ICC2k']['high'], 3, True)}].")
    return " ".join(parts)
