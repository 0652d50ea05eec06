"""The fast paths give the numbers of the paths they replace (issues 16 and 27): the stacked
EM, the feature table of every stroke at once, and every computation run in worker processes."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hlstudy as hl


def test_the_stacked_em_is_scikit_learns_on_a_real_stroke(monkeypatch):
    from sklearn.mixture import GaussianMixture

    import hlstudy.learning.pipeline as learning
    from hlstudy.learning.gmr import REG_COVAR, TOL, expectation_maximisation, fit_mixture, time_binned_init

    seen = []
    monkeypatch.setattr(learning, "fit_mixture", lambda data, *a, **k: seen.append(data) or fit_mixture(data, *a, **k))
    learning.learn_character(hl.load_demonstrations(characters=["S_Lowercase"]))
    data = seen[0]
    w, m, p = time_binned_init(data, 20)
    ours = expectation_maximisation(data, w, m, p)
    theirs = GaussianMixture(20, reg_covar=REG_COVAR, tol=TOL, max_iter=100, weights_init=w, means_init=m,
                             precisions_init=p).fit(data)
    assert ours.n_iter == theirs.n_iter_ and ours.converged == theirs.converged_
    assert ours.means == pytest.approx(theirs.means_, abs=1e-8)
    assert ours.covariances == pytest.approx(theirs.covariances_, abs=1e-8)
    assert ours.weights == pytest.approx(theirs.weights_, abs=1e-10)


def _a_stroke_at_a_time(frame: pd.DataFrame) -> tuple[list[dict], list[dict]]:
    """Stroke rows and trajectory numbers from the 1-D functions, one stroke at a time (the
    computation the feature table did before it took every stroke at once)."""
    from hlstudy.data.demonstrations import TRAJECTORY_KEYS, continuous_time
    from hlstudy.kinematics.derivatives import stroke_kinematics
    from hlstudy.kinematics.peaks import count_prominent_peaks
    from hlstudy.kinematics.powerlaw import curvature, fit_power_law, usable_samples
    from hlstudy.kinematics.smoothness import ldlj, sparc
    from hlstudy.kinematics.strokes import human_stroke_index

    clock = continuous_time(frame).to_numpy()
    strokes, trajectories = [], []
    for _, rows in frame.groupby(TRAJECTORY_KEYS, observed=True, sort=True).indices.items():
        t, x, y, f = clock[rows], *(frame[c].to_numpy(float)[rows] for c in ("x_mm", "y_mm", "force_n"))
        number = human_stroke_index(x, y, f)
        pooled_v, pooled_c, force, speed = [], [], [], []
        for s in np.unique(number):
            i = number == s
            still = np.ptp(x[i]) <= 0.077 + 1e-9 and np.ptp(y[i]) <= 0.077 + 1e-9
            kin = None if still or i.sum() < 2 else stroke_kinematics(t[i], x[i], y[i], f[i])
            if kin is None:
                strokes.append({"still": still, "n_samples_100hz": 0})
                continue
            v, c = kin.speed, curvature(kin.vx, kin.vy, kin.ax, kin.ay)
            keep = usable_samples(v, c, kin.fs)
            fit = fit_power_law(v[keep], c[keep])
            strokes.append({"still": still, "n_samples_100hz": v.size, "peak_speed_mm_s": v.max(),
                            "speed_peaks": count_prominent_peaks(v, 0.1 * v.max()), "ldlj": ldlj(v, kin.fs),
                            "sparc": sparc(v, kin.fs), "powerlaw_beta": fit.beta, "powerlaw_r2": fit.r2,
                            "powerlaw_n": fit.n})
            pooled_v.append(v[keep])
            pooled_c.append(c[keep])
            force.append(kin.force)
            speed.append(v)
        pooled = fit_power_law(np.concatenate(pooled_v), np.concatenate(pooled_c))
        trajectories.append({"powerlaw_beta": pooled.beta, "force_mean_n": f.mean(), "force_var_n2": f.var(ddof=1),
                             "force_speed_r": np.corrcoef(np.concatenate(force), np.concatenate(speed))[0, 1]})
    return strokes, trajectories


def test_the_features_of_every_stroke_at_once_are_those_of_a_stroke_at_a_time():
    from hlstudy.kinematics.features import feature_tables

    demos = hl.load_demonstrations(characters=["Q_Uppercase", "i_lower", "B_upper"])
    traj, strokes = feature_tables(demos)
    one_strokes, one_traj = _a_stroke_at_a_time(demos)
    assert len(strokes) == len(one_strokes) and strokes["still"].sum() > 0  # the dots of the i
    for row, one in zip(strokes.to_dict("records"), one_strokes, strict=True):
        for column, value in one.items():  # the same bits
            assert row[column] == value or (np.isnan(row[column]) and np.isnan(value)), (column, row, one)
    for row, one in zip(traj.to_dict("records"), one_traj, strict=True):
        for column, value in one.items():  # the same numbers, by numpy's own mean / var / corrcoef
            assert row[column] == pytest.approx(value, rel=1e-12, abs=1e-15, nan_ok=True), column


def test_link_in_workers_is_the_serial_link():
    features = hl.trajectory_features(hl.load_generated())
    ratings = hl.load_ratings()
    names = ("ldlj", "n_strokes", "force_cv")
    serial = hl.link_features(ratings, features, names=names, draws=100, ordbeta=False)
    parallel = hl.link_features(ratings, features, names=names, draws=100, ordbeta=False, jobs=2)
    pd.testing.assert_frame_equal(serial.table, parallel.table, check_exact=True)


_CELL = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-10 ** 6, 10 ** 6).map(str),
    st.sampled_from(["", " ", "nan", "NA", "n/a", "inf", "-inf", "1e400", "1_000", "0x1f", "1,5", "٣", "+.5", "3.",
                     "\t7 ", "1e-400", "− 2", "1e", ".", "--1", "\u00a01"]),
    st.text(alphabet="0123456789.,eE+-_ x", max_size=8),
)


@pytest.mark.slow
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cells=st.lists(_CELL, min_size=1, max_size=12), decimal_comma=st.booleans())
def test_the_plain_number_fast_path_gives_the_cell_by_cell_result(cells, decimal_comma, monkeypatch):
    from hlstudy.cohorts.formats import text

    values = pd.Series(cells, dtype=object)
    fast = text.parse_numbers(values, decimal_comma)
    with monkeypatch.context() as m:
        m.setattr(text, "_plain_numbers", lambda _values: None)
        slow = text.parse_numbers(values, decimal_comma)
    assert fast[1] == slow[1]
    np.testing.assert_array_equal(fast[0], slow[0])
    if fast[1] is None:  # where the file is accepted, bit for bit the same floats
        assert fast[0].tobytes() == slow[0].tobytes()


def _warn_and_square(value: int) -> int:

    warnings.warn(f"item {value}", RuntimeWarning, stacklevel=1)
    return value * value


def test_warnings_raised_in_workers_reach_the_parent_in_order():

    from hlstudy.parallel import map_in_order

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert map_in_order(_warn_and_square, [3, 1, 2], jobs=2) == [9, 1, 4]
    assert [str(w.message) for w in caught] == ["item 3", "item 1", "item 2"]
    assert {w.category for w in caught} == {RuntimeWarning}


@settings(max_examples=300, deadline=None)
@given(knots=st.lists(st.floats(0.0, 1.0), min_size=2, max_size=40, unique=True),
       seed=st.integers(0, 2 ** 32 - 1), flat=st.booleans(), n_new=st.integers(2, 120))
def test_the_learners_pchip_is_scipys_to_the_bit(knots, seed, flat, n_new):
    from scipy.interpolate import PchipInterpolator

    from hlstudy.learning.preprocess import pchip_resample

    x = np.unique(np.asarray(knots))
    x = x[np.concatenate([[True], np.diff(x) > 1e-6])]  # the learner's knots are at least 1e-8 apart
    if x.size < 2:
        return
    x = (x - x[0]) / (x[-1] - x[0])
    y = np.random.default_rng(seed).standard_normal((x.size, 4)) * 30
    if flat:  # repeated values and zero slopes: PCHIP's special cases
        y[:, 1] = np.round(y[:, 1] / 30)
        y[x.size // 2:, 2] = y[x.size // 2, 2]
    new = np.linspace(0.0, 1.0, n_new)
    assert pchip_resample(x, y, new).tobytes() == PchipInterpolator(x, y, axis=0)(new).tobytes()


def _resampled_with_scipy(t: np.ndarray, x: np.ndarray, y: np.ndarray, force: np.ndarray) -> np.ndarray:
    """One demonstration resampled a stroke at a time with scipy's PCHIP, np.unique and np.cumsum
    (the learner's step 1 as the published pipeline states it)."""
    from scipy.interpolate import PchipInterpolator

    from hlstudy.kinematics.strokes import human_stroke_index
    from hlstudy.learning.preprocess import stroke_sample_counts

    stroke = human_stroke_index(x, y, force)
    raw = np.column_stack([x, y, force, t])
    strokes = []
    for s in range(int(stroke.max()) + 1):
        points = raw[stroke == s]
        points = points[np.r_[True, np.sum(np.diff(points[:, :2], axis=0) ** 2, axis=1) > 1e-12]]
        strokes.append(points if len(points) >= 2 else np.vstack([points, points]))
    eps = np.finfo(float).eps
    counts = stroke_sample_counts(np.array([max(np.hypot(*np.diff(p[:, :2], axis=0).T).sum(), eps) for p in strokes]))
    parts = []
    for points, count in zip(strokes, counts, strict=True):
        arc = np.r_[0.0, np.cumsum(np.hypot(*np.diff(points[:, :2], axis=0).T))]
        arc, first = np.unique(arc / max(arc[-1], eps), return_index=True)
        points = points[first]
        if len(arc) < 2:
            arc, points = np.array([0.0, 1.0]), np.vstack([points, points])
        parts.append(PchipInterpolator(arc, points, axis=0)(np.linspace(0.0, 1.0, count)))
    pos = np.vstack(parts)
    pos[:, 3] = pos[:, 3] / max(pos[-1, 3], eps)
    return pos


def test_the_learners_resampling_of_a_whole_character_is_a_demonstration_at_a_time():
    from hlstudy.learning.preprocess import resample_character

    demos = hl.load_demonstrations(characters=["i_lower", "K_Uppercase", "P_lower"])  # dots; clock resets
    for char_id, frame in demos.groupby("char_id", observed=True):
        resampled = resample_character(frame)
        for demo, (_, one) in zip(resampled, frame.groupby(["participant", "repetition"]), strict=True):
            t = one["t_s"].to_numpy() - one["t_s"].min()
            reference = _resampled_with_scipy(t, *(one[c].to_numpy() for c in ("x_mm", "y_mm", "force_n")))
            assert demo.pos.tobytes() == reference.tobytes(), (char_id, demo.participant, demo.repetition)
            assert demo.duration_s == t.max()


@pytest.mark.parametrize("n", [1, 3, 17, 66])
def test_the_selection_distances_by_blocks_are_the_direct_formula_to_the_bit(n):
    from hlstudy.learning.selection import FORCE_WEIGHT, TIME_WEIGHT, pairwise_distances

    stack = np.random.default_rng(n).normal(0, 10, (n, 200, 4))
    pair = stack[:, None] - stack[None, :]  # (n, n, samples, 4): the published formula, all at once
    direct = np.sum(np.sqrt(np.sum(pair[..., :2] ** 2, axis=-1)) + FORCE_WEIGHT * np.abs(pair[..., 2])
                    + TIME_WEIGHT * np.abs(pair[..., 3]), axis=-1)
    assert pairwise_distances(stack).tobytes() == direct.tobytes()
