"""Every notebook in notebooks/ runs top to bottom against the dataset and the simulated cohort."""

from __future__ import annotations

from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))

#: End to end (a report run, a browser, a notebook kernel): `make test-fast` leaves it out.
pytestmark = pytest.mark.slow


def test_there_is_a_notebook_per_chapter():
    assert [p.name[:2] for p in NOTEBOOKS] == ["01", "02", "03", "04", "05", "06"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs_and_is_committed_without_outputs(path, dataset_dir, monkeypatch):
    # imported here, not at collection: nbformat's schema validation builds 38 parsers (6 s)
    import nbformat
    from nbclient import NotebookClient

    book = nbformat.read(path, as_version=4)
    code = [c for c in book.cells if c.cell_type == "code"]
    assert all(not c.outputs and c.execution_count is None for c in code), "commit notebooks without outputs"
    monkeypatch.setenv("HLSTUDY_DATA_DIR", str(dataset_dir))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    NotebookClient(book, timeout=600, kernel_name="python3",
                   resources={"metadata": {"path": str(path.parent)}}).execute()
    errors = [o for c in book.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
    assert not errors
    assert any(o.output_type in ("execute_result", "display_data") for c in code for o in c.outputs)
    figure_cells = [c for c in code if "_figure(" in c.source or c.source.rstrip().endswith(".figure")]
    assert figure_cells or path.stem.startswith("04"), "every chapter but the cohort one shows a figure"
    for cell in figure_cells:  # a figure cell must show the figure, not its repr
        assert any("image/png" in o.get("data", {}) for o in cell.outputs), cell.source
    printed = "".join(o.get("text", "") for c in code for o in c.outputs if o.output_type == "stream")
    raw = [o["text"] for c in code for o in c.outputs if o.output_type == "stream" and o.get("name") == "stderr"]
    assert not [t for t in raw if "Warning" in t], raw   # no raw library warning reaches the reader
    if path.stem.startswith(("02", "03")):   # the notebook says what data it analyses, from the data
        assert "SIMULATED ratings (cohort simulated-paper)" in printed
    if path.stem.startswith("04"):   # its scratch project is gone at the end
        assert code[-1].outputs[-1]["data"]["text/plain"] == "False"
