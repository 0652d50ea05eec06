"""The report's results section: the APA paragraph's numbers parsed back and compared with the
tables they come from; APA's number rules; the R calls; the bootstrap comparison."""

import json
import re
from pathlib import Path

import pandas as pd
import pytest

import hlstudy as hl
from conftest import shipped_root
from hlstudy.analyses.apa import apa_number, apa_p
from hlstudy.analyses.random_structure import choose_random_structure
from hlstudy.outputs import OutputFolder
from hlstudy.products.results_section import write_results_section

SHIPPED = shipped_root()


@pytest.fixture(scope="module")
def section(tmp_path_factory):
    ratings = hl.load_ratings(project=SHIPPED)
    folder = tmp_path_factory.mktemp("results")
    structure = choose_random_structure(ratings)
    model = hl.fit_rating_model(ratings, slopes=structure.chosen == "maximal")
    return write_results_section(ratings, model, structure, OutputFolder(folder)), folder


def _number(text: str) -> float:
    return float(text if not text.startswith((".", "-.")) else text.replace(".", "0.", 1))


@pytest.mark.slow
def test_every_number_of_the_paragraph_is_in_its_table(section):
    result, folder = section
    text = result.paragraph
    fixed = hl.lmer("score ~ case + (1 | rater) + (1 | character)",
                    hl.load_ratings(project=SHIPPED).rename(columns={"rater_key": "rater_id"})
                    .drop(columns="rater").rename(columns={"rater_id": "rater", "char_id": "character"})).fixed
    case = fixed.loc["caseUppercase"]
    b, se, df, t = re.search(r"b = (-?[\d.]+), SE = ([\d.]+), t\(([\d.]+)\) = (-?[\d.]+)", text).groups()
    assert (float(b), float(se), float(df), float(t)) == (round(case["estimate"], 2), round(case["se"], 2),
                                                          round(case["df"], 1), round(case["t"], 2))
    f_tests = pd.read_csv(folder / "model_f_tests.csv").set_index("term")
    num, den, f, p = re.search(r"F\((\d+), ([\d.]+)\) = ([\d.]+), p = (\.\d+)", text).groups()
    row = f_tests.loc["case"]
    assert (int(num), float(den), float(f)) == (row["num_df"], round(row["den_df"], 1), round(row["F"], 2))
    assert apa_p(row["p"]) == f"p = {p}"
    means = pd.read_csv(folder / "model_marginal_means.csv").set_index("case_or_contrast")
    for case_name, m, se_m, lo, hi in re.findall(r"(\w+case) M = ([\d.]+), SE = ([\d.]+), 95% CI \[([\d.]+), "
                                                 r"([\d.]+)\]", text):
        row = means.loc[case_name]
        assert (float(m), float(se_m), float(lo), float(hi)) == (
            round(row["emmean"], 2), round(row["se"], 2), round(row["ci_low"], 2), round(row["ci_high"], 2))
    icc = pd.read_csv(folder / "model_icc.csv").set_index("Type")
    value, lo, hi = re.search(r"ICC\(2,1\) = (\.\d+), 95% CI \[(\.\d+), (\.\d+)\]", text).groups()
    assert (_number(value), _number(lo), _number(hi)) == (
        round(icc.loc["ICC2", "ICC"], 3), round(icc.loc["ICC2", "ci95_low"], 3), round(icc.loc["ICC2", "ci95_high"], 3))
    payload = json.loads((folder / "model_results.json").read_text())
    r2m = re.search(r"R²m = (\.\d+)", text).group(1)
    assert _number(r2m) == round(payload["r2"]["marginal"], 3)
    assert text.startswith("SIMULATED DATA") and payload["simulated"] is True


def test_the_section_writes_its_tables_and_the_diagnostics_figure(section):
    result, folder = section
    names = {p.name for p in result.written}
    assert {"model_f_tests.csv", "model_marginal_means.csv", "model_icc.csv", "model_diagnostics.pdf",
            "model_diagnostics.png", "model_results.json"} <= names
    assert len(pd.read_csv(folder / "model_icc.csv")) == 6
    assert "SIMULATED" in (folder / "model_icc.md").read_text()
    assert all("<-" not in call for call in result.calls) and result.calls[0].startswith("m0 = lmerTest::lmer(")


