"""Weave patterns without drift or tremor, against closed-form geometry and scipy spectra."""

import math

import numpy as np
import pytest
from scipy.signal import periodogram

from teleweld.motion import PATTERNS, OperatorModel, WeavePattern, standard_pattern, synthesize_weld

WEAVES = [k for k in PATTERNS if k != "line"]
DT = 0.004


def axes(direction_deg):
    """Travel and weave unit vectors (y, z) by the documented convention (from +z to +y)."""
    phi = math.radians(direction_deg)
    return np.array([math.sin(phi), math.cos(phi)]), np.array([math.cos(phi), -math.sin(phi)])


def exact_weld(pattern, duration):
    return synthesize_weld(pattern, OperatorModel.exact(), duration, sample_time=DT, seed=0)


@pytest.mark.parametrize("kind", WEAVES)
@pytest.mark.parametrize("direction", [0.0, 35.0, -120.0])
def test_period_is_exact(kind, direction):
    p = standard_pattern(kind, period_s=1.3, direction_deg=direction)
    t = np.linspace(0.0, 7.0, 1001)
    travel, _ = axes(direction)
    shifted = p.evaluate(t + 1.3) - p.evaluate(t)
    np.testing.assert_allclose(
        shifted, np.broadcast_to(travel * p.travel_speed_mm_s * 1.3, shifted.shape), atol=1e-9
    )
    theta = np.linspace(-10.0, 10.0, 777)
    np.testing.assert_allclose(p.position(theta + 2 * math.pi), p.position(theta), atol=1e-9)


@pytest.mark.parametrize("kind", WEAVES)
def test_dominant_lateral_frequency_is_one_over_period(kind):
    direction = 20.0
    p = standard_pattern(kind, period_s=1.6, direction_deg=direction)
    weld = exact_weld(p, 64.0)
    n = round(64.0 / DT)  # 40 whole periods, so 1/P falls on a bin
    _, weave = axes(direction)
    lateral = (weld.truth[:n, 1:3] - weld.start_pose[1:3]) @ weave
    freq, power = periodogram(lateral, fs=1 / DT, detrend="linear")
    assert freq[np.argmax(power)] == pytest.approx(1 / 1.6, abs=1e-9)


@pytest.mark.parametrize("kind", WEAVES)
@pytest.mark.parametrize("width", [10.0, 15.0])
def test_lateral_peak_to_peak_is_width_and_along_is_depth(kind, width):
    p = standard_pattern(kind, width_mm=width, depth_mm=None if kind == "zigzag" else 3.0)
    theta = np.linspace(0.0, 2 * math.pi, 400_001)
    travel, weave = axes(0.0)
    offset = p.position(theta)
    assert np.ptp(offset @ weave) == pytest.approx(width, rel=1e-7)
    expected_depth = 0.0 if kind == "zigzag" else 3.0
    assert np.ptp(offset @ travel) == pytest.approx(expected_depth, rel=1e-7, abs=1e-12)


@pytest.mark.parametrize("kind", PATTERNS)
@pytest.mark.parametrize("direction", [0.0, 90.0, 210.0])
def test_mean_travel_velocity_is_speed_along_direction(kind, direction):
    p = standard_pattern(kind, travel_speed_mm_s=2.5, direction_deg=direction)
    weld = exact_weld(p, 30.0)
    travel, _ = axes(direction)
    k = round(5 * p.period_s / DT)  # five whole periods
    velocity = (weld.truth[k:, 1:3] - weld.truth[:-k, 1:3]) / (k * DT)
    np.testing.assert_allclose(velocity, np.broadcast_to(2.5 * travel, velocity.shape), atol=1e-9)


def test_line_is_a_straight_line_at_its_speed():
    p = standard_pattern("line")
    weld = exact_weld(p, 10.0)
    y, z = weld.truth[:, 1], weld.truth[:, 2]
    np.testing.assert_allclose(y, 0.0, atol=1e-12)
    np.testing.assert_allclose(z, 10.0 * weld.t, atol=1e-9)
    assert not p.is_periodic
    assert np.all(np.isinf(weld.period))


