"""The steps of ``hlstudy report``, in the order they run.

Each module is one step: it computes with the public analyses, writes the files it owns
through the run's :class:`~hlstudy.outputs.OutputFolder`, and renders its own section of the
report from its in-memory result (``STEP``, a :class:`~hlstudy.report.context.Step`).
A new analysis is a new module here and one line in ``STEPS``.
"""

from __future__ import annotations

from hlstudy.report.context import Step
from hlstudy.report.steps import features, figures, learner, link, model, paper, power, ratings, tables

STEPS: tuple[Step, ...] = (tables.STEP, ratings.STEP, model.STEP, features.STEP, link.STEP, learner.STEP, power.STEP,
                           figures.STEP, paper.STEP)
