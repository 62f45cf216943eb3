"""Metrics checked on signals with a known answer (closed form)."""

import numpy as np
import pytest

from teleweld.filtering import lag_by_cross_correlation, peak_jerk, rms_error

DT = 0.004


def _weave(t):
    return 3.0 * np.sin(2 * np.pi * 0.8 * t) + 1.2 * np.sin(2 * np.pi * 1.6 * t + 0.4)


@pytest.mark.parametrize("delay", [0.0137, -0.0137, 0.0, 0.0021, 0.05])
def test_lag_of_a_known_delay(delay):
    t = np.arange(0, 20, DT)
    reference = _weave(t)
    delayed = _weave(t - delay)  # signal(t) = reference(t - delay)
    lag = lag_by_cross_correlation(reference, delayed, DT, 0.1)
    assert lag == pytest.approx(delay, abs=0.5e-3)


def test_lag_is_sub_sample():
    # 13.7 ms is 3.425 samples: integer peak picking alone would be off by 1.7 ms
    t = np.arange(0, 20, DT)
    lag = lag_by_cross_correlation(_weave(t), _weave(t - 0.0137), DT, 0.1)
    assert abs(lag - 0.0137) < 0.25e-3
    assert abs(lag - 3 * DT) > 1e-3


def test_lag_with_ramp_and_noise_and_two_columns():
    rng = np.random.default_rng(11)
    t = np.arange(0, 30, DT)
    ref = np.column_stack([4.0 * t + np.sin(2 * np.pi * 0.8 * t), _weave(t)])
    sig = np.column_stack(
        [4.0 * (t - 0.0137) + np.sin(2 * np.pi * 0.8 * (t - 0.0137)), _weave(t - 0.0137)]
    )
    sig += rng.normal(0.0, 0.05, sig.shape)
    lag = lag_by_cross_correlation(ref, sig, DT, 0.1)
    assert lag == pytest.approx(0.0137, abs=0.5e-3)


def test_lag_peak_at_the_edge_is_an_error():
    t = np.arange(0, 20, DT)
    with pytest.raises(ValueError, match="raise max_lag_s"):
        lag_by_cross_correlation(_weave(t), _weave(t - 0.08), DT, 0.04)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"dt": 0.0}, "dt must be"),
        ({"max_lag_s": 0.001}, "max_lag_s must be"),
        ({"max_lag_s": 1e3}, "max_lag_s must be"),
    ],
)
def test_lag_argument_errors(kwargs, match):
    t = np.arange(0, 2, DT)
    args = {"reference": _weave(t), "signal": _weave(t), "dt": DT, "max_lag_s": 0.1} | kwargs
    with pytest.raises(ValueError, match=match):
        lag_by_cross_correlation(**args)


def test_lag_rejects_nan_and_shape_mismatch_and_constants():
    t = np.arange(0, 2, DT)
    x = _weave(t)
    bad = x.copy()
    bad[5] = np.nan
    with pytest.raises(ValueError, match="signal contains NaN"):
        lag_by_cross_correlation(x, bad, DT, 0.1)
    with pytest.raises(ValueError, match="same shape"):
        lag_by_cross_correlation(x, x[:-1], DT, 0.1)
    with pytest.raises(ValueError, match="constant"):
        lag_by_cross_correlation(x, np.ones_like(x), DT, 0.1)


def test_peak_jerk_of_a_cubic():
    # x = 2 + 0.5 t - 3 t^2 + 7 t^3: third derivative 42 everywhere
    t = np.arange(0, 1, DT)
    x = 2 + 0.5 * t - 3 * t**2 + 7 * t**3
    assert peak_jerk(x, DT) == pytest.approx(42.0, rel=1e-6)
    two = np.column_stack([x, -2 * x])
    np.testing.assert_allclose(peak_jerk(two, DT), [42.0, 84.0], rtol=1e-6)


def test_peak_jerk_of_a_step():
    x = np.zeros(20)
    x[10:] = 0.5
    assert peak_jerk(x, DT) == pytest.approx(2 * 0.5 / DT**3)  # stencil 1,-3,3,-1 sums to 2
    with pytest.raises(ValueError, match="at least 4 samples"):
        peak_jerk(x[:3], DT)


def test_rms_error_closed_form():
    # error of a sine of amplitude A over whole periods: A / sqrt(2)
    t = np.arange(0, 10, DT)
    ref = 4.0 * t
    sig = ref + 0.3 * np.sin(2 * np.pi * t)
    assert rms_error(ref, sig) == pytest.approx(0.3 / np.sqrt(2), rel=1e-9)
    two = np.column_stack([sig, ref + 0.25])
    np.testing.assert_allclose(
        rms_error(np.column_stack([ref, ref]), two), [0.3 / np.sqrt(2), 0.25], rtol=1e-9
    )
