"""Figures: rendered with Agg and checked for what they show, not only that files exist."""

from __future__ import annotations

import hashlib
import itertools
from pathlib import Path

import matplotlib.colors as mcolors
import numpy as np
import pandas as pd
import pytest
from matplotlib.collections import PathCollection

import hlstudy as hl
from conftest import shipped_root
from hlstudy.characters import CHARACTERS
from hlstudy.cohorts import load_study
from hlstudy.figures.likert import answer_shares, likert_figure
from hlstudy.figures.scores import boxplot, boxplot_figure, cases_figure
from hlstudy.figures.style import CASE_COLOURS, SIMULATED_TEXT, TEXT_WIDTH_IN
from hlstudy.figures.trajectories import demonstration_figure, generated_figure, output_figure
from hlstudy.paths import ProjectPaths
from hlstudy.products.figures import FIGURES, FigureRequest, render_figure

SHIPPED = shipped_root()  # the session's scratch project: only what the repository ships

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def project(dataset_dir) -> ProjectPaths:
    return ProjectPaths.at(SHIPPED, dataset_dir)


@pytest.fixture(scope="module")
def study(project):
    return load_study(project)


def _by_gid(fig, prefix: str):
    return [a for a in fig.findobj() if (a.get_gid() or "").startswith(prefix)]


def _n_points(artists) -> int:
    return sum(len(a.get_offsets()) for a in artists if isinstance(a, PathCollection))


def _simulated_mark(fig) -> bool:
    return fig._suptitle is not None and fig._suptitle.get_text() == SIMULATED_TEXT


@pytest.mark.slow
def test_boxplot_has_52_boxes_in_registry_order_coloured_by_case(study):
    fig = boxplot_figure(study.ratings, simulated=True)
    ax = fig.axes[0]
    boxes = _by_gid(fig, "box:")
    assert [b.get_gid() for b in boxes] == [f"box:{c.char_id}" for c in CHARACTERS]
    for box, character in zip(boxes, CHARACTERS, strict=True):
        assert mcolors.to_hex(box.get_facecolor()[:3]) == CASE_COLOURS[character.case].lower()
    assert [t.get_text() for t in ax.get_xticklabels()] == [c.glyph for c in CHARACTERS]
    # every rating is drawn once, on its own character's slot
    points = _by_gid(fig, "points:")
    assert _n_points(points) == len(study.ratings) == 1092
    first = next(p for p in points if p.get_gid() == "points:A_Uppercase")
    expected = np.sort(study.ratings.loc[study.ratings["char_id"] == "A_Uppercase", "score"].to_numpy())
    np.testing.assert_allclose(np.sort(first.get_offsets()[:, 1]), expected)
    assert np.all(np.abs(first.get_offsets()[:, 0] - 1) < 0.2)
    assert any(np.allclose(line.get_ydata(), 50) for line in ax.get_lines() if line.get_linestyle() == "--")
    assert ax.get_ylabel() == "Human-likeness score (0-100)"
    assert fig.get_size_inches()[0] == pytest.approx(TEXT_WIDTH_IN)
    assert _simulated_mark(fig)
    assert not _simulated_mark(boxplot_figure(study.ratings, simulated=False))


def test_boxplot_draws_on_the_axes_it_is_given_and_reads_the_provenance(study):
    from matplotlib.figure import Figure

    fig = Figure()
    left, right = fig.subplots(1, 2)
    assert boxplot(study.ratings, ax=right) is right
    assert len(_by_gid(fig, "box:")) == 52 and not left.has_data()
    assert _simulated_mark(fig)  # the ratings' provenance says simulated
    own = pd.DataFrame({"judge": ["a", "b"] * 2, "glyph": ["A_Uppercase"] * 2 + ["b_lower"] * 2,
                        "rating": [10.0, 20.0, 30.0, 40.0]})
    ax = boxplot(own.assign(glyph=lambda d: d["glyph"].str.replace("b_lower", "B_Lowercase")), score="rating",
                 character="glyph")
    assert _n_points(_by_gid(ax.figure, "points:")) == 4 and not _simulated_mark(ax.figure)


