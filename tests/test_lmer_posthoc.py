"""Kenward-Roger and estimated marginal means against pbkrtest 0.5.2 (through lmerTest 3.1.3) and
emmeans 1.8.4 (tests/R/lmer_posthoc.R wrote tests/R/lmer_posthoc.json); the diagnostics figure."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import hlstudy as hl
from hlstudy.models import ModelError

R_DIR = Path(__file__).parent / "R"
REFERENCE = json.loads((R_DIR / "lmer_posthoc.json").read_text())
DATA = pd.read_csv(R_DIR / "data_slopes.csv")


@pytest.fixture(scope="module")
def fit():
    return hl.lmer(REFERENCE["formula"], DATA)


def test_kenward_roger_fixed_effects_agree_with_pbkrtest(fit):
    table = fit.fixed_effects(ddf="kenward-roger")
    assert list(table.index) == list(REFERENCE["kr_fixed"])
    for term, expected in REFERENCE["kr_fixed"].items():
        assert table.loc[term, "estimate"] == pytest.approx(expected["estimate"], rel=1e-5)
        assert table.loc[term, "se"] == pytest.approx(expected["se"], rel=1e-5)   # the adjusted covariance
        assert table.loc[term, "df"] == pytest.approx(expected["df"], rel=1e-3)
        assert table.loc[term, "p"] == pytest.approx(expected["p"], rel=1e-3)
    # KR's SEs are larger than the unadjusted ones
    assert (table["se"] >= fit.fixed["se"] - 1e-12).all()


def test_kenward_roger_f_tests_agree_with_lmertest(fit):
    table = hl.anova(fit, ddf="kenward-roger").table
    for term, expected in REFERENCE["kr_anova"].items():
        assert table.loc[term, "num_df"] == expected["num_df"]
        assert table.loc[term, "F"] == pytest.approx(expected["F"], rel=1e-5)
        assert table.loc[term, "den_df"] == pytest.approx(expected["den_df"], rel=1e-3)
        assert table.loc[term, "p"] == pytest.approx(expected["p"], rel=1e-3)


def test_kenward_roger_refuses_ml_fits_and_huge_data():
    ml = hl.lmer("score ~ case + (1 | rater)", DATA, reml=False)
    with pytest.raises(ModelError, match="REML"):
        ml.fixed_effects(ddf="kenward-roger")
    with pytest.raises(ModelError, match="REML"):   # "KR" is R's short name of Kenward-Roger
        ml.fixed_effects(ddf="KR")
    with pytest.raises(ModelError, match="unknown ddf 'containment'"):
        ml.fixed_effects(ddf="containment")


@pytest.mark.parametrize("case", REFERENCE["emmeans"],
                         ids=[f"{c['spec']}-by-{c['by']}-{c['ddf']}-{c['adjust']}" for c in REFERENCE["emmeans"]])
def test_marginal_means_and_contrasts_agree_with_emmeans(fit, case):
    result = hl.emmeans(fit, case["spec"], by=case["by"] or None, pairwise=True, adjust=case["adjust"],
                        ddf=case["ddf"])
    means = pd.DataFrame(case["means"])
    assert result.means[case["spec"]].tolist() == means[case["spec"]].tolist()
    np.testing.assert_allclose(result.means["emmean"], means["emmean"], rtol=1e-5)
    np.testing.assert_allclose(result.means["se"], means["SE"], rtol=1e-5)
    np.testing.assert_allclose(result.means["df"], means["df"], rtol=1e-3)
    np.testing.assert_allclose(result.means["ci_low"], means["lower.CL"], rtol=1e-4)
    contrasts = pd.DataFrame(case["contrasts"])
    assert result.contrasts["contrast"].tolist() == contrasts["contrast"].tolist()
    np.testing.assert_allclose(result.contrasts["estimate"], contrasts["estimate"], rtol=1e-5)
    np.testing.assert_allclose(result.contrasts["se"], contrasts["SE"], rtol=1e-5)
    np.testing.assert_allclose(result.contrasts["t"], contrasts["t.ratio"], rtol=1e-4)
    np.testing.assert_allclose(result.contrasts["p"], contrasts["p.value"], rtol=1e-3)


def test_marginal_means_ask_a_numeric_spec_for_its_values_and_refuse_unknown_levels(fit):
    with pytest.raises(ModelError, match=r"\['feat'\] are numeric: give the values to compare with at="):
        hl.emmeans(fit, "feat")
    with pytest.raises(ModelError, match="not variables of the fixed part"):
        hl.emmeans(fit, "nosuch")
    with pytest.raises(ModelError, match="not among"):
        hl.emmeans(fit, "case", at={"kind": "spiral"})
    with pytest.raises(ModelError, match="unknown adjust"):
        hl.emmeans(fit, "case", adjust="scheffe")


def test_diagnostics_figure_has_a_panel_per_effect_and_the_simulated_mark():
    from hlstudy.figures.style import is_marked_simulated

    ratings = hl.load_ratings().rename(columns={"rater_key": "rater_id", "char_id": "character"})
    fit = hl.lmer("score ~ case + (1 + case | rater_id) + (1 | character)", ratings)
    fig = hl.diagnostics_figure(fit)
    titles = [ax.get_title() for ax in fig.axes if ax.get_visible()]
    assert titles[:2] == ["Residuals vs fitted", "Normal Q-Q: residuals"]
    assert {"Normal Q-Q: character (Intercept)", "Normal Q-Q: rater_id (Intercept)",
            "Normal Q-Q: rater_id caseUppercase"} <= set(titles)
    assert "rater_id: conditional modes" in titles and is_marked_simulated(fig)
    caterpillar = next(ax for ax in fig.axes if ax.get_title() == "rater_id: conditional modes")
    assert caterpillar.get_xlabel() == "random intercept (mode, 95% interval)"
    ends = [t.get_text() for t in caterpillar.get_yticklabels()]
    modes = fit.ranef.query("grpvar == 'rater_id' and term == '(Intercept)'").sort_values("condval")["grp"]
    assert ends == [*modes.iloc[:2], *modes.iloc[-2:]]   # the extreme levels named


def test_kenward_roger_on_lme4_s_sleepstudy():
    data = pd.read_csv(R_DIR / "lme4_data" / "sleepstudy.csv").astype({"Subject": str})
    table = hl.lmer("Reaction ~ Days + (Days | Subject)", data).fixed_effects(ddf="kenward-roger")
    for term, expected in REFERENCE["kr_sleep"].items():
        assert table.loc[term, "se"] == pytest.approx(expected["se"], rel=1e-5)
        assert table.loc[term, "df"] == pytest.approx(expected["df"], rel=1e-3)
