"""The forced-choice analysis (hlstudy.analyses.forced_choice): shares with Wilson intervals, per-rater
d' and criterion with the log-linear correction, the glmer of the source, and clear errors."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from hlstudy.analyses.forced_choice import (
    analyse_forced_choice,
    check_answers,
    judged_human_shares,
    signal_detection,
    wilson_interval,
)
from hlstudy.models.design import ModelError


def _design(n_raters: int = 60, n_each: int = 20, log_odds_ratio: float = -0.8, seed: int = 5) -> pd.DataFrame:
    """Seeded answers: rater and stimulus intercepts, robot drawings judged human less often."""
    rng = np.random.default_rng(seed)
    stimuli = [(f"{s}{k:02d}", s) for s in ("human", "robot") for k in range(n_each)]
    rater_effect, stimulus_effect = rng.normal(0, 0.6, n_raters), rng.normal(0, 0.4, len(stimuli))
    rows = []
    for r in range(n_raters):
        for j, (stimulus, source) in enumerate(stimuli):
            eta = 0.6 + log_odds_ratio * (source == "robot") + rater_effect[r] + stimulus_effect[j]
            rows.append((f"R{r:03d}", stimulus, f"char{j % 10}", source, int(rng.random() < 1 / (1 + np.exp(-eta)))))
    return pd.DataFrame(rows, columns=["rater", "stimulus", "char_id", "source", "answer"])


def test_wilson_intervals_are_r_s_prop_test_without_continuity_correction():
    # R: prop.test(8, 10, correct = FALSE)$conf.int -> 0.4901625 0.9433178
    #    prop.test(0, 12, correct = FALSE)$conf.int -> 0 0.2424940
    low, high = wilson_interval(np.array([8, 0]), np.array([10, 12]))
    np.testing.assert_allclose(low, [0.4901625, 0.0], atol=1e-7)
    np.testing.assert_allclose(high, [0.9433178, 0.2424940], atol=1e-7)


def test_d_prime_and_criterion_with_the_log_linear_correction_by_hand():
    # rater a: 10 of 10 human drawings judged human, 3 of 10 robot ones: H = 10.5/11, F = 3.5/11
    d = pd.DataFrame({"rater": "a", "stimulus": [f"s{i}" for i in range(20)], "char_id": "A_Uppercase",
                      "source": ["human"] * 10 + ["robot"] * 10, "answer": [1] * 10 + [1, 1, 1] + [0] * 7})
    row = signal_detection(d).iloc[0]
    h, f = 10.5 / 11, 3.5 / 11
    assert (row.hits, row.false_alarms) == (10, 3)
    assert row.hit_rate == pytest.approx(h) and row.false_alarm_rate == pytest.approx(f)
    assert row.d_prime == pytest.approx(stats.norm.ppf(h) - stats.norm.ppf(f))
    assert row.criterion == pytest.approx(-(stats.norm.ppf(h) + stats.norm.ppf(f)) / 2)
    assert np.isfinite(row.d_prime)   # a hit rate of 1 stays finite


def test_the_model_recovers_the_robot_drawings_odds_ratio():
    result = analyse_forced_choice(_design())
    row = result.model.fixed.loc["sourcerobot"]
    assert abs(row.estimate - (-0.8)) < 2.5 * row.se
    assert result.odds_ratio == pytest.approx(np.exp(row.estimate))
    assert result.ci_low == pytest.approx(np.exp(row.ci_low)) and result.ci_high == pytest.approx(np.exp(row.ci_high))
    assert result.raters["d_prime"].mean() > 0   # the human drawings are judged human more often
    shares = result.shares.groupby("source")["share"].mean()
    assert shares["human"] > shares["robot"]
    assert "odds ratio robot / human" in repr(result)


def test_shares_count_every_answer_once():
    d = _design(n_raters=10)
    shares = judged_human_shares(d)
    assert shares["n"].sum() == len(d) and shares["judged_human"].sum() == d["answer"].sum()
    assert ((shares["ci_low"] <= shares["share"]) & (shares["share"] <= shares["ci_high"])).all()


def test_answers_in_words_are_read_and_a_bad_value_is_named():
    d = _design(n_raters=3)
    words = d.assign(answer=np.where(d["answer"] == 1, "Human", "robot"), source=d["source"].str.upper())
    assert check_answers(words)["answer"].tolist() == d["answer"].tolist()
    with pytest.raises(ModelError, match=r"answer 'maybe' \(row 2, column 'answer'\)"):
        check_answers(d.assign(answer=["0", "maybe"] + ["1"] * (len(d) - 2)))
    with pytest.raises(ModelError, match=r"source 'cyborg' \(row 1, column 'source'\)"):
        check_answers(d.assign(source=["cyborg"] + ["human"] * (len(d) - 1)))
    with pytest.raises(ModelError, match="missing: stimulus"):
        check_answers(d.drop(columns="stimulus"))
    with pytest.raises(ModelError, match="d' needs both"):
        signal_detection(d[d["source"] == "human"])


def test_the_figure_shows_every_character_and_rater_readably():
    from figure_checks import assert_readable

    import hlstudy as hl
    from hlstudy.characters import CHAR_IDS

    d = _design(n_raters=15)
    d["char_id"] = [CHAR_IDS[int(s[-2:]) % 52] for s in d["stimulus"]]
    result = hl.analyse_forced_choice(d)
    fig = hl.forced_choice_figure(result, simulated=True)
    shares_ax, raters_ax = fig.axes
    assert len(shares_ax.get_xticklabels()) == d["char_id"].nunique()
    assert shares_ax.get_ylim() == (0.0, 1.0)
    assert raters_ax.get_title() == "15 raters" and len(raters_ax.collections[0].get_offsets()) == 15
    assert [t.get_text() for t in shares_ax.get_legend().get_texts()] == ["human demonstrations",
                                                                        "robot drawing (GMM+GMR)"]
    assert any("SIMULATED" in t.get_text() for t in fig.texts)
    assert_readable(fig)


def test_shares_of_none_and_all_have_their_bound_at_the_share_and_draw(tmp_path):
    """Three raters who all judge one character's robot drawing human (a share of 1) and another's
    robot (0): the interval's bound is the share itself, never beyond it by a rounding error, and
    the figure draws them (matplotlib refuses a negative error bar)."""
    import hlstudy as hl

    d = _design(n_raters=3, n_each=4)
    d["char_id"] = d["stimulus"].str[-2:].map({"00": "A_Uppercase", "01": "B_Uppercase", "02": "C_Uppercase",
                                               "03": "D_Uppercase"})
    d.loc[d["stimulus"] == "robot00", "answer"] = 1
    d.loc[d["stimulus"] == "robot01", "answer"] = 0
    shares = judged_human_shares(d).set_index(["char_id", "source"])
    assert shares.loc[("A_Uppercase", "robot"), ["share", "ci_high"]].tolist() == [1.0, 1.0]
    assert shares.loc[("B_Uppercase", "robot"), ["share", "ci_low"]].tolist() == [0.0, 0.0]
    assert (shares["ci_low"] <= shares["share"]).all() and (shares["share"] <= shares["ci_high"]).all()
    hl.forced_choice_figure(hl.analyse_forced_choice(d)).savefig(tmp_path / "fc.png")


def test_the_link_finds_the_feature_that_makes_robot_drawings_look_human():
    from hlstudy.analyses.forced_choice import link_judged_human
    from hlstudy.characters import CHAR_IDS

    rng = np.random.default_rng(8)
    smooth = rng.normal(0, 1, 52)                     # drives the answers
    noise = rng.normal(0, 1, 52)                      # does not
    patchy = np.where(np.arange(52) % 4 == 0, np.nan, rng.normal(0, 1, 52))   # NaN for 13 characters
    features = pd.DataFrame({"char_id": CHAR_IDS, "ldlj": smooth, "sparc": noise, "powerlaw_beta": patchy})
    rater_effect = rng.normal(0, 0.5, 40)
    rows = [(f"R{r}", f"robot-{c}", c, "robot",
             int(rng.random() < 1 / (1 + np.exp(-(0.2 + 0.8 * smooth[j] + rater_effect[r])))))
            for r in range(40) for j, c in enumerate(CHAR_IDS)]
    answers = pd.DataFrame(rows, columns=["rater", "stimulus", "char_id", "source", "answer"])
    table = link_judged_human(answers, features, ["ldlj", "sparc", "powerlaw_beta", "not_a_feature"]).set_index(
        "feature")
    assert list(table.index) == ["ldlj", "sparc", "powerlaw_beta"]
    assert abs(table.loc["ldlj", "estimate"] - 0.8) < 2.5 * table.loc["ldlj", "se"]
    assert table.loc["ldlj", "p_fdr"] < 1e-6 and table.loc["sparc", "p_fdr"] > 0.01
    assert table.loc["ldlj", "spearman_rho"] > 0.5
    assert table.loc["powerlaw_beta", "n_characters"] == 39
    assert (table["p_fdr"] >= table["p"] - 1e-15).all()
    assert table.loc["ldlj", "odds_ratio"] == pytest.approx(np.exp(table.loc["ldlj", "estimate"]))


def test_the_shipped_cohorts_analysis_is_lme4s_glmmtmbs_and_rs():
    """tests/R/forced_choice.R: the same model by lme4 1.1 and glmmTMB on the shipped simulated
    forced-choice cohort, prop.test's intervals and d' written out with qnorm."""
    import json
    from pathlib import Path

    import hlstudy as hl

    ref = json.loads((Path(__file__).parent / "R" / "forced_choice.json").read_text())
    result = hl.analyse_forced_choice(hl.load_forced_choice())
    fixed = result.model.fixed
    for term in ("(Intercept)", "sourcerobot"):
        for source in ("lme4", "glmmTMB"):
            theirs = ref[source]["fixed"][term]
            assert abs(fixed.loc[term, "estimate"] - theirs["estimate"]) < 2e-5 * theirs["se"], (source, term)
        # glmmTMB's SEs come from an exact Hessian; lme4's from finite differences of its PIRLS deviance
        assert fixed.loc[term, "se"] == pytest.approx(ref["glmmTMB"]["fixed"][term]["se"], rel=5e-6)
        assert fixed.loc[term, "se"] == pytest.approx(ref["lme4"]["fixed"][term]["se"], rel=5e-5)
    assert result.model.loglik == pytest.approx(ref["glmmTMB"]["loglik"], abs=1e-8)
    assert result.model.loglik == pytest.approx(ref["lme4"]["loglik"], abs=1e-8)
    sds = result.model.varcorr.set_index("grp")["sdcor"]
    for group in ("rater", "stimulus"):
        assert sds[group] == pytest.approx(ref["glmmTMB"]["sd"][f"{group}.(Intercept)"], rel=1e-5)
    for key in ("odds_ratio", "ci_low", "ci_high"):
        assert getattr(result, key) == pytest.approx(ref["odds_ratio"]["estimate" if key == "odds_ratio" else key],
                                                     rel=2e-5)
    shares = result.shares.set_index(["char_id", "source"])
    for row in ref["wilson"]:
        mine = shares.loc[(row["char_id"], row["source"])]
        assert (mine["judged_human"], mine["n"]) == (row["judged_human"], row["n"])
        np.testing.assert_allclose([mine["ci_low"], mine["ci_high"]], row["ci"], atol=1e-12)
    raters = result.raters.set_index("rater")
    for row in ref["sdt"]:
        assert raters.loc[row["rater"], "d_prime"] == pytest.approx(row["d_prime"], abs=1e-12)
        assert raters.loc[row["rater"], "criterion"] == pytest.approx(row["criterion"], abs=1e-12)