def test_boxplot_keeps_a_slot_for_an_unrated_character(study):
    fewer = study.ratings[study.ratings["char_id"] != "F_Uppercase"]
    fig = boxplot_figure(fewer)
    assert len(_by_gid(fig, "box:")) == 52
    assert "points:F_Uppercase" not in {p.get_gid() for p in _by_gid(fig, "points:")}


def test_demonstration_figure_colours_force_with_a_bar_in_newtons(demonstrations):
    one = demonstrations.query("char_id == 'B_Uppercase' and participant == 2 and repetition == 2")
    fig = demonstration_figure(one)
    samples = _by_gid(fig, "samples")[0]
    assert len(samples.get_offsets()) == len(one)
    np.testing.assert_allclose(samples.get_array(), one["force_n"].to_numpy())
    assert samples.get_cmap().name == "coolwarm"
    bar_ax = fig.axes[-1]
    assert bar_ax.get_ylabel() == "Force (N)"
    assert samples.norm.vmin == pytest.approx(one["force_n"].min())
    assert samples.norm.vmax == pytest.approx(one["force_n"].max())
    top, view = fig.axes[0], fig.axes[1]
    assert (top.get_xlabel(), top.get_ylabel()) == ("x (mm)", "y (mm)")
    assert view.name == "3d" and view.get_zlabel() == "Time (s)"
    assert view.get_zlim()[1] >= one["t_s"].max() - one["t_s"].min() - 1e-9


def test_generated_figure_draws_every_training_sample_and_each_stroke(generated, demonstrations):
    gen = generated[generated["char_id"] == "E_Uppercase"]
    demos = demonstrations[demonstrations["char_id"] == "E_Uppercase"]
    fig = generated_figure(gen, demos)
    assert _n_points(_by_gid(fig, "training")) == len(demos)
    contact = gen["contact"].to_numpy()
    n_strokes = int(contact[0]) + int((contact[1:] & ~contact[:-1]).sum())
    assert len(_by_gid(fig, "stroke:")) == n_strokes == 3
    assert len(_by_gid(fig, "pen-up")) == n_strokes - 1
    fig.draw_without_rendering()   # the aspect is applied when the figure is drawn
    top = fig.axes[0]   # the top view fits the letter: its x range is the data's plus margins, not twice it
    data = np.concatenate([gen["x_mm"], demos["x_mm"]])
    assert np.ptp(top.get_xlim()) < 1.25 * np.ptp(data)


def test_output_figure_greys_pen_up_samples(generated):
    gen = generated[generated["char_id"] == "E_Uppercase"]
    fig = output_figure(gen)
    down, up = _by_gid(fig, "pen-down")[0], _by_gid(fig, "pen-up")[0]
    assert len(down.get_offsets()) == int(gen["contact"].sum())
    assert len(up.get_offsets()) == int((~gen["contact"]).sum()) > 0
    assert mcolors.to_hex(up.get_facecolor()[0]) == "#9e9e9e"
    assert down.norm.vmax == pytest.approx(gen.loc[gen["contact"], "force_n"].max())


