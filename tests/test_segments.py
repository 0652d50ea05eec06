"""Many strokes at once give the numbers of one stroke at a time, to the bit (issue 27: the
feature table's flat-array rewrite).  The one-at-a-time references are numpy's own
``np.sum`` / ``np.interp`` and the package's 1-D functions."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hlstudy.kinematics.derivatives import (
    savgol_derivatives,
    savgol_segments,
    to_uniform_clock,
    to_uniform_clock_segments,
)
from hlstudy.kinematics.powerlaw import fit_power_law, fit_power_law_segments, usable_samples, usable_samples_segments
from hlstudy.kinematics.segments import (
    bounds_of,
    equal_length_groups,
    segment_extremes,
    segment_sums,
    select_segments,
)
from hlstudy.kinematics.smoothness import dimensionless_jerk, ldlj_segments, sparc, sparc_segments
from hlstudy.kinematics.strokes import contact_stroke_index, human_stroke_index

_LENGTHS = st.lists(st.integers(0, 260), min_size=1, max_size=40)


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal to the bit, NaN where NaN."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and bool(np.all((a == b) | (np.isnan(a) & np.isnan(b))))


def _pieces(values: np.ndarray, bounds: np.ndarray) -> list[np.ndarray]:
    return [values[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


@settings(max_examples=60, deadline=None)
@given(_LENGTHS, st.integers(0, 2 ** 32 - 1))
def test_segment_sums_are_numpy_sums_to_the_bit(lengths, seed):
    bounds = bounds_of(np.array(lengths))
    values = np.random.default_rng(seed).normal(0, 1e3, int(bounds[-1]))
    assert _same(segment_sums(values, bounds), [p.sum() for p in _pieces(values, bounds)])
    assert _same(segment_extremes(values, bounds), [p.max() if p.size else np.nan for p in _pieces(values, bounds)])
    groups = list(equal_length_groups(np.array(lengths)))
    assert sorted(m for members, _ in groups for m in members.tolist()) == list(range(len(lengths)))
    assert all((np.array(lengths)[members] == n).all() for members, n in groups)


def test_select_segments_keeps_each_segment_in_place():
    keep = np.array([True, False, False, False, True, True])
    positions, bounds = select_segments(np.array([0, 2, 3, 3, 6]), keep)
    assert positions.tolist() == [0, 4, 5] and bounds.tolist() == [0, 1, 1, 1, 3]


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(5, 300), min_size=1, max_size=30), st.integers(0, 2 ** 32 - 1),
       st.sampled_from([5, 11, 21]))
def test_savgol_of_many_segments_is_savgol_of_each(lengths, seed, window):
    lengths = [max(n, window) for n in lengths]
    bounds = bounds_of(np.array(lengths))
    signals = np.random.default_rng(seed).normal(size=(2, int(bounds[-1]))).cumsum(axis=1)
    together = savgol_segments(signals, bounds, window)
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        assert _same(together[:, :, a:b], savgol_derivatives(signals[:, a:b], window))


def test_savgol_refuses_a_segment_shorter_than_its_window():
    with pytest.raises(ValueError, match="signal length 7"):
        savgol_segments(np.zeros((2, 30)), np.array([0, 7, 30]), 21)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(2, 120), min_size=1, max_size=25), st.integers(0, 2 ** 32 - 1))
def test_the_uniform_clock_of_many_strokes_is_np_interp_of_each(lengths, seed):
    rng = np.random.default_rng(seed)
    # 40 Hz stamps with jitter and repeated stamps, each stroke starting anywhere.
    steps = [np.where(rng.random(n) < 0.15, 0.0, rng.uniform(0.018, 0.034, n)) for n in lengths]
    t = np.concatenate([rng.uniform(0, 100) + np.cumsum(s) - s[0] for s in steps])
    values = [rng.normal(size=t.size) for _ in range(3)]
    bounds = bounds_of(np.array(lengths))
    together, grid_bounds = to_uniform_clock_segments(t, values, bounds, 100.0)
    for i, (a, b) in enumerate(zip(bounds[:-1], bounds[1:], strict=True)):
        _, alone = to_uniform_clock(t[a:b], [v[a:b] for v in values], 100.0)
        for channel in range(3):
            assert _same(together[channel][grid_bounds[i]:grid_bounds[i + 1]], alone[channel])


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(0, 400), min_size=1, max_size=30), st.integers(0, 2 ** 32 - 1))
def test_smoothness_and_power_law_of_many_segments_are_those_of_each(lengths, seed):
    rng = np.random.default_rng(seed)
    bounds = bounds_of(np.array(lengths))
    speed = np.abs(rng.normal(size=int(bounds[-1])).cumsum()) + rng.choice([0.0, 1.0])
    curv = np.exp(rng.normal(0, 2, speed.size))
    pieces = list(zip(_pieces(speed, bounds), _pieces(curv, bounds), strict=True))
    assert _same(sparc_segments(speed, bounds, 100.0), [sparc(v, 100.0) for v, _ in pieces])
    ldlj = ldlj_segments(speed, bounds, 100.0)
    jerk = [dimensionless_jerk(v, 100.0) for v, _ in pieces]
    assert _same(ldlj, [-np.log(-j) if np.isfinite(j) and abs(j) >= 1e-6 else np.nan for j in jerk])
    assert usable_samples_segments(speed, curv, bounds, 100.0).tolist() == [
        k for v, c in pieces for k in usable_samples(v, c, 100.0).tolist()]
    fits = fit_power_law_segments(speed + 0.5, curv, bounds)
    for i, (v, c) in enumerate(pieces):
        one = fit_power_law(v + 0.5, c)
        assert _same([fits.beta[i], fits.k[i], fits.r2[i], fits.ci_low[i], fits.ci_high[i]],
                     [one.beta, one.k, one.r2, *one.ci95]) and fits.reason[i] == one.reason and fits.n[i] == one.n


def test_the_power_law_fit_is_ordinary_least_squares():
    # A second implementation: numpy's least squares and the textbook R^2 and t interval.
    from scipy import stats

    rng = np.random.default_rng(4)
    curv = np.exp(rng.uniform(-4, 0, 300))
    speed = 2.5 * curv ** -0.3 * np.exp(rng.normal(0, 0.2, 300))
    fit = fit_power_law(speed, curv)
    reference = stats.linregress(np.log(curv), np.log(speed))
    half = stats.t.ppf(0.975, 298) * reference.stderr
    assert fit.beta == pytest.approx(reference.slope, rel=1e-12)
    assert fit.k == pytest.approx(np.exp(reference.intercept), rel=1e-12)
    assert fit.r2 == pytest.approx(reference.rvalue ** 2, rel=1e-12)
    assert fit.ci95 == pytest.approx((reference.slope - half, reference.slope + half), rel=1e-12)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(1, 40), min_size=1, max_size=10), st.integers(0, 2 ** 32 - 1))
def test_stroke_numbers_of_many_trajectories_are_those_of_each(lengths, seed):
    rng = np.random.default_rng(seed)
    bounds = bounds_of(np.array(lengths))
    x, y = rng.uniform(0, 30, (2, int(bounds[-1])))
    force, contact = rng.uniform(0, 1.5, x.size), rng.random(x.size) < 0.7
    assert human_stroke_index(x, y, force, bounds=bounds).tolist() == [
        s for a, b in zip(bounds[:-1], bounds[1:], strict=True) for s in human_stroke_index(x[a:b], y[a:b], force[a:b])]
    assert contact_stroke_index(contact, bounds).tolist() == [
        s for a, b in zip(bounds[:-1], bounds[1:], strict=True) for s in contact_stroke_index(contact[a:b])]
