import json

import pytest

from hlstudy.analyses.dataset_summary import table_1_summary, table_2_summary
from hlstudy.cli import main
from hlstudy.paper import PAPER_TABLE_1, PAPER_TABLE_1_TEXT, PAPER_TABLE_2
from hlstudy.products.paper import comparison_frame


def test_table_1_equals_the_paper_at_printed_precision(demonstrations):
    summary = table_1_summary(demonstrations)
    comparison = comparison_frame(summary, PAPER_TABLE_1, PAPER_TABLE_1_TEXT)
    assert comparison["match"].all(), comparison[~comparison["match"]]
    assert summary["n_trajectories"] == 3142
    assert summary["n_participants"] == 22
    assert summary["duration_s"]["std"] == pytest.approx(1.5433149819, abs=1e-9)
    assert summary["path_length_mm"]["mean"] == pytest.approx(65.3114675, abs=1e-6)


def test_table_2_differs_from_the_paper_exactly_where_known(generated):
    summary = table_2_summary(generated)
    comparison = comparison_frame(summary, PAPER_TABLE_2)
    mismatched = set(zip(comparison.loc[~comparison["match"], "metric"],
                         comparison.loc[~comparison["match"], "statistic"], strict=True))
    assert mismatched == {("duration_s", "std"), ("data_points", "std"),
                          ("path_length_mm", "mean"), ("path_length_mm", "std"),
                          ("contact_activation", "std")}
    assert summary["path_length_mm"]["mean"] == pytest.approx(63.8886, abs=1e-4)
    assert summary["duration_s"]["std"] == pytest.approx(0.7473, abs=1e-4)
    assert summary["contact_activation"]["std"] == pytest.approx(0.1596, abs=1e-4)


def test_tables_json_and_files(dataset_dir, tmp_path, capsys):
    assert main(["--data-dir", str(dataset_dir), "tables", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert set(payload) == {"table1", "table2"}
    assert set(payload["table1"]["duration_s"]) == {"mean", "std", "min", "max"}
    assert payload["table1"]["workspace_mm"]["x"] == [3.527, 36.114]
    assert set(payload["table2"]["contact_activation"]) == {"mean", "std"}

    assert main(["--data-dir", str(dataset_dir), "tables", "--out", str(tmp_path)]) == 0
    tex = (tmp_path / "table_1_demonstrations.tex").read_text()
    assert r"\toprule" in tex
    assert "Duration (s) & 2.802 & 1.543 & 0.302 & 14.674" in tex
    assert "Data points & 95.5 & 49.5 & 13 & 360" in tex
    md = (tmp_path / "table_2_generated.md").read_text()
    assert "| Mean contact activation | 0.864 | 0.160 | -- | -- |" in md
    assert "13 of 18" in (tmp_path / "table_2_vs_paper.md").read_text()
