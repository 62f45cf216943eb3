"""Each metric on a case with a known answer, before it is trusted on the suite."""

import math

import numpy as np
import pytest

from teleweld.evaluate import (
    ActivationTruth,
    activation_jump,
    align_periods,
    analyse_output,
    output_period,
    path_speed_profile_error,
    repeat_misfit,
    shape_error,
    tremor_power_ratio,
)
from teleweld.motion import standard_pattern

T = 0.004


def truth_of(kind, period_s=1.5, width=12.0, speed=2.0, direction=0.0):
    pattern = standard_pattern(kind)
    scale = width / pattern.width_mm if pattern.is_periodic else 1.0
    return ActivationTruth(pattern, period_s, width, speed, direction, scale)


def synthetic_output(truth, *, phase0=0.0, period_s=None, scale=1.0, seconds=30.0):
    """Travel + the (scaled, time-stretched) figure, straight from the pattern's formulas."""
    period_s = truth.period_s if period_s is None else period_s
    t = np.arange(round(seconds / T) + 1) * T
    theta = 2 * math.pi * t / period_s + phase0
    lateral, along = truth.pattern.figure(theta)
    d = np.array(
        [math.sin(math.radians(truth.direction_deg)), math.cos(math.radians(truth.direction_deg))]
    )
    n = np.array([d[1], -d[0]])
    fig = scale * truth.scale * (lateral[:, None] * n + along[:, None] * d)
    return np.array([3.0, -7.0]) + truth.travel_speed_mm_s * t[:, None] * d + fig


@pytest.mark.parametrize("kind", ["zigzag", "christmas-tree", "circle"])
@pytest.mark.parametrize("phase0", [0.0, 0.37, 2.9])
def test_known_phase_shift_gives_zero_shape_error(kind, phase0):
    truth = truth_of(kind)
    a = analyse_output(synthetic_output(truth, phase0=phase0), T)
    error, _ = shape_error(a.period_yz, truth)
    assert error < 2e-3
    assert path_speed_profile_error(a.period_speed, truth, _) < 5e-3


def test_known_scale_gives_known_width_and_shape_error():
    truth = truth_of("zigzag", direction=20.0)
    a = analyse_output(synthetic_output(truth, scale=1.1, phase0=1.0), T)
    assert a.lateral_ptp_mm / truth.width_mm - 1 == pytest.approx(0.10, abs=2e-3)
    # The scaled figure differs from the truth by 0.1 x the figure: RMS(0.1 f)/W.
    theta = np.linspace(0, 2 * math.pi, 4096, endpoint=False)
    lateral, _ = truth.pattern.figure(theta)
    expected = 0.1 * np.sqrt(np.mean(lateral**2)) / truth.width_mm
    error, _ = shape_error(a.period_yz, truth)
    assert error == pytest.approx(expected, rel=0.02)


@pytest.mark.parametrize("stretch", [0.95, 1.0, 1.05])
def test_known_period_stretch_gives_that_period_error(stretch):
    truth = truth_of("christmas-tree")
    out = synthetic_output(truth, period_s=1.5 * stretch, phase0=0.8)
    a = analyse_output(out, T)
    assert a.period_samples * T / truth.period_s - 1 == pytest.approx(stretch - 1, abs=5e-4)
    # Same figure, time stretched: the shape error ignores it, the speed profile does not.
    error, _ = shape_error(a.period_yz, truth)
    assert error < 3e-3


def test_time_stretch_scales_the_path_speed_profile():
    truth = truth_of("circle", speed=0.0)
    a = analyse_output(synthetic_output(truth, period_s=1.5 * 1.1), T)
    _, shift = shape_error(a.period_yz, truth)
    # |v| is 1/1.1 of the truth at every phase: relative RMS error 1 - 1/1.1.
    assert path_speed_profile_error(a.period_speed, truth, shift) == pytest.approx(
        1 - 1 / 1.1, abs=2e-3
    )


def test_travel_speed_measured_from_the_output():
    truth = truth_of("crescent", speed=3.0, direction=-30.0)
    a = analyse_output(synthetic_output(truth, phase0=0.2), T)
    assert a.travel_speed == pytest.approx(3.0, rel=1e-3)


def test_flat_output_has_no_period_and_full_width_error():
    truth = truth_of("zigzag")
    t = np.arange(7501) * T
    line = np.column_stack([np.zeros_like(t), 2.0 * t])
    assert math.isnan(output_period(line))
    a = analyse_output(line, T, fallback_period=truth.period_s / T)
    assert a.lateral_ptp_mm == pytest.approx(0.0, abs=1e-9)
    error, _ = shape_error(a.period_yz, truth)
    theta = np.linspace(0, 2 * math.pi, 4096, endpoint=False)
    lateral, _ = truth.pattern.figure(theta)
    assert error == pytest.approx(np.sqrt(np.mean(lateral**2)) / 12.0, rel=1e-3)


