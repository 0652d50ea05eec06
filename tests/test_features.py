"""Feature tables on the real dataset, the human-likeness distance, and the link to ratings."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.stats import spearmanr

from conftest import shipped_root
from hlstudy.analyses.link import bootstrap_spearman, link_features, standardise
from hlstudy.characters import CHAR_IDS, CHARACTERS, char_id_categorical
from hlstudy.cohorts.simulate import SimulationParameters, simulate_scores
from hlstudy.kinematics.features import (
    FEATURE_DICTIONARY,
    dictionary_frame,
    feature_tables,
    generated_feature_table,
    humanlike_distance,
)
from hlstudy.provenance import Provenance, with_provenance

SHIPPED = shipped_root()  # the session's scratch project: only what the repository ships

REPO = Path(__file__).resolve().parents[1]
ROUND_GENERATED = {"C_Uppercase", "C_Lowercase", "O_Uppercase", "O_Lowercase", "S_Uppercase"}


@pytest.fixture(scope="module")
def human_features(demonstrations):
    return feature_tables(demonstrations)


@pytest.fixture(scope="module")
def generated_features(generated, human_features):
    return generated_feature_table(generated, human_features[0])


def test_one_row_per_trajectory_with_ids_first(human_features, generated_features):
    human, strokes = human_features
    assert len(human) == 3142 and list(human.columns[:3]) == ["char_id", "participant", "repetition"]
    gen, gen_strokes = generated_features
    assert len(gen) == 52 and gen.columns[0] == "char_id"
    assert gen["char_id"].astype(str).tolist() == list(CHAR_IDS)
    assert strokes.groupby(["char_id", "participant", "repetition"], observed=True).ngroups == 3142
    assert (human["n_strokes"] == strokes.groupby(["char_id", "participant", "repetition"],
                                                  observed=True).size().to_numpy()).all()
    assert gen_strokes["stroke"].ge(0).all()


def test_basic_features_reproduce_tables_i_and_ii(human_features, generated_features):
    human, gen = human_features[0], generated_features[0]
    # Table I / the files: path length with lifts 65.31 +- 20.38; duration 2.802 +- 1.543
    assert human["path_length_with_lifts_mm"].mean() == pytest.approx(65.31, abs=0.005)
    assert human["path_length_with_lifts_mm"].std() == pytest.approx(20.38, abs=0.005)
    assert human["duration_s"].mean() == pytest.approx(2.802, abs=0.001)
    assert gen["path_length_with_lifts_mm"].mean() == pytest.approx(63.889, abs=0.001)
    assert gen["contact_share"].mean() == pytest.approx(0.864, abs=0.0005)
    assert (gen["path_length_mm"] <= gen["path_length_with_lifts_mm"] + 1e-9).all()
    assert gen.loc[gen["char_id"] == "E_Uppercase", "n_strokes"].item() == 3


def test_round_letters_have_no_power_law_and_say_why(generated_features, human_features):
    gen = generated_features[0].set_index(generated_features[0]["char_id"].astype(str))
    for char_id in ROUND_GENERATED:
        assert np.isnan(gen.loc[char_id, "powerlaw_beta"])
        assert gen.loc[char_id, "powerlaw_reason"].startswith("curvature nearly constant")
    usable = gen["powerlaw_beta"].notna()
    assert (gen.loc[usable, "powerlaw_reason"] == "").all()
    assert (gen.loc[usable, "powerlaw_ci_low"] < gen.loc[usable, "powerlaw_beta"]).all()
    # human handwriting: the classic exponent, near -1/3
    assert human_features[0]["powerlaw_beta"].median() == pytest.approx(-1 / 3, abs=0.03)


@pytest.mark.slow
def test_character_ranking_is_stable_across_nearby_filter_windows(demonstrations, generated):
    def ranking(frame, window):
        table = feature_tables(frame, window_s=window)[0]
        return table.groupby("char_id", observed=True)[["ldlj", "sparc"]].mean()

    for frame, floor in ((demonstrations, 0.99), (generated, 0.95)):
        reference = ranking(frame, 0.21)
        for window in (0.17, 0.25):
            other = ranking(frame, window)
            for column in ("ldlj", "sparc"):
                assert spearmanr(reference[column], other[column])[0] > floor, (window, column)


def test_humanlike_distance_percentiles_and_robust_z():
    human = pd.DataFrame({"char_id": ["A_Uppercase"] * 5, "f": [1.0, 2, 3, 4, 5], "g": [2.0, 1, 4, 3, 5]})
    gen = pd.DataFrame({"char_id": ["A_Uppercase"], "f": [3.0], "g": [5.0]})
    out = humanlike_distance(gen, human, ("f", "g")).iloc[0]
    assert out["f_percentile"] == 50.0 and out["g_percentile"] == 90.0
    assert out["f_robust_z"] == 0.0
    assert out["g_robust_z"] == pytest.approx(2 / 1.4826)
    assert out["humanlike_distance"] > 0


def test_generated_distance_columns_and_dictionary(generated_features):
    gen = generated_features[0]
    assert gen["humanlike_distance"].between(0, 50).all()
    assert gen["ldlj_percentile"].between(0, 100).all()
    dictionary = dictionary_frame(list(gen.columns))
    assert set(dictionary["column"]) == set(gen.columns)
    assert (dictionary["definition"].str.len() > 10).all()
    assert {"ldlj", "sparc", "powerlaw_beta", "force_cv"} <= set(FEATURE_DICTIONARY)


def _planted_cohort(feature: pd.Series, beta_logit: float, seed: int) -> pd.DataFrame:
    z = standardise(feature.reindex(CHAR_IDS)).to_numpy()
    scores = simulate_scores(SimulationParameters(seed=seed), character_shift=beta_logit * z)
    case = {c.char_id: c.case for c in CHARACTERS}
    ratings = scores.assign(cohort="planted", rater_key=lambda d: "planted/" + d["rater"],
                            case=scores["char_id"].map(case), char_id=char_id_categorical(scores["char_id"]))
    return with_provenance(ratings, Provenance(simulated=True, cohorts=("planted",)))


@pytest.mark.parametrize("beta_logit", [0.35, -0.35])
def test_link_recovers_a_planted_feature_effect(generated_features, beta_logit):
    gen = generated_features[0]
    feature = gen.set_index(gen["char_id"].astype(str))["ldlj"]
    ratings = _planted_cohort(feature, beta_logit, seed=7)
    result = link_features(ratings, gen, names=("ldlj", "duration_s", "force_cv"), draws=300)
    assert result.simulated and result.cohorts == ("planted",)
    row = result.table.loc["ldlj"]
    assert np.sign(row["estimate"]) == np.sign(beta_logit)
    assert row["ci95_low_logit"] < beta_logit < row["ci95_high_logit"]
    assert row["p_fdr"] < 0.05
    assert np.sign(row["spearman_rho"]) == np.sign(beta_logit)
    assert row["spearman_ci95_low"] < row["spearman_rho"] < row["spearman_ci95_high"]


@pytest.mark.slow
def test_link_json_has_the_documented_shape(generated_features):
    from hlstudy.cohorts import load_study
    from hlstudy.paths import ProjectPaths

    study = load_study(ProjectPaths.at(SHIPPED))
    result = link_features(study.ratings, generated_features[0], draws=200)
    payload = json.loads(json.dumps(result.to_dict()))
    assert payload["n_characters"] == 52 and payload["simulated"] is True
    entry = payload["features"]["ldlj"]
    assert set(entry) >= {"estimate", "ci95", "p", "p_fdr", "spearman_rho", "spearman_ci95"}
    assert payload["features"]["powerlaw_beta"]["n_characters"] == 52 - int(
        generated_features[0]["powerlaw_beta"].isna().sum())
    p = result.table["p"].dropna().sort_values()
    fdr = result.table.loc[p.index, "p_fdr"]
    assert (fdr.to_numpy() >= p.to_numpy() - 1e-15).all() and fdr.is_monotonic_increasing
    assert (result.multi["vif"] >= 1).all() and len(result.multi) <= 3


def test_link_features_takes_a_users_own_column_names(generated_features):
    gen = generated_features[0]
    ratings = _planted_cohort(gen.set_index(gen["char_id"].astype(str))["ldlj"], 0.35, seed=7)
    theirs = ratings.rename(columns={"rater_key": "judge", "char_id": "glyph_id", "score": "rating"})
    ours = link_features(ratings, gen, names=("ldlj",), draws=50)
    mine = link_features(theirs, gen, names=("ldlj",), draws=50, score="rating", rater="judge",
                         character="glyph_id")
    pd.testing.assert_frame_equal(ours.table, mine.table)


def test_bootstrap_spearman_point_estimate_matches_scipy():
    rng = np.random.default_rng(3)
    matrix = pd.DataFrame(rng.normal(size=(21, 52)), columns=list(CHAR_IDS))
    feature = pd.Series(rng.normal(size=52), index=list(CHAR_IDS))
    rho, (low, high) = bootstrap_spearman(matrix, feature, draws=400, seed=1)
    assert rho == pytest.approx(spearmanr(feature, matrix.mean())[0], abs=1e-12)
    assert low < rho < high
    assert bootstrap_spearman(matrix, feature, draws=400, seed=1) == (rho, (low, high))


@pytest.mark.slow
def test_cli_features_and_link(dataset_dir, tmp_path, capsys):
    from hlstudy.cli import main

    base = ["--root", str(SHIPPED), "--data-dir", str(dataset_dir)]
    assert main([*base, "features", "--human", "--out", str(tmp_path)]) == 0
    human = pd.read_csv(tmp_path / "features_human.csv")
    assert len(human) == 3142 and list(human.columns[:3]) == ["char_id", "participant", "repetition"]
    dictionary = pd.read_csv(tmp_path / "features_dictionary.csv")
    strokes = pd.read_csv(tmp_path / "features_human_strokes.csv")
    assert set(human.columns) | set(strokes.columns) <= set(dictionary["column"])
    assert dictionary["unit"].notna().all() and dictionary["definition"].notna().all()
    assert not (tmp_path / "features_generated.csv").exists()  # --human writes the human tables only
    capsys.readouterr()
    assert main([*base, "link", "--json", "--draws", "100"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["simulated"] is True and len(payload["features"]) >= 15


# ---------------------------------------------------------------- degenerate input
def _frame(t, x, y, f, char_id="I_Lowercase", participant=1):
    n = len(t)
    return pd.DataFrame({"char_id": char_id_categorical([char_id] * n), "participant": participant,
                         "repetition": 1, "t_s": t, "x_mm": x, "y_mm": y, "force_n": f})


def test_still_strokes_have_no_smoothness_and_leave_the_aggregates(human_features, generated_features):
    traj, strokes = human_features
    still = strokes[strokes["still"]]
    assert len(still) == 71 and (still["path_length_mm"] == 0).sum() == 41
    assert still["ldlj"].isna().all() and still["sparc"].isna().all() and still["powerlaw_beta"].isna().all()
    assert (still["smoothness_reason"] == "still stroke: no movement above the 0.077 mm screen resolution").all()
    assert traj["n_still_strokes"].sum() == 71
    # The dot of an i used to be scored from round-off: SPARC -20.04 instead of -2.04.
    dot = traj[(traj["char_id"] == "I_Lowercase") & (traj["participant"] == 20) & (traj["repetition"] == 3)]
    assert dot["sparc"].iloc[0] == pytest.approx(-2.0399, abs=1e-4)
    gen = generated_features[0].set_index(generated_features[0]["char_id"].astype(str))
    assert gen.loc["I_Lowercase", "ldlj"] == pytest.approx(-7.9446, abs=1e-4)  # -6.93 with the dot's round-off
    assert gen.loc["I_Lowercase", "n_still_strokes"] == 1 and gen.loc["J_Lowercase", "n_still_strokes"] == 1


def test_a_motionless_trajectory_gives_nan_with_a_reason_and_no_percentile(human_features):
    t = np.arange(0, 1.0, 0.025)
    traj, strokes = feature_tables(_frame(t, np.full(t.size, 10.0), np.full(t.size, 5.0), np.full(t.size, 1.2)))
    row = traj.iloc[0]
    assert np.isnan(row["ldlj"]) and np.isnan(row["sparc"]) and np.isnan(row["powerlaw_beta"])
    assert row["smoothness_reason"].startswith("still stroke") and row["n_still_strokes"] == 1
    distance = humanlike_distance(traj.assign(participant=None).drop(columns=["participant", "repetition"]),
                                  human_features[0])
    assert np.isnan(distance["ldlj_percentile"].iloc[0]) and np.isnan(distance["sparc_robust_z"].iloc[0])


def test_a_constant_speed_line_has_no_ldlj():
    t = np.arange(0, 1.0, 0.01)
    traj, strokes = feature_tables(_frame(t, 5 + 20 * t, np.full(t.size, 5.0), np.full(t.size, 1.0)))
    assert np.isnan(traj["ldlj"].iloc[0])  # was +31.9: the log of round-off
    assert strokes["smoothness_reason"].iloc[0] == "constant speed: no jerk to measure"


def test_nan_input_and_a_clock_going_back_are_errors_naming_them():
    from hlstudy.kinematics.derivatives import stroke_kinematics

    t = np.arange(0, 0.5, 0.025)
    with pytest.raises(ValueError, match="column 'x_mm' is NaN"):
        feature_tables(_frame(t, np.where(t > 0.2, np.nan, t), t, np.ones(t.size)))
    with pytest.raises(ValueError, match="the clock goes back at sample 10"):
        stroke_kinematics(np.concatenate([t[:10], t[:10]]), np.arange(20.0), np.zeros(20), np.ones(20))
    # A generated file's clock is taken as it is: going back inside a stroke names the trajectory.
    generated = _frame(np.r_[t[:10], t[:10]], np.arange(20.0), np.zeros(20), np.ones(20)).drop(
        columns=["participant", "repetition"]).assign(contact=True)
    with pytest.raises(ValueError, match=r"goes back at sample 10 of trajectory char_id=I_Lowercase \(a reset\)"):
        feature_tables(generated)


def test_a_generated_file_whose_clock_resets_is_refused(tmp_path, dataset_dir):
    from hlstudy.data.generated import read_generated_file
    from hlstudy.errors import InputFileError

    lines = (dataset_dir / "generated" / "RL_A_Uppercase.csv").read_text().splitlines()
    header, rows = lines[0], lines[1:]
    cut = len(rows) // 2
    reset = [",".join(r.split(",")[:4] + [f"{float(r.split(',')[4]) - float(rows[cut].split(',')[4]):.3f}"]
                      + r.split(",")[5:]) for r in rows[cut:]]
    path = tmp_path / "RL_A_Uppercase.csv"
    path.write_text("\n".join([header, *rows[:cut], *reset]) + "\n")
    with pytest.raises(InputFileError, match=f"row {cut + 1}, column 'Time \\(s\\)': the clock does not increase"):
        read_generated_file(path)


def test_the_dictionary_has_units_of_derived_columns_and_stroke_wording(generated_features):
    gen, strokes = generated_features
    dictionary = dictionary_frame(list(gen.columns), list(strokes.columns)).set_index(["table", "column"])
    assert dictionary.loc[("trajectory", "ldlj_percentile"), "unit"] == "%"
    assert dictionary.loc[("trajectory", "ldlj_robust_z"), "unit"] == "-"
    assert dictionary.loc[("trajectory", "duration_s"), "unit"] == "s"
    stroke_rows = dictionary.xs("stroke", level="table")
    assert set(strokes.columns) <= set(stroke_rows.index)
    assert "stroke" in stroke_rows.loc["ldlj", "definition"] and "weighted" not in stroke_rows.loc["ldlj", "definition"]
