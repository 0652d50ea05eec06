"""Every number the paper prints, in one place (nothing here computes).

``PAPER_TABLE_1``, ``PAPER_TABLE_1_TEXT``, ``PAPER_TABLE_2``: Tables I and II and the text
beside them, with ``PRINTED_DECIMALS``; ``PAPER_RATINGS``, ``PAPER_LIKERT``,
``PAPER_DEMOGRAPHICS``: the results of the rating study (Sec. V-C, V-D; Tables III and IV;
the second study's participants); ``FIG3_*``: the recording Fig. 3 shows.  The comparison of
these numbers with the reproduced ones is :mod:`hlstudy.products.paper`.

>>> PAPER_RATINGS["mean"], PAPER_TABLE_1["duration_s"]["mean"]
(71.5, 2.802)
"""

from __future__ import annotations

#: The recording the paper's Fig. 3 shows (B, uppercase): participant 2, repetition 2.
FIG3_PARTICIPANT = 2
FIG3_REPETITION = 2

# The paper's results section (Sec. V-C, V-D; Tables III and IV).
PAPER_RATINGS = {
    "n": 1092, "mean": 71.50, "sd": 22.56, "n_above_50": 887, "share_above_50": 0.812,
    "rater_mean_min": 50.02, "rater_mean_max": 96.15,
    "uppercase_mean": 72.0, "uppercase_sd": 22.4, "lowercase_mean": 71.0, "lowercase_sd": 22.7,
    "character_mean_min": 57.43, "character_mean_max": 83.95,
    "highest": {"O_Lowercase": 83.95, "S_Uppercase": 82.38, "C_Lowercase": 81.76},
    "lowest": {"F_Uppercase": 57.43, "J_Lowercase": 58.95, "K_Lowercase": 61.05},
}
PAPER_LIKERT = {  # column: (label, table, mean, sd)
    "q_position": ("Geometric positioning", "influencing_factors", 3.71, 0.96),
    "q_sequence": ("Trajectory sequence", "influencing_factors", 3.57, 1.03),
    "q_force": ("Applied force", "influencing_factors", 3.52, 1.03),
    "q_speed": ("Speed of motion", "influencing_factors", 2.81, 1.08),
    "q_prefer_humanlike": ("Preference for human-like behaviour", "collaboration", 3.76, 0.62),
    "q_predictability": ("Predictability", "collaboration", 3.52, 1.17),
    "q_willingness": ("Willingness to collaborate", "collaboration", 3.43, 0.87),
    "q_trust": ("Trust", "collaboration", 3.24, 0.94),
}
PAPER_DEMOGRAPHICS = {"n": 21, "male": 14, "female": 7, "age_min": 21, "age_max": 53,
                      "age_mean": 27.24, "age_sd": 8.47}

# Values printed in the paper (Tables I and II, and the text beside them).
PAPER_TABLE_1 = {
    "duration_s": {"mean": 2.802, "std": 1.543, "min": 0.302, "max": 14.674},
    "data_points": {"mean": 95.5, "std": 49.5, "min": 13, "max": 360},
    "force_n": {"mean": 1.268, "std": 0.572, "min": 0.100, "max": 5.380},
    "path_length_mm": {"mean": 65.31, "std": 20.38, "min": 19.91, "max": 128.45},
}
PAPER_TABLE_1_TEXT = {
    "n_trajectories": 3142, "n_participants": 22, "per_character_mean": 60.4,
    "workspace_x_min": 3.53, "workspace_x_max": 36.11,
    "workspace_y_min": 0.00, "workspace_y_max": 37.03,
}
PAPER_TABLE_2 = {
    "duration_s": {"mean": 2.702, "std": 0.744, "min": 1.030, "max": 4.390},
    "data_points": {"mean": 271.0, "std": 74.4, "min": 104, "max": 440},
    "force_n": {"mean": 1.084, "std": 0.257, "min": 0.000, "max": 1.868},
    "path_length_mm": {"mean": 63.87, "std": 19.09, "min": 23.77, "max": 113.60},
    "contact_activation": {"mean": 0.864, "std": 0.159},
}
#: Printed decimals per metric of Tables I and II: (mean, std, min, max).
PRINTED_DECIMALS = {
    "duration_s": (3, 3, 3, 3),
    "data_points": (1, 1, 0, 0),
    "force_n": (3, 3, 3, 3),
    "path_length_mm": (2, 2, 2, 2),
    "contact_activation": (3, 3, None, None),
}
