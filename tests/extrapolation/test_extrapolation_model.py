"""The whole paper method on closed-form signals (Eq. 1-20)."""

import numpy as np
import pytest
from scipy import signal as sps
from scipy import stats

from teleweld.extrapolation import (
    AmplitudeCorrection,
    ExtrapolationParams,
    InsufficientDataError,
    amplitude_correction,
    fit_linear_direction,
    make_method,
    paper_method,
    period_extremes,
)

T = 0.004
N = 3750  # a 15 s fit window at 250 Hz (ExtrapolationParams.fit_window_samples)
HELD = np.array([12.0, 0.0, 0.0, 1.5, -2.0, 90.0])


def _poses(y, z):
    poses = np.tile(HELD, (len(y), 1))
    poses[:, 1] = y
    poses[:, 2] = z
    return poses


def _time(n=N):
    return (np.arange(n) - (n - 1)) * T  # 0 at the activation sample


def test_linear_fit_equals_scipy_linregress_and_slope_is_within_its_error():
    rng = np.random.default_rng(7)
    t = _time()
    sigma = 1.0
    y = 3.0 + 1.8 * t + rng.normal(0, sigma, N)
    fit = fit_linear_direction(y, T)
    oracle = stats.linregress(t, y)
    assert fit.slope == pytest.approx(oracle.slope, rel=1e-10)
    assert fit.intercept == pytest.approx(oracle.intercept, rel=1e-10, abs=1e-10)
    slope_error = sigma / np.sqrt(np.sum((t - t.mean()) ** 2))
    assert abs(fit.slope - 1.8) < 4 * slope_error
    np.testing.assert_allclose(fit.residual, y - (oracle.intercept + oracle.slope * t), atol=1e-9)


def test_line_with_white_noise_is_a_line_and_its_slope_is_right():
    rng = np.random.default_rng(11)
    t = _time()
    y = 40.0 + 10.0 * t + rng.normal(0, 2.5, N)  # the paper's 10 mm/s and 2.5 mm tremor
    z = -5.0 + 0.5 * t + rng.normal(0, 2.5, N)
    model = paper_method().fit(_poses(y, z))
    assert model.mode == "line"
    for name, slope in (("y", 10.0), ("z", 0.5)):
        axis = model.axis(name)
        assert axis.mode == "line"
        assert axis.residual_rms_mm == pytest.approx(2.5, rel=0.05)
        slope_error = 2.5 / np.sqrt(np.sum((t - t.mean()) ** 2))
        assert abs(axis.linear.slope - slope) < 4 * slope_error


def test_paper_line_mode_jumps_by_the_last_residual():
    # Eq. (3) continues the line from the line itself (SPEC: a weak point --method paper keeps).
    rng = np.random.default_rng(5)
    t = _time()
    y = 2.0 * t + rng.normal(0, 1.0, N)
    model = paper_method().fit(_poses(y, 1.0 * t))
    slope, intercept = np.polyfit(t, y, 1)
    assert model.sample(0)[1] == pytest.approx(intercept, abs=1e-9)
    assert model.sample(1)[1] - y[-1] == pytest.approx(intercept + slope * T - y[-1], abs=1e-9)


SHAPES = {
    "sine": lambda phase: np.sin(2 * np.pi * phase),
    "triangle": lambda phase: sps.sawtooth(2 * np.pi * phase + np.pi / 2, 0.5),
    "two-harmonic": lambda phase: 0.8 * np.sin(2 * np.pi * phase) + 0.4 * np.cos(4 * np.pi * phase),
}


