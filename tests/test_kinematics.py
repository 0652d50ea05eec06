"""Smoothness, power law, strokes and derivatives against published values and hand cases."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.signal import savgol_filter

from hlstudy.kinematics.derivatives import savgol_derivatives, stroke_kinematics, to_uniform_clock
from hlstudy.kinematics.powerlaw import curvature, fit_power_law, usable_samples
from hlstudy.kinematics.smoothness import dimensionless_jerk, ldlj, sparc
from hlstudy.kinematics.strokes import contact_stroke_index, human_stroke_index

FS = 100.0
GAUSSIAN_T = np.arange(-1, 1, 1 / FS)
GAUSSIAN = np.exp(-5 * GAUSSIAN_T ** 2)


def test_reference_values_of_balasubramanian_2015():
    assert sparc(GAUSSIAN, FS) == pytest.approx(-1.41403, abs=1e-4)
    assert dimensionless_jerk(GAUSSIAN, FS) == pytest.approx(-335.74684, abs=1e-4)
    assert ldlj(GAUSSIAN, FS) == pytest.approx(-5.81636, abs=1e-4)


def test_minimum_jerk_movement_has_the_textbook_dimensionless_jerk():
    # Hogan & Sternad (2009): D^5 / L^2 * integral jerk^2 = 720 for a minimum-jerk reach.
    # From speed with the peak (1.875 L / D) as the amplitude this is 720 / 1.875^2.
    fs, duration, length = 2000.0, 1.0, 1.0
    tau = np.arange(0, duration, 1 / fs) / duration
    speed = 30 * tau ** 2 * (1 - tau) ** 2 * length / duration
    # The second difference drops one sample at each end, where this movement's jerk is
    # largest: 2 * 60^2 / fs = 3.6 of the 720 at 2 kHz, i.e. -0.5 %.
    assert -dimensionless_jerk(speed, fs) == pytest.approx((720 - 2 * 60 ** 2 / fs) / 1.875 ** 2, rel=1e-4)


@given(st.floats(0.01, 1000.0))
@settings(max_examples=25, deadline=None)
def test_smoothness_does_not_depend_on_amplitude(scale):
    assert sparc(scale * GAUSSIAN, FS) == pytest.approx(sparc(GAUSSIAN, FS), rel=1e-9)
    assert ldlj(scale * GAUSSIAN, FS) == pytest.approx(ldlj(GAUSSIAN, FS), rel=1e-9)


def test_a_tremor_is_less_smooth_than_a_single_bell():
    tremor = GAUSSIAN * (1 + 0.2 * np.sin(2 * np.pi * 6 * GAUSSIAN_T))
    assert sparc(tremor, FS) < sparc(GAUSSIAN, FS)
    assert ldlj(tremor, FS) < ldlj(GAUSSIAN, FS)


def _powerlaw_of(x: np.ndarray, y: np.ndarray):
    kin = stroke_kinematics(np.arange(x.size) / FS, x, y, np.ones_like(x), uniform=True)
    curv = curvature(kin.vx, kin.vy, kin.ax, kin.ay)
    keep = usable_samples(kin.speed, curv, FS)
    return fit_power_law(kin.speed[keep], curv[keep])


def test_harmonic_ellipse_obeys_the_one_third_law():
    t = np.arange(0, 4, 1 / FS)
    fit = _powerlaw_of(25 * np.cos(np.pi * t), 8 * np.sin(np.pi * t))
    assert fit.beta == pytest.approx(-1 / 3, abs=0.01)
    assert fit.r2 > 0.99
    assert fit.ci95[0] < fit.beta < fit.ci95[1]
    assert fit.n > 300


def test_constant_speed_ellipse_has_exponent_zero():
    phase = np.linspace(0, 4 * np.pi, 200001)
    x, y = 25 * np.cos(phase), 8 * np.sin(phase)
    arc = np.concatenate([[0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    s = np.arange(0, arc[-1], 40.0 / FS)  # 40 mm/s
    fit = _powerlaw_of(np.interp(s, arc, x), np.interp(s, arc, y))
    assert fit.beta == pytest.approx(0.0, abs=0.01)


def test_circle_gives_no_fit_and_says_why():
    t = np.arange(0, 3, 1 / FS)
    fit = _powerlaw_of(10 * np.cos(2 * np.pi * t / 3), 10 * np.sin(2 * np.pi * t / 3))
    assert np.isnan(fit.beta) and "curvature nearly constant" in fit.reason
    short = fit_power_law(np.ones(5), np.linspace(0.1, 1, 5))
    assert np.isnan(short.beta) and "too few" in short.reason


def test_pen_lift_needs_both_a_jump_and_a_light_landing():
    x = np.array([0.0, 1, 7, 8, 20, 21])
    force = np.array([1.0, 1, 0.5, 1, 1.2, 1])
    # 1 -> 7 is a jump landing at 0.5 N: a lift; 8 -> 20 is a jump at 1.2 N: a fast firm move
    assert human_stroke_index(x, np.zeros(6), force).tolist() == [0, 0, 1, 1, 1, 1]
    assert contact_stroke_index(np.array([False, True, True, False, False, True])).tolist() == [-1, 0, 0, -1, -1, 1]


@given(st.integers(9, 120), st.sampled_from([5, 7, 9, 21]), st.integers(0, 2**31 - 1))
@settings(max_examples=40, deadline=None)
def test_fast_savgol_equals_scipy(n, window, seed):
    if window > n:
        window = n if n % 2 else n - 1
    signal = np.random.default_rng(seed).normal(size=(2, n)).cumsum(axis=1)
    ours = savgol_derivatives(signal, window, 3, FS)
    for deriv in range(3):
        for row in range(2):
            expected = savgol_filter(signal[row], window, 3, deriv=deriv, delta=1 / FS, mode="interp")
            np.testing.assert_allclose(ours[row, deriv], expected, rtol=1e-8, atol=1e-6)


def test_uniform_clock_interpolates_and_averages_repeated_stamps():
    t, (v,) = to_uniform_clock(np.array([0.0, 0.025, 0.025, 0.05]), [np.array([0.0, 1.0, 3.0, 4.0])], 100.0)
    np.testing.assert_allclose(t, [0, 0.01, 0.02, 0.03, 0.04, 0.05])
    np.testing.assert_allclose(v, [0, 0.8, 1.6, 2.4, 3.2, 4.0])


def test_straight_line_at_constant_speed_is_exact():
    t = np.arange(0, 1, 1 / FS)
    kin = stroke_kinematics(t, 3 + 30 * t, 4 + 40 * t, np.ones_like(t), uniform=True)
    np.testing.assert_allclose(kin.speed, 50.0)
    np.testing.assert_allclose(kin.ax, 0.0, atol=1e-8)


def test_smoothed_noise_obeys_a_power_law_too():
    # Maoz et al. (2005): the reason the report shows a noise baseline beside the data.
    from hlstudy.kinematics.powerlaw import noise_baseline

    walk = noise_baseline("random_walk", n_trajectories=60)
    white = noise_baseline("white", n_trajectories=60)
    assert -0.35 < walk["beta_median"] < -0.2 and walk["r2_median"] > 0.3
    assert -0.3 < white["beta_median"] < -0.1
    assert noise_baseline("white", n_trajectories=10) == noise_baseline("white", n_trajectories=10)


@settings(max_examples=60, deadline=None)
@given(st.integers(5, 41).map(lambda w: w | 1), st.integers(2, 4), st.integers(0, 2),
       st.sampled_from([0.01, 0.025, 1.0]), st.data())
def test_savgol_weights_are_scipys_to_the_bit(window, polyorder, deriv, delta, data):
    from scipy.signal import savgol_coeffs

    from hlstudy.kinematics.derivatives import savgol_weights

    polyorder = min(polyorder, window - 1)
    pos = data.draw(st.integers(0, window - 1))
    expected = savgol_coeffs(window, polyorder, deriv=deriv, delta=delta, pos=pos, use="dot")
    assert np.array_equal(savgol_weights(window, polyorder, deriv, delta, pos), expected)


signals = st.one_of(
    st.lists(st.floats(-5, 5, allow_nan=False, width=32), max_size=80).map(np.array),
    # plateaus: few distinct levels, so that flat tops, flat shoulders and flat ends abound
    st.lists(st.integers(0, 4), max_size=80).map(lambda v: np.array(v, dtype=float)),
)


@settings(max_examples=400, deadline=None)
@given(signals, st.floats(0, 6))
def test_peaks_and_prominences_are_scipys(x, min_prominence):
    from scipy.signal import find_peaks

    from hlstudy.kinematics.peaks import count_prominent_peaks, local_maxima, peak_prominences

    expected, properties = find_peaks(x, prominence=0)
    assert np.array_equal(local_maxima(x), expected)
    assert np.array_equal(peak_prominences(x, expected), properties["prominences"])
    assert count_prominent_peaks(x, min_prominence) == len(find_peaks(x, prominence=min_prominence)[0])


def test_a_speed_peak_needs_its_prominence_on_both_sides():
    from hlstudy.kinematics.peaks import count_prominent_peaks, peak_prominences

    # 5 rises 1 above the dip to 4 on its right, 6 is the highest, the last bump rises 2 above the 1 before it
    speed = np.array([0, 5, 4, 6, 1, 3, 0.])
    assert peak_prominences(speed, np.array([1, 3, 5])).tolist() == [1.0, 6.0, 2.0]
    assert count_prominent_peaks(speed, 1.5) == 2 and count_prominent_peaks(speed, 6.5) == 0


def test_no_command_imports_scipy_signal_or_stats():
    """The features and link commands' imports: scipy.signal pulls in scipy.stats (1-2 s)."""
    import subprocess
    import sys

    code = ("import sys, hlstudy.kinematics.features, hlstudy.products.features, hlstudy.cli.main; "
            "print(sorted(m for m in sys.modules if m.startswith(('scipy.signal', 'scipy.stats'))))")
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout == "[]\n"


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(signals, st.floats(0, 6)), max_size=40), st.integers(1, 50))
def test_peaks_counted_many_at_a_time_are_counted_as_one_at_a_time(cases, group):
    from scipy.signal import find_peaks

    from hlstudy.kinematics.peaks import count_prominent_peaks_many

    signals_, limits = [x for x, _ in cases], np.array([m for _, m in cases])
    expected = [len(find_peaks(x, prominence=m)[0]) for x, m in cases]
    assert count_prominent_peaks_many(signals_, limits, group=group).tolist() == expected
