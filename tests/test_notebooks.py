"""Every notebook in notebooks/ runs top to bottom against the dataset, once on the shipped
SIMULATED cohort alone and once in a project that also holds a real cohort (without a
questionnaire), and says from the data which ratings it analyses."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from conftest import copy_shipped, slider_export

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))

#: End to end (a report run, a browser, a notebook kernel): `make test-fast` leaves it out.
pytestmark = pytest.mark.slow


def test_there_is_a_notebook_per_chapter():
    assert [p.name[:2] for p in NOTEBOOKS] == ["01", "02", "03", "04", "05", "06"]


def _execute(path: Path, monkeypatch, root: Path, dataset_dir: Path, scratch: Path):
    """The notebook executed in its own folder (as Jupyter runs it) with ``root`` as its project;
    returns the code cells with their outputs, after the checks every notebook must pass."""
    # imported here, not at collection: nbformat's schema validation builds 38 parsers (6 s)
    import nbformat
    from nbclient import NotebookClient

    book = nbformat.read(path, as_version=4)
    code = [c for c in book.cells if c.cell_type == "code"]
    assert all(not c.outputs and c.execution_count is None for c in code), "commit notebooks without outputs"
    monkeypatch.setenv("HLSTUDY_ROOT", str(root))
    monkeypatch.setenv("HLSTUDY_DATA_DIR", str(dataset_dir))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    scratch.mkdir()
    monkeypatch.setenv("TMPDIR", str(scratch))   # the kernel's temporary folder: what it leaves is seen
    NotebookClient(book, timeout=600, kernel_name="python3",
                   resources={"metadata": {"path": str(path.parent)}}).execute()
    errors = [o for c in book.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
    assert not errors, [(e["ename"], e["evalue"]) for e in errors]
    assert any(o.output_type in ("execute_result", "display_data") for c in code for o in c.outputs)
    figure_cells = [c for c in code if "_figure(" in c.source or c.source.rstrip().endswith(".figure")]
    assert figure_cells or path.stem.startswith("04"), "every chapter but the cohort one shows a figure"
    for cell in figure_cells:  # a figure cell must show the figure, not its repr
        assert any("image/png" in o.get("data", {}) for o in cell.outputs), cell.source
    raw = [o["text"] for c in code for o in c.outputs if o.output_type == "stream" and o.get("name") == "stderr"]
    assert not [t for t in raw if "Warning" in t], raw   # no raw library warning reaches the reader
    if path.stem.startswith("04"):   # its scratch project is gone at the end
        assert code[-1].outputs[-1]["data"]["text/plain"] == "False"
    assert not [p.name for p in scratch.iterdir() if p.name.startswith("tmp")], "a scratch folder left behind"
    return code


def _printed(code) -> str:
    return "".join(o.get("text", "") for c in code for o in c.outputs if o.output_type == "stream")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_a_notebook_runs_on_the_shipped_simulated_cohort(path, dataset_dir, monkeypatch, tmp_path):
    code = _execute(path, monkeypatch, Path(os.environ["HLSTUDY_ROOT"]), dataset_dir, tmp_path / "tmp")
    if path.stem.startswith(("02", "03")):   # the notebook says what data it analyses, from the data
        assert "SIMULATED ratings (cohort simulated-paper)" in _printed(code)


@pytest.fixture(scope="module")
def with_a_real_cohort(tmp_path_factory, dataset_dir) -> Path:
    """A project as a lab has it after `cohort add`: the shipped cohort and a real one of 12 raters."""
    from hlstudy.cohorts.intake import add_cohort

    root = copy_shipped(tmp_path_factory.mktemp("lab") / "project")
    (root / "demonstrations").symlink_to(dataset_dir.resolve(), target_is_directory=True)
    add_cohort(root, slider_export(root.parent / "lab.csv"), "lab-real", 0, 100)
    return root


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_a_notebook_runs_in_a_project_with_a_real_cohort(path, with_a_real_cohort, dataset_dir, monkeypatch,
                                                        tmp_path):
    code = _execute(path, monkeypatch, with_a_real_cohort, dataset_dir, tmp_path / "tmp")
    printed = _printed(code)
    if path.stem.startswith(("02", "03")):   # the real cohort, said so; the simulated one left out
        assert "Real ratings of cohort lab-real." in printed and "SIMULATED" not in printed
    if path.stem.startswith("04"):   # the demo cohort joins the shipped one only, never the lab's
        assert "lab-real" not in printed
    assert not list((with_a_real_cohort / "ratings").glob("lab-b*")), "notebook 4 wrote into the lab's project"
