"""The GMM+GMR learner: selection against a second implementation, GMR against numerical
integration, the output format, and accuracy against the published 52 trajectories."""

from __future__ import annotations

import json
from decimal import ROUND_HALF_UP, Decimal
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import pchip_interpolate
from scipy.stats import multivariate_normal

from conftest import shipped_root
from hlstudy.data.demonstrations import read_demonstration_file
from hlstudy.data.generated import read_generated_file
from hlstudy.learning import LearnerConfig, choose_demonstrations, learn_character, learn_characters
from hlstudy.learning.compare import compare_sets, comparison_summary
from hlstudy.learning.export import StrokeRegression, assemble_trajectory, trajectory_csv
from hlstudy.learning.gmr import Mixture, fit_mixture, regress
from hlstudy.learning.preprocess import stroke_sample_counts
from hlstudy.products.learner import write_trajectory

SHIPPED = shipped_root()  # the session's scratch project: only what the repository ships

REPO = Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------- a second, plain implementation
def _plain_resample(x, y, f, t, n=200):
    """Loop-by-loop transcription of the published preprocessing (no code shared with hlstudy)."""
    lifts = [0]
    for i in range(len(x) - 1):
        if ((x[i + 1] - x[i]) ** 2 + (y[i + 1] - y[i]) ** 2) ** 0.5 > 5.0 and f[i + 1] < 0.75:
            lifts.append(i + 1)
    lifts.append(len(x))
    segments = []
    for a, b in zip(lifts[:-1], lifts[1:], strict=True):
        pts = [(x[i], y[i], f[i], t[i]) for i in range(a, b)]
        kept = [pts[0]] + [p for q, p in zip(pts[:-1], pts[1:], strict=True)
                           if (p[0] - q[0]) ** 2 + (p[1] - q[1]) ** 2 > 1e-12]
        if len(kept) < 2:
            kept = kept * 2
        segments.append(np.array(kept))
    lengths = [max(sum(np.hypot(np.diff(s[:, 0]), np.diff(s[:, 1]))), np.finfo(float).eps) for s in segments]
    counts = [max(2, int(Decimal(str(v / sum(lengths) * n)).quantize(Decimal(1), rounding=ROUND_HALF_UP)))
              for v in lengths]
    counts[counts.index(max(counts))] += n - sum(counts)
    out = []
    for s, c in zip(segments, counts, strict=True):
        arc = np.concatenate([[0], np.cumsum(np.hypot(np.diff(s[:, 0]), np.diff(s[:, 1])))])
        arc = arc / max(arc[-1], np.finfo(float).eps)
        arc, idx = np.unique(arc, return_index=True)
        s = s[idx]
        if len(arc) < 2:
            arc, s = np.array([0.0, 1.0]), np.vstack([s, s])
        out.append(np.column_stack([pchip_interpolate(arc, s[:, j], np.linspace(0, 1, c)) for j in range(4)]))
    pos = np.vstack(out)
    pos[:, 3] /= max(pos[-1, 3], np.finfo(float).eps)
    return pos


def _plain_selection(frame: pd.DataFrame, n_selected=21):
    demos, keys, durations = [], [], []
    for (p, r), g in frame.groupby(["participant", "repetition"], sort=True):
        t = g["t_s"].to_numpy() - g["t_s"].min()
        demos.append(_plain_resample(*(g[c].to_numpy() for c in ("x_mm", "y_mm", "force_n")), t))
        keys.append((int(p), int(r)))
        durations.append(t.max())
    n = len(demos)
    totals = []
    for i in range(n):
        total = 0.0
        for j in range(n):
            if i != j:
                a, b = demos[i], demos[j]
                total += sum(np.hypot(a[:, 0] - b[:, 0], a[:, 1] - b[:, 1]) + 30 * np.abs(a[:, 2] - b[:, 2])
                             + 30 * np.abs(a[:, 3] - b[:, 3]))
        totals.append(total)
    order = sorted(range(n), key=lambda k: (totals[k], k))[:n_selected]
    return [keys[k] for k in order], float(np.mean([durations[k] for k in order]))


@pytest.mark.parametrize("char_id", ["E_Uppercase", "B_Uppercase", "I_Lowercase", "P_Lowercase"])
def test_selection_matches_a_second_implementation(dataset_dir, char_id):
    frame = read_demonstration_file(dataset_dir / "human" / f"{char_id}.csv")
    choice = choose_demonstrations(frame)
    expected, expected_avg = _plain_selection(frame)
    assert [(d.participant, d.repetition) for d in choice.selected_demos] == expected == choice.selected
    assert choice.avg_duration_s == pytest.approx(expected_avg, rel=1e-12)


