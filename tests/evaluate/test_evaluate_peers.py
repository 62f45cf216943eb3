"""Peer methods against closed-form signals and, for Holt-Winters, statsmodels itself."""

import numpy as np
import pytest

from teleweld.evaluate import (
    PEERS,
    SeasonalNaive,
    SineTemplate,
    decimate_to_season,
    dominant_sine,
    holtwinters_available,
)
from teleweld.extrapolation import ExtrapolationParams, Model

T = 0.004
N = 3750  # 15 s fit window (ExtrapolationParams.fit_window_samples)


def poses_from(y, z):
    poses = np.zeros((y.size, 6))
    poses[:, 0] = 150.0
    poses[:, 1] = y
    poses[:, 2] = z
    poses[:, 4] = 15.0
    return poses


def test_dominant_sine_recovers_frequency_amplitude_and_phase():
    t = (np.arange(N) - (N - 1)) * T
    f, amp, phase = 0.713, 5.5, 1.234
    r = amp * np.sin(2 * np.pi * f * t + phase)
    got = dominant_sine(r, T, 4.0)
    assert got[0] == pytest.approx(f, rel=1e-6)
    assert got[1] == pytest.approx(amp, rel=1e-5)
    assert got[2] == pytest.approx(phase, abs=1e-4)


# A signal even about the window's middle sample with whole periods in the window is
# orthogonal to the regressor [1, t], so the
# linear fit of Eq. (1)-(2) leaves it intact and the continuation is known in closed form.
MID = (N - 1) / 2  # 1874.5: 3750 samples are exactly 10 periods of 375


def test_sine_template_continues_a_line_plus_sine_exactly():
    k_all = np.arange(N + 2000)
    t = k_all * T
    y_all = 1.0 + 0.5 * t + 6.0 * np.cos(2 * np.pi * (k_all - MID) / 375)  # 1.5 s, 10 periods
    z_all = 3.0 + 2.0 * t
    model = SineTemplate().fit(poses_from(y_all[:N], z_all[:N]))
    assert isinstance(model, Model)
    assert model.mode == "pattern"
    assert model.summary()["axes"]["z"]["mode"] == "line"
    assert model.summary()["axes"]["y"]["period_s"] == pytest.approx(1.5, rel=1e-5)
    k = np.arange(2000)
    out = model.horizon(k)
    np.testing.assert_allclose(out[:, 1], y_all[N - 1 :][:2000], atol=1e-2)
    np.testing.assert_allclose(out[:, 2], z_all[N - 1 :][:2000], atol=1e-9)
    np.testing.assert_allclose(out[:, 0], 150.0)


def test_seasonal_naive_repeats_an_integer_period_exactly():
    rng = np.random.default_rng(5)
    period = 375
    k_all = np.arange(N + 1500)
    amps = rng.normal(0, 2.0, 5)
    amps *= 8.0 / np.sqrt(np.sum(amps**2))  # residual RMS 8/sqrt(2) mm: a pattern
    shape = sum(
        a * np.cos(2 * np.pi * (j + 1) * (k_all - MID) / period) for j, a in enumerate(amps)
    )
    y_all = 0.01 * k_all + shape
    model = SeasonalNaive().fit(poses_from(y_all[:N], np.zeros(N)))
    assert model.info["period_lag"] == period
    k = np.arange(500, 1500)  # past the blend's transient
    np.testing.assert_allclose(model.horizon(k)[:, 1], y_all[N - 1 + k], atol=1e-2)


@pytest.mark.parametrize("name", sorted(PEERS))
def test_every_peer_keeps_the_model_protocol(name):
    if name == "holt-winters" and not holtwinters_available():
        pytest.skip("statsmodels is not installed (pip install 'teleweld[holtwinters]')")
    rng = np.random.default_rng(8)
    t = (np.arange(N) - (N - 1)) * T
    y = 6 * np.sin(2 * np.pi * t / 1.5) + rng.normal(0, 0.2, N)
    z = 2.0 * t + rng.normal(0, 0.2, N)
    poses = poses_from(y, z)
    model = PEERS[name](ExtrapolationParams()).fit(poses)
    assert isinstance(model, Model)
    assert model.mode == "pattern"
    k = np.array([0.0, 1.0, 2.5, 400.0, 10_000.0])
    rows = model.horizon(k)
    out = np.empty(6)
    for i, kk in enumerate(k):
        model.sample_into(kk, out)
        np.testing.assert_allclose(out, rows[i], atol=1e-9)
        np.testing.assert_allclose(model.sample(kk), rows[i], atol=1e-9)
    # Blended on every axis: the activation sample continues the measurement.
    np.testing.assert_allclose(rows[0], poses[-1], atol=1e-9)


