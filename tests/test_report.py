"""`hlstudy report`: provenance report, byte-identical reruns, incremental skips, failures."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pandas as pd
import pytest

from conftest import copy_shipped, slider_export, wording_slips
from hlstudy.paths import ProjectPaths
from hlstudy.report import STEPS, Step, run_report

#: End to end (a report run, a browser, a notebook kernel): `make test-fast` leaves it out.
pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
ARGV = ["hlstudy", "report"]


@pytest.fixture(scope="module")
def project(dataset_dir, tmp_path_factory) -> ProjectPaths:
    root = tmp_path_factory.mktemp("project")
    copy_shipped(root)
    return ProjectPaths.at(root, dataset_dir)


@pytest.fixture(scope="module")
def first_run(project):
    out = project.root / "a"
    assert run_report(project, out, argv=ARGV) == 0
    return out


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_the_report_s_text_has_no_number_slips(first_run, real_run):
    for folder in (first_run, real_run):
        text = (folder / "report.md").read_text()
        assert wording_slips(text) == [], folder.name


def test_report_states_provenance_and_flags_simulated_data(first_run):
    text = (first_run / "report.md").read_text()
    lines = text.splitlines()
    assert lines[0] == "# hlstudy report"
    assert lines[2].startswith("> **SIMULATED DATA")
    assert "Command: `hlstudy report`" in text
    assert "dataset: 36 of 41 printed values match" in text
    assert "| Table I | duration_s mean | 2.802 | 2.802 | yes | dataset |" in text
    assert "| Table II | duration_s std | 0.744 | 0.747 | NO | dataset |" in text
    assert "SIMULATED cohort" in text and "| simulated-paper | rating | SIMULATED | used | 21 | 1092 |  | yes |" in text
    assert "| simulated-forced-choice | forced-choice | SIMULATED | used | 20 |  | 2080 | no |" in text
    assert "Rating cohorts analysed: simulated-paper." in text
    assert "| simulated-paper | 21 | 21 | 22-48; M = 27.00, SD = 6.37 (n = 21) | 7 female, 14 male |" in text
    import platform

    import numpy

    assert f"| numpy | {numpy.__version__} |" in text and f"| Python | {platform.python_version()} |" in text
    assert "4a5506f99fee157ec57cebebd4e38e16cd8b6329" in text and "all 104 files verified" in text
    assert text.count("| human/") == 52 and text.count("| generated/RL_") == 52
    html = (first_run / "report.html").read_text()
    assert html.startswith("<!DOCTYPE html>") and 'class="banner"' in html and "<table>" in html
    for name in ("fig6_boxplot.pdf", "fig3_demonstration_B_Uppercase.png", "link_forest.pdf", "power.png",
                 "learner_vs_published.csv", "features_human.csv", "model_fixed_effects.tex", "paper_comparison.csv"):
        assert (first_run / name).is_file(), name


def test_second_run_skips_every_step_and_changes_nothing(project, first_run, capsys):
    before = _files(first_run)
    capsys.readouterr()
    assert run_report(project, first_run, argv=ARGV) == 0
    printed = capsys.readouterr().out
    assert printed.count("skipped: inputs unchanged") == len(STEPS)
    assert _files(first_run) == before


def test_a_fresh_forced_run_gives_byte_identical_outputs(project, first_run):
    other = project.root / "b"
    assert run_report(project, other, force=True, argv=ARGV) == 0
    a, b = _files(first_run), _files(other)
    assert sorted(a) == sorted(b)
    different = [name for name in a if a[name] != b[name]]
    assert different == []


def test_changed_input_reruns_only_the_steps_that_read_it(project, tmp_path, capsys):
    steps = tuple(s for s in STEPS if s.name in ("tables", "ratings"))
    out = tmp_path / "out"
    assert run_report(project, out, steps=steps, argv=ARGV) == 0
    notes = project.questionnaires / "codebook.toml"
    original = notes.read_text()
    capsys.readouterr()
    try:
        notes.write_text(original + "\n# a comment changes the bytes\n")
        assert run_report(project, out, steps=steps, argv=ARGV) == 0
        printed = capsys.readouterr().out
        assert "[1/2] tables" in printed and printed.count("skipped: inputs unchanged") == 1
        assert "[2/2] ratings" in printed and "done in" in printed.split("[2/2] ratings")[1]
        assert run_report(project, out, steps=steps, force=True, argv=ARGV) == 0
        assert capsys.readouterr().out.count("skipped") == 0
    finally:
        notes.write_text(original)


def test_a_failing_step_is_named_and_the_others_still_run(project, tmp_path, capsys):
    def broken(ctx):
        raise ValueError("planted failure")

    steps = (Step("broken", "always fails", broken, lambda p: []), STEPS[0])
    out = tmp_path / "out"
    assert run_report(project, out, steps=steps, argv=ARGV) == 1
    captured = capsys.readouterr()
    assert "FAILED broken: planted failure" in captured.err
    assert (out / "table_1_demonstrations.csv").is_file()
    text = (out / "report.md").read_text()
    assert "1 step FAILED: broken" in text and "FAILED: ValueError: planted failure" in text


@pytest.fixture(scope="module")
def real_run(project, first_run, tmp_path_factory):
    """The README's workflow: a real cohort added beside the shipped one, then the report
    again on the same figures folder."""
    from hlstudy.cohorts.intake import add_cohort

    root = tmp_path_factory.mktemp("real")
    for folder in ("ratings", "questionnaires"):
        shutil.copytree(project.root / folder, root / folder)
    paths = ProjectPaths.at(root, project.demonstrations)
    add_cohort(paths, slider_export(root / "lab.csv"), "paris-2027", 0, 100)
    out = root / "figures"
    shutil.copytree(first_run, out)
    assert run_report(paths, out, argv=ARGV) == 0
    return out


def test_a_real_cohort_is_analysed_and_the_simulated_one_left_out(real_run):
    text = (real_run / "report.md").read_text()
    assert "Rating cohorts analysed: paris-2027. Simulated cohort simulated-paper left out" in text
    assert "| paris-2027 | rating | real | used | 12 | 624 |  | no |" in text
    assert "| simulated-paper | rating | simulated | left out | 21 | 1092 |  | yes |" in text
    # the shipped forced-choice cohort stays out beside real ratings, and the report says why
    assert "| simulated-forced-choice | forced-choice | simulated | left out | 20 |  | 2080 | no |" in text
    assert "No forced-choice analysis: the simulated forced-choice cohort simulated-forced-choice left out: the " \
           "rating cohorts are real" in text
    assert "FAILED" not in text
    assert "| paris-2027 | 12 | 0 | absent | absent |" in text  # participants: no questionnaire
    model = (real_run / "model.json").read_text()
    assert '"n": 624' in model and '"simulated": false' in model


def test_no_output_of_the_real_run_says_simulated(real_run):
    marked = [p.name for p in real_run.rglob("*") if p.is_file() and b"SIMULATED" in p.read_bytes()]
    assert marked == []


def test_without_a_questionnaire_the_rating_outputs_are_written_and_the_others_skipped(real_run):
    for name in ("fig6_boxplot.pdf", "scores_by_case.png", "model_fixed_effects.csv", "link_features.csv",
                 "power.pdf", "ratings_overall.md", "participants.csv", "paper_comparison.csv"):
        assert (real_run / name).is_file(), name
    for name in ("likert_items.pdf", "likert_items.png", "questionnaire_table_III.csv", "questionnaire_tests.md"):
        assert not (real_run / name).exists(), name  # written by the first run, removed as no step owns them
    text = (real_run / "report.md").read_text()
    assert "no questionnaire in paris-2027: questionnaire tables, tests and Likert figure skipped" in text
    assert "figure 'likert' skipped: no questionnaire in paris-2027" in text


def test_a_failed_step_leaves_no_number_of_its_own_anywhere(project, tmp_path):
    """A good run, then one whose model step fails: no number of the model survives."""
    import json

    import numpy as np
    import pandas as pd

    from hlstudy.characters import CHAR_IDS
    from hlstudy.cohorts.intake import add_cohort

    root = tmp_path / "project"
    for folder in ("ratings", "questionnaires"):
        shutil.copytree(project.root / folder, root / folder)
    paths = ProjectPaths.at(root, project.demonstrations)
    steps = tuple(s for s in STEPS if s.name in ("tables", "ratings", "model", "paper"))
    out = root / "figures"
    assert run_report(paths, out, steps=steps, argv=ARGV) == 0
    model = json.loads((out / "model.json").read_text())
    numbers = [f"{model['fixed']['Intercept']['estimate']:.3f}", f"{model['variance']['residual']:.2f}",
               f"{model['fixed']['caseUppercase']['se']:.3f}", repr(model["reml_criterion"])[:12]]
    everything = b"".join(p.read_bytes() for p in out.rglob("*") if p.is_file())
    assert all(n.encode() in everything for n in numbers)

    flat = tmp_path / "flat.csv"  # a real cohort whose raters all gave 0.5: no crossed model fits it
    pd.DataFrame({"rater": np.repeat(["F1", "F2", "F3"], 52), "character": np.tile(CHAR_IDS, 3),
                  "value": 0.5}).to_csv(flat, index=False)
    add_cohort(paths, flat, "flat", 0, 1)
    assert run_report(paths, out, steps=steps, argv=ARGV) == 1
    text = (out / "report.md").read_text()
    assert "\n### Crossed mixed model\n" in text
    assert "FAILED in this run: ModelError: every score is 50: there is no variation to model" in text
    for name in ("model.json", "model_fixed_effects.csv", "model_fixed_effects.md", "model_fixed_effects_logit.tex"):
        assert not (out / name).exists(), name
    everything = b"".join(p.read_bytes() for p in out.rglob("*") if p.is_file())
    assert [n for n in numbers if n.encode() in everything] == []
    assert (out / "ratings_overall.csv").is_file() and "| flat | rating | real | used | 3 | 156 |" in text


def _golden():
    import sys

    sys.path.insert(0, str(REPO / "tests" / "golden"))
    import record_report_outputs

    return record_report_outputs


def test_outputs_hold_the_recorded_values(first_run):
    """Every output of the report holds the recorded values (tests/golden/report_outputs.json,
    written by tests/golden/record_report_outputs.py): numbers within 1e-9 relative, text
    tables and the report's text exactly, figures their size, marks and axis labels.  A newer
    matplotlib or pandas within the bounds changes bytes, not these."""
    import json

    golden = _golden()
    recorded = json.loads(golden.RECORD.read_text())
    assert golden.differences(recorded, golden.record(first_run)) == []


def test_the_golden_record_sees_a_moved_number_a_changed_label_and_a_lost_mark(first_run, tmp_path):
    golden = _golden()
    produced = golden.record(first_run)
    copy = tmp_path / "copy"
    shutil.copytree(first_run, copy)
    table = pd.read_csv(copy / "model_fixed_effects.csv")
    table.loc[1, "estimate"] += 1e-6
    table.to_csv(copy / "model_fixed_effects.csv", index=False)
    pdf = (copy / "fig6_boxplot.pdf").read_bytes()
    (copy / "fig6_boxplot.pdf").write_bytes(pdf.replace(b"/Subject (SIMULATED DATA)", b"/Subject (REAL DATA)     "))
    found = golden.differences(produced, golden.record(copy))
    assert any(f.startswith("model_fixed_effects.csv.data.estimate.values[1]") for f in found), found
    assert any(f.startswith("fig6_boxplot.pdf.subject") for f in found), found
    keywords = produced["fig6_boxplot.pdf"]["keywords"]
    assert "Human-likeness score (0-100)" in keywords and produced["fig6_boxplot.png"]["description"] == \
        "SIMULATED DATA"


def test_the_golden_record_compares_each_kind_as_it_should():
    """Counts and seeded Monte-Carlo values exactly; fitted numbers at 1e-9 relative (a CSV's 10
    significant digits: 1.5e-9); a fitted value that prints whole is not taken for a count."""
    golden = _golden()
    recorded = {"power_case.csv": {"kind": "csv", "data": {"power": {"values": [0.395]}, "n_raters": {"values": [21]},
                                                            "mean_estimate": {"values": [3.15]}}},
                "model.json": {"kind": "json", "value": {"n": 1092, "df": 50, "estimate": 1.0345}}}

    def moved(name: str, path: tuple, value: object) -> list[str]:
        copy = json.loads(json.dumps(recorded))
        target = copy[name]
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value
        return golden.differences(recorded, copy)

    assert moved("power_case.csv", ("data", "power", "values", 0), 0.395 + 1e-16)          # Monte Carlo: exact
    assert moved("power_case.csv", ("data", "n_raters", "values", 0), 22)                  # a count
    assert not moved("power_case.csv", ("data", "mean_estimate", "values", 0), 3.15 * (1 + 1e-9))
    assert moved("power_case.csv", ("data", "mean_estimate", "values", 0), 3.15 * (1 + 1e-8))
    assert not moved("model.json", ("value", "estimate"), 1.0345 * (1 + 5e-10))
    assert moved("model.json", ("value", "estimate"), 1.0345 * (1 + 2e-9))
    assert not moved("model.json", ("value", "df"), 50 - 1e-11)                              # fitted, printed whole
    assert moved("model.json", ("value", "n"), 1093)


@pytest.mark.skipif(not os.environ.get("HLSTUDY_GOLDEN_BYTES"), reason="opt-in: HLSTUDY_GOLDEN_BYTES=1 compares bytes")
def test_outputs_are_byte_identical_to_the_recorded_bytes(first_run):
    """The refactoring marker: every file's bytes as recorded on this machine (``--bytes``)."""
    import json

    golden = _golden()
    recorded = json.loads(golden.BYTES_RECORD.read_text())
    produced = golden.byte_hashes(first_run)
    assert sorted(produced) == sorted(recorded)
    assert [name for name in recorded if produced[name] != recorded[name]] == []


def test_a_new_analysis_is_one_step_module_and_one_line(project, tmp_path):
    """What a newcomer writes to add an analysis: a Step whose ``run`` computes through the
    public API, writes its files through the run's folder and returns its section."""
    import hlstudy as hl
    from hlstudy.report.context import StepOutput, all_inputs

    def run(ctx):
        described = hl.describe_ratings(ctx.study().ratings)
        table = described.by_case.reset_index()
        return StepOutput([ctx.folder.write_csv("case_means.csv", table, index=False)],
                          section=[("h3", "Ratings per case"), ("table", table)])

    new = Step("cases", "mean rating per case", run, all_inputs, title="Ratings per case", slot="analyses")
    out = tmp_path / "new"
    assert run_report(project, out, steps=(new,), argv=ARGV) == 0
    report = (out / "report.md").read_text()
    assert "### Ratings per case" in report and "| cases | mean rating per case | ok | case_means.csv |" in report
    means = pd.read_csv(out / "case_means.csv")
    assert len(means) == 2 and means.columns[0] == "case"
    import json

    assert "case_means.csv" in json.loads((out / ".hlstudy-outputs.json").read_text())["files"]