def test_align_periods_finds_a_fractional_shift():
    n = 256
    j = np.arange(n)
    b = np.column_stack([np.sin(2 * np.pi * j / n), 0.3 * np.cos(4 * np.pi * j / n)])
    s_true = 17.4
    a = np.column_stack(
        [np.sin(2 * np.pi * (j - s_true) / n), 0.3 * np.cos(4 * np.pi * (j - s_true) / n)]
    )
    shift, rms = align_periods(a, b)
    assert shift == pytest.approx(s_true, abs=1e-4)
    assert rms < 1e-8


def test_known_jump_gives_that_jump():
    rng = np.random.default_rng(3)
    measured = np.zeros((100, 6))
    measured[:, 2] = 5.0 * np.arange(100) * T  # 5 mm/s along z
    measured[:, 1] = rng.normal(0, 1e-9, 100)
    out = np.zeros((10, 6))
    k = np.arange(10)
    out[:, 2] = measured[-1, 2] + 4.0 + 8.0 * k * T  # 4 mm jump, then 8 mm/s
    out[:, 1] = measured[-1, 1] + 3.0
    p, v = activation_jump(measured, out, T)
    assert p == pytest.approx(5.0, abs=1e-6)  # |(3, 4)|
    assert v == pytest.approx(3.0, abs=1e-3)  # 8 - 5 mm/s


def test_white_noise_of_known_power_gives_known_ratio():
    rng = np.random.default_rng(11)
    inp = rng.normal(0.0, 1.0, (3751, 2))
    out = rng.normal(0.0, 0.5, (7500, 2))
    # White noise: the same fraction of its power lies above 4 Hz in both, so 0.25.
    assert tremor_power_ratio(inp, out, T) == pytest.approx(0.25, rel=0.05)


def test_tremor_ratio_sees_only_the_band_above_4_hz():
    t = np.arange(7500) * T
    inp = np.column_stack([np.sin(2 * np.pi * 10 * t), np.sin(2 * np.pi * 1 * t)])
    out = np.column_stack([5 * np.sin(2 * np.pi * 1 * t), 0.5 * np.sin(2 * np.pi * 10 * t)])
    assert tremor_power_ratio(inp, out, T) == pytest.approx(0.25, rel=0.02)


def test_bad_arguments_are_rejected_with_the_parameter_name():
    with pytest.raises(ValueError, match="f_min_hz"):
        tremor_power_ratio(np.zeros((100, 2)), np.zeros((100, 2)), T, f_min_hz=200.0)
    with pytest.raises(ValueError, match="sample_time"):
        activation_jump(np.zeros((3, 6)), np.zeros((3, 6)), 0.0)
    with pytest.raises(ValueError, match="settle_samples"):
        analyse_output(np.zeros((400, 2)), T, settle_samples=300)
    with pytest.raises(ValueError, match="periodic pattern"):
        shape_error(np.zeros((8, 2)), truth_of("line", width=0.0))


def _random_stroke(rng, k, period):
    """Line plus 12 harmonics of random phase, the fundamental's amplitude 1, the others' random
    and falling as h^-0.8 … h^-2 (mm)."""
    h = np.arange(1, 13)
    amplitude = rng.normal(size=(2, 12)) / h ** rng.uniform(0.8, 2.0)
    amplitude[:, 0] = 1.0
    phase0 = rng.uniform(0.0, 2 * np.pi, (2, 12))
    phase = 2 * np.pi * np.outer(k, h) / period
    y, z = (4.0 * np.sin(phase + phase0[c]) @ amplitude[c] for c in range(2))
    return np.column_stack([y - 0.03 * k * T, z + 3.9 * k * T])


@pytest.mark.parametrize("seed", range(6))
def test_period_of_two_or_three_periods_of_a_sharp_shape_is_exact(seed):
    # 2.05-3 periods of a line plus a many-harmonic shape, as the real track's outputs are
    # read: the ACF peak read by a parabola missed such periods by up to 1.5 % (median 0.15 %
    # over 200 shapes); the lag at which the output repeats itself does not miss.
    rng = np.random.default_rng(seed)
    for _ in range(8):
        period = rng.uniform(300.0, 950.0)
        k = np.arange(round(rng.uniform(2.05, 3.0) * period), dtype=float)
        assert output_period(_random_stroke(rng, k, period)) == pytest.approx(period, rel=2e-4)


def test_repeat_misfit_of_a_sinusoid_is_its_closed_form():
    # r = A sin(wk): r(k+L) - r(k) has mean square A^2 (1 - cos wL) over whole periods.
    period, amplitude = 200.0, 3.0
    k = np.arange(40_201, dtype=float)
    r = np.column_stack([amplitude * np.sin(2 * np.pi * k / period), 0.5 * k])  # + a line
    for lag in (37.5, 100.0, 163.25):
        expected = amplitude**2 * (1 - math.cos(2 * math.pi * lag / period))
        assert repeat_misfit(r, lag) == pytest.approx(expected, rel=2e-3)
    assert repeat_misfit(r, period) < 1e-6
    with pytest.raises(ValueError, match="lag"):
        repeat_misfit(r, 0.5)