@pytest.mark.parametrize("shape", sorted(SHAPES))
@pytest.mark.parametrize("period_s", [1.0, 1.3])
def test_periodic_pattern_is_found_and_continued(shape, period_s):
    rng = np.random.default_rng(hash(shape) % 1000)
    amplitude, noise = 6.0, 0.1
    t_all = np.concatenate([_time(), np.arange(1, 2001) * T])  # window, then 8 s of truth

    def truth(t):
        return 0.8 * t + amplitude * SHAPES[shape](t / period_s)

    y = truth(t_all[:N]) + rng.normal(0, noise, N)
    z = 1.5 * t_all[:N] + rng.normal(0, noise, N)
    model = paper_method().fit(_poses(y, z))
    assert model.mode == "pattern"
    axis = model.axis("y")
    assert axis.mode == "pattern"
    assert abs(axis.period.lag - period_s / T) <= 1
    assert model.axis("z").mode == "line"
    k = np.arange(1, 2001)
    future = model.horizon(k)
    expected = truth(t_all[N:])
    # Over the next two periods the continuation follows the truth. Error budget: a 1-sample
    # period error (phase slip of 2 samples after two periods, slope 2*pi*A/P per period) plus
    # the tremor at the supporting points, plus the spline's own error on a triangle's corners.
    two = k <= 2 * period_s / T
    slip = amplitude * 2 * np.pi * 2 / (period_s / T) * (4 if shape == "triangle" else 1)
    spline_error = 0.12 * amplitude if shape == "triangle" else 0.02 * amplitude
    bound = slip + spline_error + 4 * noise
    assert np.sqrt(np.mean((future[two, 1] - expected[two]) ** 2)) < bound
    # x and the angles hold their last value.
    np.testing.assert_array_equal(future[:, [0, 3, 4, 5]], np.tile(HELD[[0, 3, 4, 5]], (k.size, 1)))


def test_no_position_jump_at_the_first_extrapolated_sample():
    rng = np.random.default_rng(2)
    t = _time()
    period = 1.2
    y = 0.5 * t + 7.0 * np.sin(2 * np.pi * t / period) + rng.normal(0, 0.3, N)
    z = 1.0 * t + 5.0 * np.cos(2 * np.pi * t / period) + rng.normal(0, 0.3, N)
    poses = _poses(y, z)
    model = paper_method().fit(poses)
    assert [model.axis(a).mode for a in ("y", "z")] == ["pattern", "pattern"]
    np.testing.assert_allclose(model.sample(0), poses[-1], atol=1e-9)
    # One cycle's travel at the pattern's top speed, plus the blend's own first decay step.
    top_speed = np.hypot(0.5 + 7.0 * 2 * np.pi / period, 1.0 + 5.0 * 2 * np.pi / period)
    step = np.hypot(*(model.sample(1) - poses[-1])[1:3])
    assert step <= top_speed * T + 0.02 * 4 * 0.3 * 2


def test_ten_minutes_of_samples_without_drift_or_nan():
    t = _time()
    period_samples = 300
    y = 0.3 * t + 5.0 * np.sin(2 * np.pi * t / (period_samples * T))
    z = 2.0 * t + 2.0 * np.sin(4 * np.pi * t / (period_samples * T))
    model = paper_method().fit(_poses(y, z))
    lag = model.axis("y").period.lag
    k = np.arange(0, int(600 / T) + 1)
    out = model.horizon(k)
    assert np.all(np.isfinite(out))
    # Past the blend, one period later is the same point shifted by the travel: no drift.
    late = k[-5000 : -int(lag)]
    shifted = model.horizon(late + lag) - model.horizon(late)
    travel = np.array([0.3, 2.0]) * lag * T
    for column, axis in zip((1, 2), ("y", "z"), strict=True):
        slope = model.axis(axis).linear.slope * lag * T
        np.testing.assert_allclose(shifted[:, column], slope, atol=1e-6)
    assert travel[0] == pytest.approx(model.axis("y").linear.slope * lag * T, rel=0.01)
    # The scalar path gives the same poses as the vectorised one, anywhere in the ten minutes.
    buffer = np.empty(6)
    for index in np.random.default_rng(0).integers(0, k.size, 50):
        model.sample_into(float(k[index]), buffer)
        np.testing.assert_allclose(buffer, out[index], rtol=0, atol=1e-7)


