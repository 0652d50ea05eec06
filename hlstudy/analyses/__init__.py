"""The study's analyses: computations on tidy frames that compose the model engines
(:mod:`hlstudy.models`), the features (:mod:`hlstudy.kinematics`) and the learner into the
paper's results.  Frames in, result objects out (:class:`hlstudy.results.Result`); no file is
read or written.

- :mod:`~hlstudy.analyses.dataset_summary`: Tables I and II of the demonstration and generated sets;
- :mod:`~hlstudy.analyses.describe`: the ratings' and questionnaires' descriptive results;
- :mod:`~hlstudy.analyses.rating_model`: the study's rating model and its rules for terms;
- :mod:`~hlstudy.analyses.link`: trajectory features against the ratings;
- :mod:`~hlstudy.analyses.power`: simulation-based power of the next cohort.
"""
