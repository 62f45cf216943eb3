"""The rhythm's own phase (order tracking) against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from _weave import weave_poses
from teleweld.extrapolation import TeleweldParams, line_harmonic_design, teleweld_method
from teleweld.extrapolation._harmonic import HarmonicShape
from teleweld.extrapolation._phase import (
    onto_clock,
    phase_design,
    rhythm_phase,
    uniform_phase_resample,
)
from teleweld.extrapolation._teleweld import Trial, phase_tracked_harmonics, tracking_forecasts

N = 3750
P = 375.0  # 1.5 s at 250 Hz
K = np.arange(N) - (N - 1.0)


def test_a_steady_rhythm_has_a_constant_phase() -> None:
    y = 4.0 * np.cos(2 * math.pi * K / P + 0.7)
    theta = rhythm_phase(y, P)
    assert np.max(np.abs(theta)) < 1e-9  # relative to the window's mean phase


def test_a_circle_adds_its_axes_instead_of_cancelling() -> None:
    y = np.column_stack([np.cos(2 * math.pi * K / P), np.sin(2 * math.pi * K / P)])
    theta = rhythm_phase(y, P)
    assert np.ptp(theta) < 1e-9
    assert theta[-1] == pytest.approx(0.0, abs=1e-9)


def test_another_period_is_a_phase_ramp_of_the_frequency_difference() -> None:
    other = 1.03 * P
    y = np.cos(2 * math.pi * K / other) + 0.3 * np.cos(2 * 2 * math.pi * K / other)
    theta = rhythm_phase(y, P)
    ramp = 2 * math.pi * (1 / other - 1 / P)
    inner = slice(int(P), N - int(P))  # the ends hold the nearest centred window's value
    assert np.polyfit(K[inner], theta[inner], 1)[0] == pytest.approx(ramp, rel=0.01)
    assert np.ptp((theta - ramp * K)[inner]) < 0.01


def test_a_slowly_wandering_pace_is_tracked_with_the_windows_closed_form_gain() -> None:
    # θ(k) = a·sin(2πk/M): the two-period triangular mean (a one-period mean twice) passes
    # it with gain sinc²(P/M) = (sin(πP/M) / (πP/M))².
    a, m = 0.2, 8 * P
    true = a * np.sin(2 * math.pi * K / m)
    y = np.cos(2 * math.pi * K / P + true) + 0.25 * np.cos(3 * (2 * math.pi * K / P + true))
    theta = rhythm_phase(y, P)
    gain = (math.sin(math.pi * P / m) / (math.pi * P / m)) ** 2
    inner = slice(int(2 * P), N - int(2 * P))  # away from the ends' shifted windows
    expected = gain * true + (theta - gain * true)[inner].mean()
    assert np.max(np.abs(theta[inner] - expected[inner])) < 0.1 * a


def test_phase_design_on_the_clock_is_the_harmonic_design() -> None:
    clock = line_harmonic_design(K, P, 4)
    clock[:, 1] /= N
    assert np.allclose(phase_design(np.zeros(N), P, 4), clock, atol=1e-9)


def test_onto_clock_continues_the_shape_from_the_last_phase() -> None:
    rng = np.random.default_rng(3)
    a, b, theta_end = rng.normal(size=5), rng.normal(size=5), 1.234
    ahead = np.arange(0, 800, dtype=float)
    phi = 2 * math.pi * ahead / P + theta_end
    h = np.arange(1, 6)
    direct = np.cos(np.multiply.outer(phi, h)) @ a + np.sin(np.multiply.outer(phi, h)) @ b
    turned = HarmonicShape(P, *onto_clock(a, b, theta_end))
    assert np.allclose(turned(ahead), direct, atol=1e-9)


def test_uniform_phase_resample_makes_a_warped_harmonic_a_pure_tone() -> None:
    theta = 0.3 * np.sin(2 * math.pi * K / (5 * P))
    phi = 2 * math.pi * K / P + theta
    x = np.cos(3 * phi)
    resampled, lag = uniform_phase_resample(x, theta, P)
    spectrum = np.abs(np.fft.rfft(resampled[:, 0]))
    expected_bin = 3 * N / lag
    assert abs(int(np.argmax(spectrum)) - expected_bin) <= 1
    # Nearly all the power at that harmonic (on the clock it is spread over sidebands).
    peak = int(np.argmax(spectrum))
    assert np.sum(spectrum[peak - 2 : peak + 3] ** 2) > 0.99 * np.sum(spectrum**2)


def test_a_phase_that_runs_backwards_is_refused() -> None:
    theta = -4 * math.pi * K / P  # φ = −2πk/P: decreasing
    with pytest.raises(ValueError, match="does not increase"):
        uniform_phase_resample(np.zeros(N), theta, P)


def _paced_triangle(durations: np.ndarray, amplitude: float) -> np.ndarray:
    """A triangle wave, one cycle per entry of ``durations`` (samples), ending at N samples."""
    edges = np.concatenate([[0.0], np.cumsum(durations)])
    t = np.arange(N, dtype=float) + (edges[-1] - N)  # the last N samples
    cycle = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, durations.size - 1)
    u = (t - edges[cycle]) / durations[cycle]  # 0..1 within its own cycle
    return amplitude * (4 * np.abs(u - 0.5) - 1)


def test_a_triangle_at_a_wandering_pace_keeps_its_corners_along_its_phase() -> None:
    # Cycle durations wander by ±6 % (a person's pace): on one clock the triangle's 3rd and
    # 5th harmonics (8A/(π²h²) of the fundamental's 8A/π²) smear into sidebands; along the
    # measured phase they are the triangle's.
    rng = np.random.default_rng(11)
    pace = P * (1 + 0.06 * np.sin(np.arange(14) * 1.3) + 0.01 * rng.normal(size=14))
    y = _paced_triangle(pace, 6.0)[:, None] + 0.05 * rng.normal(size=(N, 1))
    settings = TeleweldParams()
    lag = float(np.mean(pace[-10:]))
    theta, kept = phase_tracked_harmonics(y, lag, 0.004, settings)
    assert theta is not None
    assert {1, 3, 5} <= set(kept)
    assert not {2, 4} & set(kept)  # a triangle has no even harmonics


def _trial(lag: float, harmonics: tuple[int, ...]) -> Trial:
    return Trial(lag=lag, half_life_s=math.inf, harmonics=harmonics, sse=0.0)


def test_a_diffusing_phase_forecasts_better_along_it() -> None:
    # A triangle whose phase diffuses (a random walk, about 1 rad over the window, as a free
    # oscillator's timing does): the best forecast of its phase is the phase now, which the
    # phase measured before an origin follows and the clock's mean phase over the window does
    # not. Over 8 seeds the shape along the measured phase must miss far less in total, and
    # win most of them (one walk that happens to return to its mean may favour the clock).
    settings = TeleweldParams()
    totals, wins = np.zeros(2), 0
    for seed in range(8):
        rng = np.random.default_rng(seed)
        walk = np.cumsum(rng.normal(size=N)) / math.sqrt(N)
        u = np.mod((2 * math.pi * K / P + walk) / (2 * math.pi), 1.0)
        y = (6.0 * (4 * np.abs(u - 0.5) - 1))[:, None] + 0.05 * rng.normal(size=(N, 1))
        theta, kept = phase_tracked_harmonics(y, P, 0.004, settings)
        assert theta is not None
        sse = tracking_forecasts(y, _trial(P, (1, 3, 5)), kept, 0.0, 0.004, settings)
        totals += sse
        wins += sse[1] < sse[0]
    assert totals[1] < 0.5 * totals[0]
    assert wins >= 5


def test_a_steady_weave_in_noise_keeps_the_clock_mostly() -> None:
    # A steady sinusoid in white noise: the measured phase only follows the noise, so the
    # shape along it cannot forecast better in expectation; by chance it may now and then.
    settings = TeleweldParams()
    wins = 0
    for seed in range(12):
        rng = np.random.default_rng(100 + seed)
        y = 5.0 * np.cos(2 * math.pi * K / P + rng.uniform(0, 6))[:, None]
        y = y + 1.5 * rng.normal(size=(N, 1))
        theta, kept = phase_tracked_harmonics(y, P, 0.004, settings)
        assert theta is not None
        clock, along = tracking_forecasts(y, _trial(P, (1,)), kept, 0.0, 0.004, settings)
        wins += along < clock
    assert wins <= 4


def _weave(y_lateral: np.ndarray) -> np.ndarray:
    return weave_poses(y_lateral, 2.0 * 0.004 * np.arange(N))  # 2 mm/s of travel


def test_the_summary_says_which_phase_the_shape_follows() -> None:
    # The summary's flag is the fit's own: the shape along the measured phase where the
    # choice carries one. A steady sinusoid's measured phase is constant, so both shapes
    # forecast alike and the clock stays; among diffusing phases some are tracked.
    steady = teleweld_method().fit(_weave(6.0 * np.sin(2 * math.pi * K / P)))
    assert steady.summary()["phase_tracked"] is False
    assert steady.axis("y").period.phase_deviation is None
    assert steady.summary()["rhythm"] in ("window", "drifting")
    tracked = []
    for seed in range(6):
        rng = np.random.default_rng(seed)
        walk = np.cumsum(rng.normal(size=N)) / math.sqrt(N)
        u = np.mod((2 * math.pi * K / P + walk) / (2 * math.pi), 1.0)
        model = teleweld_method().fit(_weave(6.0 * (4 * np.abs(u - 0.5) - 1)))
        flag = model.summary()["phase_tracked"]
        assert flag == (model.axis("y").period.phase_deviation is not None)
        tracked.append(flag)
    assert any(tracked)


def test_the_phase_design_of_some_rows_is_those_rows_of_the_whole_design():
    rng = np.random.default_rng(4)
    theta = np.cumsum(rng.normal(0.0, 0.01, 900))
    rows = np.sort(rng.choice(900, 200, replace=False))
    whole = phase_design(theta, 123.4, 5)
    assert np.array_equal(phase_design(theta, 123.4, 5, rows=rows), whole[rows])