@pytest.mark.parametrize("p, text", [(0.4712, "p = .47"), (0.0496, "p = .050"), (0.0042, "p = .004"),
                                     (0.0009, "p < .001"), (0.1, "p = .10"), (1.0, "p = 1.00")])
def test_apa_p_values(p, text):
    assert apa_p(p) == text


def test_apa_drops_the_leading_zero_only_where_a_value_cannot_exceed_one():
    assert apa_number(0.036, 3, bounded=True) == ".036" and apa_number(0.036, 3) == "0.036"
    assert apa_number(-0.25, bounded=True) == "-.25" and apa_number(12.5, bounded=True) == "12.50"


def test_compare_by_parametric_bootstrap_is_seeded_and_bounded():
    data = pd.read_csv("tests/R/lme4_data/sleepstudy.csv")
    small = hl.lmer("Reaction ~ Days + (1 | Subject)", data)
    large = hl.lmer("Reaction ~ Days + (Days || Subject)", data)
    first = hl.compare(small, large, method="bootstrap", n_boot=19, seed=3).table
    again = hl.compare(small, large, method="bootstrap", n_boot=19, seed=3).table
    assert first["p_boot"].iloc[1] == again["p_boot"].iloc[1] == pytest.approx(1 / 20)   # LR 42: never reached
    with pytest.raises(hl.models.ModelError, match="two fits"):
        hl.compare(small, large, small, method="bootstrap")


@pytest.mark.slow
def test_with_several_cohorts_the_model_step_reports_one_model_throughout(tmp_path):
    """Two cohorts: the headline table, the random-structure comparison (both structures), the F
    tests, marginal means, R², the paragraph and the R calls all have (1 | character:cohort)."""
    from hlstudy.products.model import write_study_models

    ratings = pd.read_csv(Path(__file__).parent / "R" / "data_two_cohorts.csv").rename(
        columns={"rater": "rater_key", "character": "char_id"})
    ratings["score"] = ratings["score"].clip(0, 100)   # a slider's range: the bounded models run too
    models = write_study_models(ratings, OutputFolder(tmp_path))
    formula = "score ~ case + cohort + (1 | rater) + (1 | character) + (1 | character:cohort)"
    assert models.payload["formula"] == formula
    results = json.loads((tmp_path / "model_results.json").read_text())
    assert results["model"] == formula
    structure = json.loads((tmp_path / "model_random_structure.json").read_text())
    assert all("(1 | character:cohort)" in m["formula"] for m in structure["models"].values())
    fitting = [call for call in results["r_calls"] if "lmer(" in call or "glmmTMB(" in call]
    assert len(fitting) == 4 and all("(1 | character:cohort)" in call for call in fitting)
    assert "character:cohort" in (tmp_path / "model_fixed_effects.md").read_text()
    # the cohort test with the term has the character-level df, not the residual's
    fixed = pd.read_csv(tmp_path / "model_fixed_effects.csv").set_index("term")
    assert fixed.loc["cohortlab-b", "df"] < 200
    assert set(results["f_tests"]) == {"case", "cohort"}
    bounded = json.loads((tmp_path / "model_ordered_beta.json").read_text())
    assert bounded["formula"] == formula


def test_every_r_call_the_report_prints_runs_in_r():
    """tests/R/report_calls.R ran the printed calls in R (lmerTest, glmmTMB 1.1.5, emmeans,
    performance, psych) on the cohort of tests/R/data_ordbeta.csv.  Issue 38: glmmTMB 1.1 failed
    on the printed ordered beta call ("negative log-likelihood is NaN at starting parameter
    values"); the call now gives the start that glmmTMB needs, and both fits agree."""
    import importlib.util

    here = Path(__file__).parent / "R"
    spec = importlib.util.spec_from_file_location("make_report_calls", here / "make_report_calls.py")
    maker = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(maker)
    report_calls = maker.report_calls
    recorded = json.loads((here / "report_calls.json").read_text())
    assert [r["call"] for r in recorded["results"]] == report_calls()  # R ran what the report prints now
    assert [r["outcome"] for r in recorded["results"]] == ["ok"] * len(report_calls())
    glmmtmb = next(r for r in recorded["results"] if r["call"].startswith("glmmTMB::"))
    data = pd.read_csv(here / "data_ordbeta.csv")
    fit = hl.ordbeta("score ~ case + (1 | rater) + (1 | character)", data)
    assert fit.loglik == pytest.approx(glmmtmb["loglik"], rel=1e-8)