def test_likert_bars_are_shares_centred_on_neutral(study):
    fig = likert_figure(study.likert, study.codebook, simulated=True)
    factors, collaboration = fig.axes[:2]
    assert [t.get_text() for t in factors.get_yticklabels()] == [
        "Geometric positioning", "Trajectory sequence", "Applied force", "Speed of motion"]
    assert len(collaboration.get_yticklabels()) == 4
    bars = [p for p in factors.patches if p.get_gid().startswith("answer:")]
    assert len(bars) == 5 * 4
    shares = answer_shares(study.likert, ["q_position"]) * 100
    # the top row is the first item; its segments span its answer shares, neutral split at 0
    top_row = sorted((b for b in bars if abs(b.get_y() + b.get_height() / 2 - 3.12) < 1e-9), key=lambda b: b.get_x())
    np.testing.assert_allclose([b.get_width() for b in top_row], shares.loc["q_position"].to_numpy())
    neutral = top_row[2]
    assert neutral.get_x() == pytest.approx(-neutral.get_width() / 2)
    # under it, the model's predicted shares for a new rater (answer ~ item + (1 | rater))
    predicted = sorted((p for p in factors.patches if p.get_gid().startswith("predicted:")
                        and abs(p.get_y() + p.get_height() / 2 - 2.7) < 1e-9), key=lambda b: b.get_x())
    items = ["q_position", "q_sequence", "q_force", "q_speed"]
    rows = study.likert[study.likert["item"].isin(items)]
    from hlstudy.analyses.likert import predicted_shares

    model = hl.likert_model(rows.assign(rater_key=rows["cohort"] + "/" + rows["rater"]),
                            answer="score", rater="rater_key", items=items)
    np.testing.assert_allclose([b.get_width() for b in predicted],
                               predicted_shares(model).loc["q_position"].to_numpy() * 100, rtol=1e-12)
    assert sum(b.get_width() for b in predicted) == pytest.approx(100.0)
    assert any("model" in t.get_text() for t in fig.legends[0].get_texts())
    assert not [p for p in likert_figure(study.likert, study.codebook, predicted=False).axes[0].patches
                if p.get_gid().startswith("predicted:")]
    assert _simulated_mark(fig)


def test_answer_shares_sum_to_one():
    frame = pd.DataFrame({"item": ["a"] * 7, "score": [1, 2, 3, 3, 4, 5, 5]})
    assert answer_shares(frame, ["a"]).sum(axis=1).tolist() == [pytest.approx(1.0)]


def test_cases_figure_draws_each_case(study):
    fig = cases_figure(study.ratings, simulated=True)
    for case in CASE_COLOURS:
        (points,) = _by_gid(fig, f"points:{case}")
        assert len(points.get_offsets()) == int((study.ratings["case"] == case).sum())
        assert len(_by_gid(fig, f"cloud:{case}")) == 1
    assert _simulated_mark(fig)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(FIGURES))
def test_every_figure_renders_to_pdf_and_png_reproducibly(name, project, tmp_path):
    first = render_figure(name, project, tmp_path / "a")
    second = render_figure(name, project, tmp_path / "b")
    assert [p.suffix for p in first] == [".pdf", ".png"]
    for a, b in zip(first, second, strict=True):
        assert a.stat().st_size > 5000
        assert hashlib.sha256(a.read_bytes()).digest() == hashlib.sha256(b.read_bytes()).digest(), a.name
    assert first[0].read_bytes().startswith(b"%PDF")


def test_figure_for_another_character_and_spelling(project, tmp_path):
    files = render_figure("output", project, tmp_path, FigureRequest(char_id="x_lower"))
    assert files[0].name == "fig5_output_X_Lowercase.pdf"


def test_cli_lists_and_draws_figures(project, tmp_path, capsys):
    from hlstudy.cli import main

    assert main(["figure", "--list"]) == 0
    listed = capsys.readouterr().out
    assert all(name in listed for name in ("boxplot", "demonstration", "generated", "output", "likert", "cases"))
    assert main(["--root", str(SHIPPED), "--data-dir", str(project.demonstrations), "figure", "demonstration",
                 "--char", "B_Uppercase", "--participant", "99", "--out", str(tmp_path)]) == 2
    assert "participant 99" in capsys.readouterr().err


def test_generated_figure_of_the_registry_shows_the_learners_training_set_and_tube(project):
    (stem, fig), = FIGURES["generated"].build(project, FigureRequest(char_id="E_Uppercase"))
    assert stem == "fig4_generated_E_Uppercase"
    assert _n_points(_by_gid(fig, "training")) == 10 * 200
    assert len(_by_gid(fig, "gmr-tube")) == 3
    assert len(_by_gid(fig, "reference:")) == 3
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["generated", "published", "training (10 demos)", "GMR ±2 SD"]


# ---------------------------------------------------------------- readable: text apart, markers explained
@pytest.mark.parametrize("name", list(FIGURES))
def test_every_registry_figure_keeps_its_texts_apart_and_explains_its_markers(name, project):
    from figure_checks import assert_readable

    for _, fig in FIGURES[name].build(project, FigureRequest()):
        assert_readable(fig)