def test_the_joined_clock_is_an_option_that_changes_p_lowercase_only(dataset_dir):
    # P_Lowercase holds the three records whose clock resets (participants 4, 10, 14).
    frame = read_demonstration_file(dataset_dir / "human" / "P_Lowercase.csv")
    authors, _ = _plain_selection(frame)
    joined = choose_demonstrations(frame, LearnerConfig(clock="joined")).selected
    assert joined != authors and len(set(joined) & set(authors)) == 20
    e = read_demonstration_file(dataset_dir / "human" / "E_Uppercase.csv")
    assert choose_demonstrations(e, LearnerConfig(clock="joined")).selected == _plain_selection(e)[0]


def test_the_learner_runs_on_one_blas_thread_wherever_it_runs(dataset_dir, monkeypatch):
    from threadpoolctl import threadpool_info

    import hlstudy.learning.pipeline as learning

    seen = []
    real = learning.fit_mixture

    def spy(*args, **kwargs):
        seen.append({p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"})
        return real(*args, **kwargs)

    monkeypatch.setattr(learning, "fit_mixture", spy)
    # jobs=1: the serial path, where no worker initialiser sets the thread count
    learn_characters(read_demonstration_file(dataset_dir / "human" / "T_Lowercase.csv"), ["T_Lowercase"], jobs=1)
    assert seen and all(threads == {1} for threads in seen)


def test_selection_and_training_set_of_uppercase_e(dataset_dir):
    # Pinned from the second implementation above (and the modal stroke count by hand: E has 3).
    frame = read_demonstration_file(dataset_dir / "human" / "E_Uppercase.csv")
    choice = choose_demonstrations(frame)
    assert choice.selected[:6] == [(17, 3), (17, 2), (16, 1), (21, 3), (16, 2), (21, 2)]
    assert choice.avg_duration_s == pytest.approx(4.5381, abs=5e-5)
    assert choice.n_strokes == 3 and len(choice.training) == 10
    assert choice.training == choice.selected[:10]
    assert choice.to_dict()["selected"][0] == [17, 3] and choice.char_id == "E_Uppercase"


@given(st.lists(st.floats(0.01, 200.0), min_size=1, max_size=6))
@settings(max_examples=60, deadline=None)
def test_stroke_sample_counts_share_exactly_200(lengths):
    counts = stroke_sample_counts(np.array(lengths))
    assert counts.sum() == 200 and (counts >= 2).all()


# ---------------------------------------------------------------- GMR
def test_gmr_matches_numerical_conditioning_of_the_joint_density():
    rng = np.random.default_rng(5)
    k, dim = 3, 3
    weights = np.array([0.2, 0.5, 0.3])
    means = rng.normal(size=(k, dim))
    factors = rng.normal(size=(k, dim, dim))
    covs = np.einsum("kij,klj->kil", factors, factors) + 0.3 * np.eye(dim)
    mixture = Mixture(weights, means, covs)
    query = np.array([-0.7, 0.1, 1.3])
    mean, cov = regress(mixture, query)
    # Independent route: integrate o * p(t, o) over a grid in the two output dimensions.
    grid = np.linspace(-30, 30, 1201)  # wide: the components have SDs up to about 3
    o1, o2 = np.meshgrid(grid, grid, indexing="ij")
    for i, t in enumerate(query):
        points = np.column_stack([np.full(o1.size, t), o1.ravel(), o2.ravel()])
        density = sum(w * multivariate_normal(m, c).pdf(points) for w, m, c in zip(weights, means, covs,
                                                                                    strict=True))
        density = density / density.sum()
        out = points[:, 1:]
        m_num = density @ out
        c_num = (out - m_num).T @ ((out - m_num) * density[:, None])
        np.testing.assert_allclose(mean[i], m_num, atol=1e-6)
        np.testing.assert_allclose(cov[i], c_num, atol=1e-5)


def test_mixture_fit_recovers_a_known_curve():
    t = np.tile(np.linspace(0.01, 2.0, 200), 5)
    rng = np.random.default_rng(0)
    data = np.column_stack([t, 10 * np.sin(2 * t) + 0.05 * rng.normal(size=t.size), 3 * t])
    mixture = fit_mixture(data, 12)
    mean, cov = regress(mixture, np.linspace(0.05, 1.95, 50))
    np.testing.assert_allclose(mean[:, 0], 10 * np.sin(2 * np.linspace(0.05, 1.95, 50)), atol=0.1)
    np.testing.assert_allclose(mean[:, 1], 3 * np.linspace(0.05, 1.95, 50), atol=0.02)
    assert (np.diagonal(cov, axis1=1, axis2=2) > 0).all()
    again = fit_mixture(data, 12)
    np.testing.assert_array_equal(mixture.means, again.means)  # time-binned start: deterministic


# ---------------------------------------------------------------- output
def test_assembled_trajectory_has_grid_times_and_straight_pen_up_segments():
    def stroke(x0, x1, t0, t1):
        n = 50
        mean = np.column_stack([np.linspace(x0, x1, n), np.zeros(n), np.ones(n), np.linspace(t0, t1, n)])
        return StrokeRegression(mean, np.full((n, 3), 0.1))

    out = assemble_trajectory([stroke(0, 10, 0.0, 0.4), stroke(20, 30, 0.6, 1.0)], 2.0)
    assert np.all(np.diff(out["t_s"]) > 0)
    down = out[out["contact"]]
    np.testing.assert_allclose(np.diff(down["t_s"].to_numpy())[:10], 0.01)
    up = out[~out["contact"]]
    assert (up["force_n"] == 0).all() and len(up) > 0 and up["x_sd_mm"].isna().all()
    assert up["x_mm"].between(10, 20).all() and np.all(np.diff(up["x_mm"]) > 0)
    assert out["t_s"].iloc[0] == 0.0


def test_csv_has_the_published_format_and_reads_back(tmp_path):
    s = StrokeRegression(np.column_stack([np.linspace(1, 2, 30), np.linspace(3, 4, 30), np.full(30, -0.2),
                                          np.linspace(0, 1, 30)]), np.zeros((30, 3)))
    traj = assemble_trajectory([s], 0.5)
    assert (traj["force_n"] >= 0).all()
    main, side = write_trajectory("A_Uppercase", traj, tmp_path)
    assert main.read_text().splitlines()[0] == "Character,x (mm),y (mm),Force (N),Time (s),Contact (Yes/No)"
    back = read_generated_file(main)
    assert len(back) == len(traj) and back["contact"].all()
    np.testing.assert_allclose(back["x_mm"], traj["x_mm"], atol=5e-5)
    assert side.parent.name == "gmr_sd"
    assert trajectory_csv("A_Uppercase", traj) == main.read_text()


@pytest.mark.slow
def test_learning_one_character_is_reproducible(dataset_dir, tmp_path):
    frame = read_demonstration_file(dataset_dir / "human" / "T_Lowercase.csv")
    first, second = learn_character(frame), learn_character(frame)
    assert trajectory_csv("T_Lowercase", first.trajectory) == trajectory_csv("T_Lowercase", second.trajectory)
    assert first.n_strokes == 2 and len(first.mixtures) == 2
    kmeans = learn_character(frame, config=LearnerConfig(init="kmeans", seed=3))
    assert kmeans.n_strokes == 2


@pytest.fixture(scope="module")
def retrained_all(demonstrations):
    learned = learn_characters(demonstrations, jobs=2)
    frames = pd.concat([item.tidy_trajectory() for item in learned], ignore_index=True)
    return learned, frames


@pytest.mark.slow
def test_retrained_set_is_within_the_authors_seed_spread(retrained_all, generated):
    _, frames = retrained_all
    table = compare_sets(frames, generated)
    summary = comparison_summary(table)
    assert summary["n_characters"] == 52
    assert summary["same_stroke_count"] == 52
    assert summary["median"]["dx_mean_mm"] < 0.6
    assert summary["median"]["dy_mean_mm"] < 0.6
    assert summary["median"]["dforce_mean_n"] < 0.06
    assert summary["median_abs_duration_difference_s"] < 0.2


@pytest.mark.slow
def test_cli_learn_json_and_a_retrained_set_for_tables(dataset_dir, tmp_path, capsys):
    from hlstudy.cli import main

    base = ["--root", str(SHIPPED), "--data-dir", str(dataset_dir)]
    assert main([*base, "learn", "--char", "E_upper", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert set(payload) == {"char_id", "selected", "avg_duration_s", "n_strokes", "training"}
    assert payload["char_id"] == "E_Uppercase" and len(payload["selected"]) == 21 and len(payload["training"]) == 10
    assert main([*base, "learn", "--char", "O_Lowercase", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "RL_O_Lowercase.csv").is_file() and (tmp_path / "gmr_sd" / "RL_O_Lowercase_gmr_sd.csv").is_file()
    capsys.readouterr()
    assert main([*base, "tables", "--generated", str(tmp_path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["table2"]["n_trajectories"] == 1
    assert main([*base, "features", "--generated-dir", str(tmp_path), "--out", str(tmp_path / "features")]) == 0
    features = pd.read_csv(tmp_path / "features" / "features_generated.csv")
    assert features["char_id"].tolist() == ["O_Lowercase"] and features["humanlike_distance"].notna().all()
