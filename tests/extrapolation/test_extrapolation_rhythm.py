"""The period at the press: the whole window's rhythm, or a drifting cadence's at its end."""

import math

import numpy as np
import pytest
from scipy.optimize import least_squares

from _weave import weave_poses
from teleweld.extrapolation import (
    RHYTHMS,
    TeleweldParams,
    drift_refined_period,
    line_harmonic_design,
    refined_period,
    rhythm_by_forecast,
    teleweld_method,
)
from teleweld.extrapolation._rhythm import rhythm_estimate

T = 0.004
N = 3750  # ExtrapolationParams().fit_window_samples: 15 s
STEP = 8  # every 2·decimation-th sample, as the default refines
k = np.arange(N) - (N - 1.0)  # 0 at the press
t = k * T


def _chirp_phase(period_at_press_s, drift):
    """Cycles of a cadence f(t) = f₁·(1 + drift·t/15 s), t ≤ 0: 1/f₁ at the press."""
    f1 = 1.0 / period_at_press_s
    return f1 * (t + drift * t * t / (2.0 * 15.0))


def _layout_arguments():
    """The default's forecast origins: every 0.5 s block of the last 5 s, 2.5 s ahead."""
    per_block = round(0.5 / (T * 4))
    grid = np.arange(N - 1 - 4 * ((math.ceil(N / 4) // per_block) * per_block - 1), N, 4)
    blocks = grid.size // per_block
    starts = [o * per_block for o in range(blocks - 10, blocks - 5 + 1)]
    return {"grid": grid, "starts": starts, "length": 5 * per_block, "step": STEP}


def test_a_chirped_design_is_the_closed_form_phase():
    lag, beta = 312.5, 4e-8
    design = line_harmonic_design(k, lag, 3, chirp=beta)
    cycles = k / lag + 0.5 * beta * k**2
    for h in (1, 2, 3):
        np.testing.assert_allclose(design[:, 2 * h], np.cos(2 * np.pi * h * cycles), atol=1e-9)
        np.testing.assert_allclose(design[:, 2 * h + 1], np.sin(2 * np.pi * h * cycles), atol=1e-9)
    np.testing.assert_allclose(
        line_harmonic_design(k, lag, 3, chirp=0.0)[:, 2], np.cos(2 * np.pi * k / lag), atol=1e-12
    )


@pytest.mark.parametrize("seed", range(3))
def test_the_window_period_is_the_least_squares_optimum_scipy_finds(seed):
    # A steady sinusoid on a slow line in white noise: the refinement is the nonlinear
    # least-squares period (the periodogram's maximum with the line fitted jointly), found
    # independently by scipy over all five parameters on the same samples; its own noise
    # (~5e-4 of the period here) is ten times the tolerance.
    rng = np.random.default_rng(seed)
    period = 1.3 / T
    y = 6.0 * np.sin(2 * np.pi * k / period + 0.4) + 0.3 * t + rng.normal(0, 1.0, N)
    index = np.arange(N - 1, -1, -STEP)
    kk = index - (N - 1.0)

    def residual(p):
        lag, a, b, c0, c1 = p
        phase = 2 * np.pi * kk / lag
        return y[index] - (c0 + c1 * kk / N + a * np.cos(phase) + b * np.sin(phase))

    oracle = least_squares(residual, [period * 1.005, 0, 0, 0, 0], xtol=1e-14, ftol=1e-14).x[0]
    found = refined_period(y[:, None], period * 1.008, (1,), STEP)
    assert found == pytest.approx(oracle, rel=5e-5)
    assert abs(found / period - 1) < 3e-3


@pytest.mark.parametrize(("seed", "drift"), [(0, 0.06), (1, -0.06), (2, 0.04)])
def test_a_drifting_cadence_is_read_at_the_press(seed, drift):
    # f(t) = f₁(1 + c·t/15 s): the period at the press is 1/f₁ = 1.2 s in closed form; the
    # window's single period is the rhythm of its middle, 1/f(−7.5 s), c/2 away.
    rng = np.random.default_rng(seed)
    phase = _chirp_phase(1.2, drift)
    joint = np.column_stack(
        [
            6.0 * np.sin(2 * np.pi * phase) + rng.normal(0, 0.5, N),
            2.0 * np.cos(2 * np.pi * phase) + rng.normal(0, 0.5, N),
        ]
    )
    middle = 1.2 / (1.0 - drift / 2) / T
    window = refined_period(joint, middle * 1.005, (1,), STEP)
    assert window == pytest.approx(middle, rel=0.003)
    at_press, chirp = drift_refined_period(joint, window, (1,), STEP)
    assert at_press * T == pytest.approx(1.2, rel=0.003)
    # β = f₁·c/15 s, per sample²: the frequency's change
    assert chirp == pytest.approx(drift / (1.2 * 15.0) * T * T, rel=0.15)


def test_the_drift_is_bounded():
    # A cadence that doubles within the window is no drift to extrapolate: the estimate moves
    # at most max_drift (here 0.1 of the frequency over the window, 5 % at the press).
    phase = _chirp_phase(1.2, 0.5)
    joint = np.sin(2 * np.pi * phase)[:, None]
    start = 1.2 / (1.0 - 0.25) / T
    at_press, _ = drift_refined_period(joint, start, (1,), STEP, max_drift=0.1)
    assert 1 / (1 + 0.05) - 0.013 <= at_press / start <= 1 / (1 - 0.05) + 0.013


def test_forecasts_keep_the_window_for_a_steady_rhythm_and_the_press_for_a_drift():
    arguments = _layout_arguments()
    steady = np.column_stack([5.0 * np.sin(2 * np.pi * k / 325.0), 0.01 * k])
    rhythm, lag, chirp, errors = rhythm_by_forecast(steady, 327.0, (1,), **arguments)
    assert rhythm == "window" and chirp == 0.0 and set(errors) == set(RHYTHMS)
    assert lag == pytest.approx(325.0, rel=1e-4)
    phase = _chirp_phase(1.2, 0.06)
    drifting = np.column_stack([5.0 * np.sin(2 * np.pi * phase), 2.0 * np.cos(2 * np.pi * phase)])
    rhythm, lag, chirp, errors = rhythm_by_forecast(drifting, 1.237 / T, (1,), **arguments)
    assert rhythm == "drifting" and errors["drifting"] < 0.1 * errors["window"]
    assert lag * T == pytest.approx(1.2, rel=1e-3)


@pytest.mark.parametrize("seed", range(2))
def test_the_default_continues_a_drifting_weave_at_its_rhythm_at_the_press(seed):
    # The welder speeds up by 6 % over the window (a period of 1.28 s at its start, 1.2 s at
    # the press; the whole window's is 1.24 s). The robot continues at 1.2 s, in phase with
    # the weave the hand would make at that rhythm (the closed form continued at f₁).
    rng = np.random.default_rng(seed)
    phase = _chirp_phase(1.2, 0.06)
    y = 6.0 * np.sin(2 * np.pi * phase) + rng.normal(0, 0.3, N)
    z = 2.0 * t + 1.5 * np.cos(4 * np.pi * phase) + rng.normal(0, 0.3, N)
    model = teleweld_method().fit(weave_poses(y, z))
    assert model.period_s == pytest.approx(1.2, rel=0.003)
    ahead = np.arange(250, 1000)  # 1-4 s after the press, past the transition
    out = model.horizon(ahead)
    cycles = ahead * T / 1.2
    assert np.max(np.abs(out[:, 1] - 6.0 * np.sin(2 * np.pi * cycles))) < 0.6


def test_rhythm_and_drift_settings_are_checked():
    with pytest.raises(ValueError, match="max_drift"):
        TeleweldParams(max_drift=1.0)
    with pytest.raises(ValueError, match="max_drift"):
        TeleweldParams(max_drift=-0.1)
    with pytest.raises(ValueError, match="rhythm must be one of window, drifting"):
        rhythm_estimate("latest", np.zeros((100, 1)), 20.0, (1,), 1)
