"""The periodic spline against scipy's periodic CubicSpline (Eq. 6-16)."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from teleweld.extrapolation import CyclicSplineSystem, PeriodicSpline, spline_through_last_period


@pytest.mark.parametrize("n", list(range(5, 41)))
def test_spline_equals_scipy_periodic_cubic_spline(n):
    rng = np.random.default_rng(n)
    values = rng.normal(0.0, 5.0, n)
    h = rng.uniform(3.0, 40.0)  # non-integer spacing in samples
    spline = PeriodicSpline(values, h, CyclicSplineSystem(n))
    knots = np.arange(n + 1) * h
    oracle = CubicSpline(knots, np.append(values, values[0]), bc_type="periodic")
    phase = np.linspace(0.0, n * h, 5000, endpoint=False)
    scale = np.max(np.abs(values))
    assert np.max(np.abs(spline(phase) - oracle(phase))) <= 1e-9 * scale
    assert np.max(np.abs(spline.derivative(phase) - oracle(phase, 1))) <= 1e-9 * scale
    # The scalar constant-time path agrees with the vectorised one.
    scalar = np.array([spline.value(p) for p in phase[::50]])
    assert np.max(np.abs(scalar - oracle(phase[::50]))) <= 1e-9 * scale


def test_spline_wraps_over_any_number_of_periods():
    values = np.array([0.0, 3.0, -1.0, 2.5, -4.0, 1.0])
    spline = PeriodicSpline(values, 12.25)
    phase = np.array([0.3, 7.9, 40.0])
    for periods in (1, 17, 12_345):
        shifted = phase + periods * spline.period
        np.testing.assert_allclose(spline(shifted), spline(phase), rtol=0, atol=1e-9)
        assert abs(spline.value(float(shifted[1])) - spline.value(float(phase[1]))) < 1e-9


def test_cyclic_system_is_the_papers_matrix():
    n = 7
    system = CyclicSplineSystem(n)
    expected = np.zeros((n, n))
    for i in range(n):
        expected[i, i] = 4
        expected[i, (i + 1) % n] = 1
        expected[i, (i - 1) % n] = 1
    np.testing.assert_array_equal(system.matrix, expected)
    np.testing.assert_allclose(system.inverse @ expected, np.eye(n), atol=1e-12)


def test_last_period_spline_passes_through_the_supporting_points():
    # A residual known in closed form, period P = 250 samples, n = 10 -> h = 25 samples.
    k = np.arange(3751)
    residual = 4.0 * np.sin(2 * np.pi * k / 250.0) + 0.01 * k  # not closed: end != start
    spline, positions = spline_through_last_period(residual, 250.0, CyclicSplineSystem(10))
    np.testing.assert_allclose(positions, 3750 - 250 + 25.0 * np.arange(10))
    at_knots = spline(spline.knots)
    np.testing.assert_allclose(at_knots[1:], residual[positions[1:].astype(int)], atol=1e-12)
    # Eq. (7): the first point is the mean of the residual at the start and end of the period.
    assert at_knots[0] == pytest.approx(0.5 * (residual[3500] + residual[3750]), abs=1e-12)


def test_last_period_spline_reads_fractional_positions_by_linear_interpolation():
    k = np.arange(2000)
    residual = 0.5 * k  # linear: linear interpolation is exact
    spline, positions = spline_through_last_period(residual, 333.0, CyclicSplineSystem(10))
    assert not np.allclose(positions, np.round(positions))  # h = 33.3 samples
    np.testing.assert_allclose(spline(spline.knots)[1:], 0.5 * positions[1:], atol=1e-9)


@pytest.mark.parametrize("bad", [0, 2, 2.5, True])
def test_cyclic_system_rejects_too_few_points(bad):
    with pytest.raises(ValueError, match="n must be an integer >= 3"):
        CyclicSplineSystem(bad)


def test_spline_rejects_bad_spacing_and_values():
    with pytest.raises(ValueError, match="h must be a positive"):
        PeriodicSpline(np.ones(5), 0.0)
    with pytest.raises(ValueError, match="finite"):
        PeriodicSpline(np.array([1.0, np.nan, 2.0, 3.0]), 2.0)
