"""The GMM+GMR learner: from the human demonstrations to one 100 Hz trajectory per character.

Pipeline (the paper's, and the authors' published MATLAB code), one module per stage:
``preprocess`` (pen lifts, 200 arc-length samples, normalised time), ``selection`` (21 most
typical demonstrations, 10 training demonstrations with the modal stroke count), ``gmr`` (a
K = 20 mixture on ``[t, x, y, force, t_norm]`` per stroke and regression on t at 500 points),
``export`` (the 10 ms robot trajectory and its CSV); ``pipeline`` runs them per character
and ``compare`` measures a retrained set against the published files.
"""

from hlstudy.learning.pipeline import (
    DemonstrationChoice,
    LearnedCharacter,
    LearnerConfig,
    choose_demonstrations,
    learn_character,
    learn_characters,
    learn_stroke,
)

__all__ = ["DemonstrationChoice", "LearnedCharacter", "LearnerConfig", "choose_demonstrations", "learn_character",
           "learn_characters", "learn_stroke"]