def test_amplitude_correction_gives_the_measured_extremes():
    # Residual: three periods of 4 sin; spline: a sine of amplitude 2 around 0.5.
    period = 250
    k = np.arange(3 * period + 1)
    residual = 4.0 * np.sin(2 * np.pi * k / period + 0.3)
    maxima, minima = period_extremes(residual, float(period), 3)
    np.testing.assert_allclose(maxima, 4.0, atol=4.0 * (1 - np.cos(np.pi / period)))
    np.testing.assert_allclose(minima, -4.0, atol=4.0 * (1 - np.cos(np.pi / period)))
    correction = amplitude_correction(residual, float(period), 2.5, -1.5, 3)
    assert isinstance(correction, AmplitudeCorrection)
    # Closed form: extremes ±4 (to the sampling error), spline from -1.5 to 2.5, so
    # g = 8 / 4 = 2 and, by SPEC's erratum o = mu_max - g max S, o = 4 - 2 * 2.5 = -1.
    sampling = 4.0 * (1 - np.cos(np.pi / period))
    assert correction.gain == pytest.approx(2.0, abs=2 * sampling / 4.0)
    assert correction.offset == pytest.approx(-1.0, abs=3 * sampling)
    assert correction.mu_max == pytest.approx(4.0, abs=sampling)
    assert correction.mu_min == pytest.approx(-4.0, abs=sampling)
    with pytest.raises(InsufficientDataError, match="the amplitude needs the last 3"):
        period_extremes(residual[:600], float(period), 3)


def test_too_little_data_says_how_much_there_is_and_is_needed():
    t = _time(1000)
    # 1000 samples of 4 ms are 4 s; 15 s of 4 ms samples are 3750 (both counts agree).
    with pytest.raises(
        InsufficientDataError,
        match=r"1000 samples \(4 s at 4 ms\) of data .* needs 3750 samples \(15 s at 4 ms\)",
    ):
        paper_method().fit(_poses(np.sin(t), t))
    exactly = _time(3750)  # a recording of exactly 15 s at 250 Hz fills the window
    assert paper_method().fit(_poses(np.sin(exactly), exactly)).mode in ("line", "pattern")


def test_pattern_too_slow_for_three_periods_in_the_window_is_refused():
    t = _time()
    y = 8.0 * np.sin(2 * np.pi * t / 6.0)  # a 6 s period: 2.5 periods in 15 s
    with pytest.raises(InsufficientDataError, match=r"axis y: .*periods"):
        paper_method().fit(_poses(y, 0.0 * t))


def test_nan_in_the_window_is_rejected():
    t = _time()
    poses = _poses(np.sin(t), t)
    poses[100, 2] = np.nan
    with pytest.raises(ValueError, match="finite"):
        paper_method().fit(poses)


def test_default_parameters_are_the_papers_table_1():
    p = ExtrapolationParams()
    assert (p.sample_time, p.support_points, p.acf_horizon) == (0.004, 10, 2000)
    assert (p.blend_decay, p.rotation_blend, p.orientation_error_max) == (0.02, 6.623e-3, 0.2)
    assert (p.tremor_threshold_mm, p.fit_window_s, p.amplitude_periods) == (3.0, 15.0, 3)


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("sample_time", 0.0, r"sample_time must be in \(0, 1\]"),
        ("support_points", 2, r"support_points must be in \[3, 1000\]"),
        ("support_points", 10.5, "support_points must be an integer"),
        ("acf_horizon", True, "acf_horizon must be an integer"),
        ("tremor_threshold_mm", "3", "tremor_threshold_mm must be a number"),
        ("acf_horizon", 1, r"acf_horizon must be in \[4, "),
        ("tremor_threshold_mm", -1.0, r"tremor_threshold_mm must be in \[0, 1000\]"),
        ("fit_window_s", float("nan"), r"fit_window_s must be in \(0, 3600\]"),
        ("blend_decay", 0.0, r"blend_decay must be in \(0, 10\]"),
        ("rotation_blend", 1.5, r"rotation_blend must be in \(0, 1\]"),
        ("orientation_error_max", -0.2, r"orientation_error_max must be in \(0, "),
        ("probe_spacing", 0, r"probe_spacing must be in \[1, 1000\]"),
        ("amplitude_periods", 0, r"amplitude_periods must be in \[1, 100\]"),
    ],
)
def test_invalid_parameters_name_the_parameter_and_range(name, value, message):
    with pytest.raises(ValueError, match=message):
        ExtrapolationParams(**{name: value})


def test_unknown_method_lists_the_known_ones():
    with pytest.raises(ValueError, match=r"unknown method 'magic'; choose one of .*paper"):
        make_method("magic")
