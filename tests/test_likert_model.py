"""The cumulative link mixed model of the Likert answers against ordinal::clmm
(tests/R/likert.R -> likert.json): Laplace and adaptive Gauss-Hermite, per table and all items."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import hlstudy as hl
from conftest import shipped_root
from hlstudy.analyses.likert import likert_summary, predicted_shares, reference_item
from hlstudy.models import ModelError

SHIPPED = shipped_root()  # the session's scratch project: only what the repository ships

R = Path(__file__).resolve().parent / "R"
REFERENCE = json.loads((R / "likert.json").read_text())
DATA = pd.read_csv(R / "data_likert.csv")
TABLES = {"III": DATA["table"] == "influencing_factors", "IV": DATA["table"] == "collaboration",
          "all": DATA["table"].notna()}


@pytest.mark.parametrize("method,nagq", [("laplace", 1), ("agq", 10)])
@pytest.mark.parametrize("table", ["III", "IV", "all"])
def test_agrees_with_clmm(table, method, nagq):
    model = hl.likert_model(DATA[TABLES[table]], nagq=nagq)
    ref = REFERENCE[table][method]
    assert list(model.thresholds.index) == list(ref["thresholds"])
    assert list(model.fixed.index) == list(ref["items"])
    for frame, values in ((model.thresholds, ref["thresholds"]), (model.fixed, ref["items"])):
        for name, r in values.items():
            assert frame.loc[name, "estimate"] == pytest.approx(r["estimate"], abs=1e-3)
            assert frame.loc[name, "se"] == pytest.approx(r["se"], rel=1e-2)
    assert likert_summary(model)["sd_rater"] == pytest.approx(ref["sd_rater"], rel=1e-2)
    assert model.loglik == pytest.approx(ref["loglik"], abs=1e-3)


def test_the_shipped_questionnaire_gives_the_reference_fit_and_its_shares():
    questionnaire = hl.load_questionnaires()
    model = hl.likert_model(questionnaire)
    ref = REFERENCE["all"]["laplace"]
    assert reference_item(model) == "q_position" and model.to_dict()["simulated"] is True
    assert model.fixed.loc["itemq_trust", "estimate"] == pytest.approx(ref["items"]["itemq_trust"]["estimate"],
                                                                      abs=1e-3)
    shares = predicted_shares(model)
    assert shares.sum(axis=1).to_numpy() == pytest.approx(np.ones(8))
    observed = pd.crosstab(questionnaire["item"], questionnaire["answer"], normalize="index")
    observed.columns = [f"{c:g}" for c in observed.columns]
    assert np.abs(shares.loc[observed.index, observed.columns].to_numpy() - observed.to_numpy()).max() < 0.2


def test_missing_answers_are_left_out_with_a_note_and_bad_ones_refused():
    data = DATA[TABLES["III"]].copy()
    data.loc[data.index[:3], "answer"] = np.nan
    model = hl.likert_model(data)
    assert model.notes() == ["3 observations with a missing value in a column the formula uses were left out "
                             "(R's na.omit)"] and model.nobs == 81
    data = data.astype({"answer": object})
    data.loc[data.index[5], "answer"] = "often"
    with pytest.raises(ModelError, match=r"answer 'often' \(row 6, column 'answer'\) is not a number"):
        hl.likert_model(data)
    with pytest.raises(ModelError, match="at least two items"):
        hl.likert_model(DATA[DATA["item"] == "q_force"])


def test_the_item_order_sets_the_reference():
    data = DATA[TABLES["III"]]
    model = hl.likert_model(data, items=["q_speed", "q_position", "q_sequence", "q_force"])
    first = hl.likert_model(data)
    assert reference_item(model) == "q_speed"
    assert model.fixed.loc["itemq_position", "estimate"] == pytest.approx(
        -first.fixed.loc["itemq_speed", "estimate"], abs=1e-3)


def test_likert_cli_json(capsys):
    from hlstudy.cli import main

    assert main(["--root", str(SHIPPED), "likert", "--table", "III", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    ref = REFERENCE["III"]["laplace"]
    assert set(payload) >= {"thresholds", "items", "sd_rater", "loglik"}
    assert list(payload["thresholds"]) == ["1|2", "2|3", "3|4", "4|5"]
    assert payload["items"]["itemq_speed"]["estimate"] == pytest.approx(ref["items"]["itemq_speed"]["estimate"],
                                                                        abs=1e-3)
    assert payload["loglik"] == pytest.approx(ref["loglik"], abs=1e-3) and payload["simulated"] is True
    assert main(["--root", str(SHIPPED), "likert", "--nagq", "10"]) == 0
    assert "adaptive Gauss-Hermite quadrature approximation with 10 quadrature points" in capsys.readouterr().out


def test_tables_iii_and_iv_carry_the_model_contrasts():
    from hlstudy.analyses.describe import questionnaire_summary
    from hlstudy.cohorts import load_study
    from hlstudy.paths import ProjectPaths
    from hlstudy.products.ratings import describe_tables

    study = load_study(ProjectPaths.at(SHIPPED))
    tables = {t.name: t for t in describe_tables(study.ratings, questionnaire_summary(study, models=True))}
    table = tables["questionnaire_table_III"]
    speed = table.values.set_index("item").loc["Speed of motion"]
    assert speed["clmm_log_odds"] == pytest.approx(REFERENCE["III"]["laplace"]["items"]["itemq_speed"]["estimate"],
                                                   abs=1e-3)
    assert np.isnan(table.values.set_index("item").loc["Geometric positioning", "clmm_log_odds"])
    assert "vs Geometric positioning (log odds)" in table.display.columns
    assert "reference" in table.display.iloc[:, -2].tolist() and "clmm" in " ".join(table.notes)
