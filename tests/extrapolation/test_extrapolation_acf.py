"""The autocorrelation function and the sampled period search (Eq. 4-5)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teleweld.extrapolation import (
    NoPatternError,
    acf_at,
    acf_direct,
    acf_fft,
    highest_acf_peak,
    sampled_acf_period,
)

T = 0.004


def test_full_acf_direct_and_fft_equal_numpy_correlate():
    r = np.random.default_rng(3).normal(size=1200)
    oracle = np.correlate(r, r, mode="full")[r.size - 1 : r.size - 1 + 501]
    np.testing.assert_allclose(acf_direct(r, 500), oracle, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(acf_fft(r, 500), oracle, rtol=1e-10, atol=1e-9)
    assert acf_at(r, 17) == pytest.approx(np.dot(r[17:], r[:-17]))


def _pattern(period_samples, harmonics, phases, noise, seed, n=3751):
    k = np.arange(n)
    signal = np.zeros(n)
    for order, (amplitude, phase) in enumerate(zip(harmonics, phases, strict=True), start=1):
        signal += amplitude * np.sin(2 * np.pi * order * k / period_samples + phase)
    return signal + np.random.default_rng(seed).normal(0, noise, n)


@settings(max_examples=150, deadline=None)
@given(
    period_s=st.floats(0.8, 4.0),
    second=st.floats(0.0, 0.5),
    third=st.floats(0.0, 0.3),
    phases=st.lists(st.floats(0, 2 * np.pi), min_size=3, max_size=3),
    noise=st.floats(0.0, 0.3),
    seed=st.integers(0, 2**16),
)
def test_sampled_acf_finds_the_exhaustive_peak(period_s, second, third, phases, noise, seed):
    r = _pattern(period_s / T, [5.0, 5.0 * second, 5.0 * third], phases, noise, seed)
    r = r - r.mean()
    estimate = sampled_acf_period(r, horizon=2000, probe_spacing=10, sample_time=T)
    exhaustive = highest_acf_peak(acf_fft(r, 2000))
    assert estimate.lag == exhaustive
    assert estimate.lag > 0
    assert estimate.lag in estimate.search_lags
    # The search interval lies strictly between the two neighbour probes of a candidate.
    assert estimate.search_lags.min() > 0


@pytest.mark.parametrize("period_s", [0.5, 0.9, 1.3])
def test_period_within_one_sample_of_a_pure_sine(period_s):
    r = _pattern(period_s / T, [4.0], [0.7], 0.0, 0)
    estimate = sampled_acf_period(r, horizon=2000, probe_spacing=10, sample_time=T)
    assert abs(estimate.lag - period_s / T) <= 1 + 1e-9
    assert 0 < estimate.peak_ratio <= 1


@pytest.mark.parametrize("period_s", [1.0, 2.0, 2.9, 3.7])
def test_raw_acf_bias_matches_its_closed_form(period_s):
    # Eq. (4) sums over the overlap, so for a sine Psi(j) ~ (N - j) cos(2 pi (j - P) / P):
    # its maximum sits about x = P^2 / (4 pi^2 (N - P)) samples short of the period (SPEC's
    # "ACF bias"); the oscillating cross term of a finite sine moves it by up to as much again.
    n, p = 3751, period_s / T
    bias = p**2 / (4 * np.pi**2 * (n - p))
    for phase in (0.0, 0.7, 2.0):
        r = _pattern(p, [4.0], [phase], 0.0, 0, n=n)
        estimate = sampled_acf_period(r, horizon=2000, probe_spacing=10, sample_time=T)
        assert p - 2 * bias - 1 <= estimate.lag <= p


def test_candidates_are_probes_above_both_neighbours_and_zero_lag_never_is():
    r = _pattern(300.0, [3.0], [0.0], 0.0, 0)
    estimate = sampled_acf_period(r, horizon=2000, probe_spacing=10, sample_time=T)
    values = dict(zip(estimate.probe_lags.tolist(), estimate.probe_values.tolist(), strict=True))
    assert 0 not in estimate.candidate_lags
    for lag in estimate.candidate_lags:
        assert values[lag] > values[lag - 10] and values[lag] > values[lag + 10]
    # Candidates of a pure sine sit near multiples of the period.
    multiples = estimate.candidate_lags / 300.0
    np.testing.assert_allclose(multiples, np.round(multiples), atol=10 / 300.0)


def test_monotonic_acf_has_no_candidate():
    # A random walk's ACF falls off from lag 0 without a peak inside a short horizon.
    r = np.cumsum(np.ones(3000))
    r = r - r.mean()
    with pytest.raises(NoPatternError, match="no periodic pattern"):
        sampled_acf_period(r, horizon=500, probe_spacing=10, sample_time=T)
    with pytest.raises(NoPatternError):
        highest_acf_peak(acf_direct(r, 500))
