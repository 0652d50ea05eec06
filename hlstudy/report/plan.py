"""The steps of ``hlstudy report``, in the order they run.

Each step is a module of :mod:`hlstudy.report.steps`: it computes and writes its files
through the capability of :mod:`hlstudy.products` that the matching command also uses, and
renders its own section of the report from its in-memory result (``STEP``, a
:class:`~hlstudy.report.context.Step`).  A new analysis is a new step (a module, or a
:class:`~hlstudy.report.context.Step` built here) and one entry in ``STEPS``.
"""

from __future__ import annotations

from hlstudy.report.context import Step
from hlstudy.report.steps import (
    features,
    figures,
    forced_choice,
    learner,
    link,
    model,
    paper,
    power,
    ratings,
    tables,
)

STEPS: tuple[Step, ...] = (tables.STEP, ratings.STEP, model.STEP, features.STEP, link.STEP, forced_choice.STEP,
                           learner.STEP, power.STEP, figures.STEP, paper.STEP)
