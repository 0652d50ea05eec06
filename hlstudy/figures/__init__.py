"""Paper-ready figures: pure drawing functions, frames in, matplotlib out.

* :mod:`~hlstudy.figures.scores`: the 52-character boxplot (Fig. 6, :func:`boxplot` on an
  Axes), scores per case, power against raters;
* :mod:`~hlstudy.figures.likert`: Likert items as diverging stacked bars (Tables III-IV);
* :mod:`~hlstudy.figures.trajectories`: a demonstration (Fig. 3), a generated trajectory
  over its training demonstrations (Fig. 4), the 100 Hz output (Fig. 5);
* :mod:`~hlstudy.figures.link`: the feature-rating forest plot and scatter plots;
* :mod:`~hlstudy.figures.style`: sizes, fonts, colours, the SIMULATED mark, saving.

Nothing here reads a project's files; the registry behind ``hlstudy figure NAME``, which
loads what each figure needs, is :mod:`hlstudy.products.figures`.
"""
