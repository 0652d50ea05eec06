"""``hlstudy report``: run every analysis step that the available data supports, then write
``figures/report.md`` and ``figures/report.html``.

Each step writes its outputs into the figures folder.  A failing step is reported by name
with its reason; the other steps still run, and the exit status is non-zero.  Every step
that reads ratings analyses the same cohorts (``--cohort``, ``--allow-mixed``; by default
every real cohort when one exists, else the simulated one).

The package: :mod:`~hlstudy.report.context` (what the steps share, what a run did),
:mod:`~hlstudy.report.steps` (one module per step: it computes, writes the files it owns and
renders its own section), :mod:`~hlstudy.report.cache` (fingerprints: a step whose code and
inputs are unchanged is skipped and says so; ``--force`` redoes everything),
:mod:`~hlstudy.report.document` (Markdown and HTML) and :mod:`~hlstudy.report.runner`.

The report text holds no times and no dates, so two runs over the same inputs give the same
bytes; timings are printed on the terminal (and measured by ``benchmarks/bench_report.py``).
"""

from hlstudy.report.context import ReportContext, RunRecord, Step, StepOutput
from hlstudy.report.plan import STEPS
from hlstudy.report.runner import run_report

__all__ = ["STEPS", "ReportContext", "RunRecord", "Step", "StepOutput", "run_report"]