def test_peers_call_tremor_alone_a_line():
    rng = np.random.default_rng(2)
    t = (np.arange(N) - (N - 1)) * T
    poses = poses_from(rng.normal(0, 1.0, N), 10.0 * t + rng.normal(0, 1.0, N))
    for name in ("sine", "seasonal-naive"):
        assert PEERS[name](None).fit(poses).mode == "line"


def test_decimate_gives_a_whole_number_of_steps_per_period():
    t = (np.arange(N) - (N - 1)) * T
    y = np.sin(2 * np.pi * t / 1.55)
    times, values, m, step = decimate_to_season(y, 1.55 / T, T, 0.04)
    assert m == round(1.55 / 0.04)
    assert m * step == pytest.approx(1.55)
    assert times[-1] == 0.0
    np.testing.assert_allclose(values[5:-5], np.sin(2 * np.pi * times[5:-5] / 1.55), atol=2e-3)


@pytest.mark.holtwinters
def test_holt_winters_forecast_equals_statsmodels_own():
    pytest.importorskip("statsmodels")
    import warnings

    from statsmodels.tsa.holtwinters import ExponentialSmoothing

    from teleweld.evaluate import HoltWinters, acf_common_period
    from teleweld.extrapolation import fit_linear_direction

    rng = np.random.default_rng(4)
    t = (np.arange(N) - (N - 1)) * T
    y = 2.0 + 0.3 * t + 6 * np.sin(2 * np.pi * t / 1.5) + rng.normal(0, 0.3, N)
    poses = poses_from(y, np.zeros(N))
    method = HoltWinters()
    model = method.fit(poses)
    # The oracle: statsmodels' forecast on the same decimated series.
    lag = acf_common_period([fit_linear_direction(y, T).residual], 2000)
    _, values, m, step = decimate_to_season(y - y[-1], lag, T, 0.04)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = ExponentialSmoothing(
            values,
            trend="add",
            seasonal="add",
            seasonal_periods=m,
            initialization_method="estimated",
        ).fit(minimize_kwargs={"options": {"maxiter": method.max_iter}})
    h = np.arange(60, 200)
    expected = y[-1] + fit.forecast(h[-1])[h - 1]
    got = model.horizon(h * step / T)[:, 1]
    np.testing.assert_allclose(got, expected, atol=1e-4)


def test_holt_winters_without_statsmodels_says_how_to_install(monkeypatch):
    import teleweld.evaluate._peers as peers

    monkeypatch.setattr(peers, "holtwinters_available", lambda: False)
    with pytest.raises(ImportError, match=r"teleweld\[holtwinters\]"):
        peers.HoltWinters()


@pytest.mark.holtwinters
def test_holt_winters_too_short_a_window_says_its_steps_in_seconds():
    pytest.importorskip("statsmodels")
    import re

    from teleweld.evaluate import HoltWinters
    from teleweld.extrapolation import NoPatternError

    # A 6 s weave in a 10 s window: a season is about 150 steps of about 0.04 s (the step is
    # fitted to the period), two need 12 s.
    params = ExtrapolationParams(fit_window_s=10.0)
    n = params.fit_window_samples
    t = (np.arange(n) - (n - 1)) * T
    poses = poses_from(8.0 * np.sin(2 * np.pi * t / 6.0), 5.0 * t)
    with pytest.raises(NoPatternError) as refused:
        HoltWinters(params).fit(poses)
    found = re.search(
        r"two seasons of (\d+) steps \(([\d.]+) s at ([\d.]+) s a step\), "
        r"the window holds (\d+) steps \(([\d.]+) s\)",
        str(refused.value),
    )
    assert found is not None, str(refused.value)
    m, seasons_s, step, steps, window_s = (float(g) for g in found.groups())
    assert seasons_s == pytest.approx(2 * m * step, rel=1e-5)
    assert window_s == pytest.approx(steps * step, rel=1e-5)
    assert window_s == pytest.approx(10.0, abs=step)  # the window, in whole steps
    assert seasons_s == pytest.approx(12.0, rel=0.05)  # two periods of the weave
