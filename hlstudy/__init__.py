"""hlstudy: a human-likeness study of robot handwriting, end to end.

The public API, one flat namespace (``import hlstudy as hl``).  Every function takes tidy
frames and returns a frame or a small result object holding frames; the columns it reads
are keyword arguments, its options keyword-only.  Frames loaded from a project carry their
provenance (``frame.attrs["hlstudy"]``: simulated ratings, which cohorts, a modified
dataset) into every result, table and figure built on them.

Loaders
    :func:`load_demonstrations`, :func:`load_generated`, :func:`load_ratings`,
    :func:`load_questionnaires`, :func:`load_forced_choice` (human-or-robot answers), :func:`find_time_quirks`,
    :func:`verify_dataset`, :func:`add_cohort` (with :class:`ReadOptions`, :class:`Metadata`),
    :func:`add_forced_choice_cohort`, :func:`project` (a project's folders)
Analyses
    :func:`dataset_summaries`, :func:`tables_vs_paper` (Tables I-II beside the paper), :func:`results_vs_paper`
    (every printed result beside the reproduced one),
    :func:`describe_ratings`, :func:`describe_questionnaire`, :func:`mixed_model`
    (Gaussian or ordered beta), :func:`lmer` (any lme4 formula), :func:`glmer` (binomial or Poisson answers, any
    formula), :func:`clmm` (ordinal answers, any
    formula), :func:`ordbeta` (a bounded slider, any formula),
    :func:`anova` (type III F tests), :func:`compare` (nested fits: lme4's ``anova(m0, m1)``), :func:`r2`
    (Nakagawa's R²),
    :func:`emmeans` (marginal means and contrasts, of any fit), :func:`joint_tests` (emmeans' Wald
    tests of every term, of any fit), :func:`simulated_residuals` (DHARMa's quantile residuals of a
    glmer fit),
    :func:`fit_rating_model`, :func:`likert_model`, :func:`icc`,
    :func:`trajectory_features`, :func:`stroke_features`, :func:`link_features`,
    :func:`analyse_forced_choice` (a human-or-robot cohort: shares, glmer, d'), :func:`link_judged_human`
    (its link to the features), :func:`learn_character`,
    :func:`learn_characters`, :func:`compare_trajectory`, :func:`power_analysis`, :func:`trial_order` (the rating
    experiment's per-participant order)
Errors
    :class:`HlstudyError` (every error of hlstudy's own), :class:`ModelError` (a formula, data or
    option a model cannot take), :class:`InputFileError` (names the file, row and column)
Figures
    :func:`boxplot`, :func:`forest_plot` (axes-level, ``ax=``); :func:`demonstration_figure`,
    :func:`generated_figure`, :func:`output_figure`, :func:`likert_figure`, :func:`diagnostics_figure`,
    :func:`forced_choice_figure`
    (figure-level)

Examples
--------
>>> import hlstudy as hl
>>> m = hl.lmer("score ~ case + (1 | rater_key) + (1 | char_id)", hl.load_ratings())
>>> m.fixed.loc["caseUppercase", ["estimate", "df"]].round(3).tolist()
[1.035, 50.0]
"""

from __future__ import annotations

import importlib

_API: dict[str, str] = {
    "load_demonstrations": "hlstudy.data.demonstrations",
    "load_generated": "hlstudy.data.generated",
    "load_ratings": "hlstudy.cohorts.study",
    "load_questionnaires": "hlstudy.cohorts.study",
    "load_forced_choice": "hlstudy.cohorts.forced_choice",
    "find_time_quirks": "hlstudy.data.demonstrations",
    "verify_dataset": "hlstudy.data.fetch",
    "add_cohort": "hlstudy.cohorts.intake",
    "add_forced_choice_cohort": "hlstudy.cohorts.forced_choice",
    "ReadOptions": "hlstudy.cohorts.formats.common",
    "Metadata": "hlstudy.cohorts.intake",
    "project": "hlstudy.paths",
    "dataset_summaries": "hlstudy.analyses.dataset_summary",
    "tables_vs_paper": "hlstudy.products.paper",
    "results_vs_paper": "hlstudy.products.paper",
    "describe_ratings": "hlstudy.analyses.describe",
    "describe_questionnaire": "hlstudy.analyses.describe",
    "mixed_model": "hlstudy.models.mixed",
    "lmer": "hlstudy.models.lmer",
    "glmer": "hlstudy.models.glmer",
    "anova": "hlstudy.models.inference.anova",
    "compare": "hlstudy.models.inference.comparison",
    "r2": "hlstudy.models.inference.r2",
    "emmeans": "hlstudy.models.inference.emmeans",
    "joint_tests": "hlstudy.models.inference.joint_tests",
    "simulated_residuals": "hlstudy.models.inference.quantile_residuals",
    "fit_rating_model": "hlstudy.analyses.rating_model",
    "likert_model": "hlstudy.analyses.likert",
    "clmm": "hlstudy.models.clmm",
    "ordbeta": "hlstudy.models.ordbeta",
    "icc": "hlstudy.models.reliability",
    "trajectory_features": "hlstudy.kinematics.features",
    "stroke_features": "hlstudy.kinematics.features",
    "link_features": "hlstudy.analyses.link",
    "analyse_forced_choice": "hlstudy.analyses.forced_choice",
    "link_judged_human": "hlstudy.analyses.forced_choice",
    "learn_character": "hlstudy.learning.pipeline",
    "learn_characters": "hlstudy.learning.pipeline",
    "compare_trajectory": "hlstudy.learning.compare",
    "power_analysis": "hlstudy.analyses.power",
    "trial_order": "hlstudy.experiment.order",
    "boxplot": "hlstudy.figures.scores",
    "forest_plot": "hlstudy.figures.link",
    "demonstration_figure": "hlstudy.figures.trajectories",
    "generated_figure": "hlstudy.figures.trajectories",
    "output_figure": "hlstudy.figures.trajectories",
    "likert_figure": "hlstudy.figures.likert",
    "diagnostics_figure": "hlstudy.figures.diagnostics",
    "forced_choice_figure": "hlstudy.figures.forced_choice",
    "Provenance": "hlstudy.provenance",
    "provenance_of": "hlstudy.provenance",
    # the errors a caller catches: every one of hlstudy's, a model's, an input file's
    "HlstudyError": "hlstudy.errors",
    "ModelError": "hlstudy.models.design",
    "InputFileError": "hlstudy.errors",
}

__all__ = [*_API, "__version__"]


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("hlstudy")
    except PackageNotFoundError:  # a source tree that was never installed
        return "0+unknown"


def __getattr__(name: str) -> object:
    # Lazy, so `import hlstudy` stays fast and a notebook imports only what it uses (the version
    # too: importlib.metadata costs tens of milliseconds at every start).
    if name == "__version__":
        globals()["__version__"] = value = _version()
        return value
    if name in _API:
        value = getattr(importlib.import_module(_API[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'hlstudy' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_API})
