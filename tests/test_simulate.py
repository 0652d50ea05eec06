import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from conftest import shipped_root
from hlstudy.analyses.describe import describe_questionnaire, describe_ratings
from hlstudy.cli import main
from hlstudy.cohorts import load_study
from hlstudy.cohorts.simulate import (
    CALIBRATION_TARGETS,
    PAPER_LIKERT,
    SimulationParameters,
    expected_statistics,
    likert_latent,
    simulate_scores,
    write_simulated_cohort,
)
from hlstudy.paths import ProjectPaths

SHIPPED = shipped_root()  # the session's scratch project: only what the repository ships

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def committed():
    return load_study(ProjectPaths.at(SHIPPED), ["simulated-paper"])


def test_committed_cohort_is_the_simulators_output(tmp_path):
    paths = ProjectPaths.at(tmp_path)
    write_simulated_cohort(paths)
    written = sorted(p.name for p in (tmp_path / "ratings" / "simulated-paper").iterdir())
    assert written == ["cohort.toml", "provenance.json", "questionnaire.csv", "ratings.csv"]
    for name in written:
        rel = f"ratings/simulated-paper/{name}"
        assert (tmp_path / rel).read_bytes() == (REPO / rel).read_bytes(), rel


def test_calibration_of_the_committed_cohort(committed):
    assert committed.simulated
    d = describe_ratings(committed.ratings).to_dict()
    assert d["n"] == 1092 and d["n_raters"] == 21
    assert abs(d["mean"] - 71.50) < 2
    assert abs(d["sd"] - 22.56) < 2
    assert abs(100 * d["share_above_50"] - 81.2) < 3
    means = {c: v["mean"] for c, v in d["by_character"].items()}
    assert abs(min(means.values()) - 57.43) < 3 and abs(max(means.values()) - 83.95) < 3
    assert abs(d["by_case"]["Uppercase"]["mean"] - d["by_case"]["Lowercase"]["mean"] - 1.0) < 2
    ranked = sorted(means, key=means.get)
    assert {"O_Lowercase", "S_Uppercase"} <= set(ranked[-3:])
    assert {"F_Uppercase", "J_Lowercase"} <= set(ranked[:3])


def test_likert_means_and_sds_near_the_paper(committed):
    q = describe_questionnaire(committed.likert, committed.codebook)
    for label, _table, mean, sd in PAPER_LIKERT.values():
        assert abs(q["items"][label]["mean"] - mean) < 0.1, label
        assert abs(q["items"][label]["sd"] - sd) < 0.15, label


def test_defaults_are_a_minimum_of_the_calibration_misfit():
    base = SimulationParameters()

    def misfit(p):
        got = expected_statistics(p, n_seeds=40)
        return sum(((got[k] - t) / w) ** 2 for k, (t, w) in CALIBRATION_TARGETS.items())

    at_default = misfit(base)
    for name in ("mu", "sd_rater", "sd_character", "sd_residual"):
        for factor in (0.9, 1.1):
            assert misfit(replace(base, **{name: getattr(base, name) * factor})) > at_default, name


def test_latent_thresholds_give_the_target_moments():
    from scipy import stats

    for _, _, mean, sd in PAPER_LIKERT.values():
        loc, scale = likert_latent(mean, sd)
        cdf = stats.norm.cdf((np.array([1.5, 2.5, 3.5, 4.5]) - loc) / scale)
        p = np.diff(np.concatenate([[0], cdf, [1]]))
        k = np.arange(1, 6)
        assert p @ k == pytest.approx(mean, abs=1e-6)
        assert np.sqrt(p @ (k - p @ k) ** 2) == pytest.approx(sd, abs=1e-6)


def test_seeded_and_reproducible():
    a = simulate_scores(SimulationParameters(seed=5))
    b = simulate_scores(SimulationParameters(seed=5))
    c = simulate_scores(SimulationParameters(seed=6))
    assert a.equals(b) and not a.equals(c)
    assert sorted(a.groupby("rater")["trial"].apply(sorted).iloc[0]) == list(range(1, 53))


def test_describe_json_is_marked_simulated(capsys):
    assert main(["--root", str(SHIPPED), "ratings", "describe", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["simulated"] is True
    assert payload["n"] == 1092
    assert list(payload["by_character"])[:2] == ["A_Uppercase", "A_Lowercase"]
    assert set(payload["by_case"]["Uppercase"]) == {"mean", "sd", "n"}
    assert payload["questionnaire"]["Trust"]["n"] == 21


def test_describe_tables_say_simulated(tmp_path):
    assert main(["--root", str(SHIPPED), "ratings", "describe", "--out", str(tmp_path)]) == 0
    for path in tmp_path.iterdir():
        if path.name.startswith("."):  # hlstudy's record of what it wrote there
            continue
        assert "SIMULATED" in path.read_text(), path.name