def test_christmas_tree_travel_axis_has_second_harmonic_below_3mm():
    p = standard_pattern("christmas-tree")
    weld = exact_weld(p, 60.0)
    n = round(60.0 / DT)  # 40 whole periods of 1.5 s
    z = weld.truth[:n, 2]
    freq, power = periodogram(z, fs=1 / DT, detrend="linear")
    assert freq[np.argmax(power)] == pytest.approx(2 / p.period_s, abs=1e-9)
    at = {f: power[np.argmin(np.abs(freq - f))] for f in (1 / p.period_s, 2 / p.period_s)}
    assert at[1 / p.period_s] < 1e-6 * at[2 / p.period_s]
    fit = np.polyfit(weld.t[:n], z, 1)
    residual_rms = np.sqrt(np.mean((z - np.polyval(fit, weld.t[:n])) ** 2))
    assert 0.5 < residual_rms < 3.0
    # closed form: D/2 sin(2θ) with D = 4 mm has RMS 4 / (2√2)
    assert residual_rms == pytest.approx(4.0 / (2 * math.sqrt(2)), rel=0.01)


def test_christmas_tree_steps_back_while_it_dwells_at_the_side_walls():
    p = standard_pattern("christmas-tree")
    weld = exact_weld(p, 6.0)
    lateral_speed = np.abs(np.gradient(weld.truth[:, 1], DT))
    travel_speed = np.gradient(weld.truth[:, 2], DT)
    at_wall = np.abs(weld.truth[:, 1]) > 0.45 * p.width_mm
    assert travel_speed[at_wall].min() < 0  # the back-step
    assert lateral_speed[at_wall].max() < 0.3 * lateral_speed.max()  # the dwell


@pytest.mark.parametrize("kind", WEAVES)
def test_patterns_are_twice_continuously_differentiable(kind):
    """Jerk by third differences converges as dt shrinks (it would grow as 1/dt at a kink)."""
    p = standard_pattern(kind)
    jerks = []
    for dt in (0.004, 0.001):
        t = np.arange(0.0, 3.0, dt)
        jerks.append(np.abs(np.diff(p.evaluate(t), 3, axis=0)).max() / dt**3)
    assert jerks[1] == pytest.approx(jerks[0], rel=0.05)


def test_circle_defaults_depth_to_width():
    assert standard_pattern("circle", width_mm=20.0).depth_mm == 20.0
    assert standard_pattern("christmas-tree").depth_mm == 4.0


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"kind": "spiral", "width_mm": 10.0, "period_s": 1.0, "travel_speed_mm_s": 2.0}, "kind"),
        (
            {"kind": "zigzag", "width_mm": -1.0, "period_s": 1.0, "travel_speed_mm_s": 2.0},
            "width_mm",
        ),
        ({"kind": "line", "width_mm": 5.0, "period_s": 1.0, "travel_speed_mm_s": 2.0}, "width_mm"),
        (
            {"kind": "zigzag", "width_mm": 10.0, "period_s": 0.0, "travel_speed_mm_s": 2.0},
            "period_s",
        ),
        (
            {"kind": "zigzag", "width_mm": 10.0, "period_s": 1.0, "travel_speed_mm_s": -2.0},
            "travel_speed_mm_s",
        ),
        (
            {
                "kind": "zigzag",
                "width_mm": 10.0,
                "period_s": 1.0,
                "travel_speed_mm_s": 2.0,
                "direction_deg": math.nan,
            },
            "direction_deg",
        ),
        (
            {
                "kind": "zigzag",
                "width_mm": 10.0,
                "period_s": 1.0,
                "travel_speed_mm_s": 2.0,
                "depth_mm": 2.0,
            },
            "depth_mm",
        ),
    ],
)
def test_bad_parameters_name_themselves(kwargs, name):
    with pytest.raises(ValueError, match=f"^{name} must"):
        WeavePattern(**kwargs)


def test_standard_pattern_rejects_unknown_kind():
    with pytest.raises(ValueError, match="kind must be one of line, zigzag"):
        standard_pattern("spiral")
