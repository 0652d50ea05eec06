"""The rating experiment: a jsPsych 8 folder that shows the stimuli to a new cohort of raters
and saves data that ``hlstudy cohort add`` reads without a map file.

- :mod:`~hlstudy.experiment.order`: the per-participant character order (Python twin of the page's);
- :mod:`~hlstudy.experiment.jspsych`: jsPsych from the npm registry, pinned and integrity-checked;
- :mod:`~hlstudy.experiment.stimulus_folder`: reading a folder written by ``hlstudy stimuli``;
- :mod:`~hlstudy.experiment.build`: every file of the experiment folder;
- ``templates/``: the page, the procedure (experiment.js), its style and the consent template.
"""

from hlstudy.experiment.order import trial_order

__all__ = ["trial_order"]