@pytest.fixture(scope="module")
def link_result(study, generated, demonstrations):
    from hlstudy.products.link import link_ratings

    return link_ratings(study.ratings, generated, demonstrations, draws=50)


@pytest.mark.slow
def test_the_forest_plot_legend_names_filled_and_open_markers(link_result):
    from figure_checks import assert_readable, markers_without_legend

    from hlstudy.figures.link import forest_figure

    fig = forest_figure(link_result.table, simulated=True)
    assert markers_without_legend(fig) == []
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels == ["p (BH) < 0.05", "p (BH) ≥ 0.05"]
    assert_readable(fig)


def test_the_link_scatter_keeps_tied_glyphs_readable(link_result):
    from figure_checks import assert_readable

    from hlstudy.figures.link import scatter_figure

    features = list(link_result.table.index[:3])
    if "contact_share" in link_result.per_character.columns and "contact_share" not in features:
        features[-1] = "contact_share"
    fig = scatter_figure(link_result.per_character, features, link_result.table, simulated=True)
    assert_readable(fig)
    from figure_checks import renderer_of

    renderer = renderer_of(fig)
    for ax in fig.axes:
        boxes = [t.get_window_extent(renderer) for t in ax.texts if str(t.get_gid()).startswith("glyph:")]
        areas = []
        for a, b in itertools.combinations(boxes, 2):
            w = min(a.x1, b.x1) - max(a.x0, b.x0)
            h = min(a.y1, b.y1) - max(a.y0, b.y0)
            if w > 0 and h > 0:
                areas.append(w * h / min(a.width * a.height, b.width * b.height))
        assert max(areas, default=0) < 0.35, (ax.get_xlabel(), sorted(areas)[-3:])
    for ax, name in zip(fig.axes, features, strict=True):   # no glyph is drawn past the feature's range
        values = link_result.per_character[name].dropna()
        drawn = [t.get_position()[0] for t in ax.texts if str(t.get_gid()).startswith("glyph:")]
        assert values.min() - 1e-12 <= min(drawn) and max(drawn) <= values.max() + 1e-12
        assert "_" not in ax.get_xlabel()   # a reader's name, not a column's
    assert [t.get_text() for t in fig.axes[0].get_legend().get_texts()] == ["Uppercase", "Lowercase"]


def test_the_model_fit_figure_ticks_keep_apart():
    from figure_checks import overlapping_texts

    from hlstudy.figures.models import model_fit_figure

    rng = np.random.default_rng(1)
    scores = np.clip(rng.normal(70, 25, 1000), 0, 100)
    frame = pd.DataFrame({"model": ["observed"] * 1000 + ["Gaussian"] * 1000 + ["ordered beta"] * 1000,
                          "score": np.r_[scores, rng.normal(70, 25, 1000), scores]})
    fig = model_fit_figure(frame, simulated=False)
    assert overlapping_texts(fig) == []
    assert [t.get_text() for t in fig.axes[0].get_xticklabels()][-2:] == ["100", ">100"]


def test_a_likert_label_never_touches_a_full_bar(study):
    from hlstudy.figures.likert import likert_figure

    likert = study.likert.copy()
    likert.loc[likert["item"] == "q_trust", "score"] = 5  # every rater agrees strongly: a bar to 100 %
    fig = likert_figure(likert, study.codebook, simulated=True)
    from figure_checks import renderer_of

    renderer = renderer_of(fig)
    ax = fig.axes[-1]
    bar_right = max(p.get_window_extent(renderer).x1 for p in ax.patches)
    label_left = min(t.get_window_extent(renderer).x0 for t in ax.texts if str(t.get_gid()).startswith("mean:"))
    assert label_left - bar_right >= 3  # pixels at 100 dpi


def test_the_docs_name_the_colours_the_figures_draw():
    from hlstudy.figures.style import CASE_COLOURS

    readme = (Path(__file__).resolve().parents[1] / "docs" / "outputs.md").read_text()
    assert CASE_COLOURS == {"Uppercase": "#0072B2", "Lowercase": "#D55E00"}
    assert "lowercase red" not in readme and "lowercase vermillion" in readme
