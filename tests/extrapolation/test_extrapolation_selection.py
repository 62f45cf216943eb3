"""Harmonic selection and rolling-origin cross-validation against closed forms and brute force."""

import math

import numpy as np
import pytest
from scipy import signal as sps

from teleweld.extrapolation import (
    BlockStatistics,
    harmonic_columns,
    harmonic_variance,
    line_harmonic_design,
    risk_selected_harmonics,
    rolling_origin_sse,
)

N = 1875
LAG = 187.5  # 10 whole periods in the window


def _fit(y, lag=LAG, harmonics=12):
    k = np.arange(y.shape[0]) - (y.shape[0] - 1.0)
    design = line_harmonic_design(k, lag, harmonics)
    design[:, 1] /= y.shape[0]
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    pairs = coef[2:].reshape(harmonics, 2, -1).transpose(0, 2, 1)
    return pairs, y - design @ coef


def test_white_noise_coefficient_variance_is_two_sigma_squared_over_n():
    # Closed form: least squares of a cos/sin pair on N samples of white noise σ has
    # var(a) = var(b) = 2σ²/N. The estimate is the larger of the two sides' spectra, so it
    # may only err upwards: E[max] of two means of 3 bins each is about 1.3× the mean.
    rng = np.random.default_rng(0)
    sigma = 1.5
    ratio = []
    for _ in range(20):
        _, residual = _fit(rng.normal(0, sigma, (N, 2)))
        ratio.append(harmonic_variance(residual, LAG, 12) / (2 * sigma**2 / N))
    assert 1.0 < np.mean(ratio) < 1.45


def test_weighted_variance_uses_the_effective_sample_size():
    # Σw²/(Σw)² replaces 1/N: weights halving every 500 samples.
    rng = np.random.default_rng(1)
    y = rng.normal(0, 1.0, N)
    _, residual = _fit(y[:, None])
    w = np.exp2((np.arange(N) - (N - 1)) / 500.0)
    got = harmonic_variance(residual, LAG, 6, w)
    want = 2.0 * np.sum(w**2) / np.sum(w) ** 2
    assert np.median(got) == pytest.approx(want, rel=0.2)


def test_coloured_noise_variance_matches_the_spread_over_seeds():
    # Monte Carlo truth: band-limited noise (1-3.5 Hz at 125 Hz) hides harmonics 2-5 of a
    # 1.5 s period, leaves the others nearly clean; the estimate follows the spread.
    rng = np.random.default_rng(2)
    b, a = sps.butter(4, [1.0, 3.5], btype="band", fs=125.0)
    estimates, coefficients = [], []
    for _ in range(150):
        e = sps.lfilter(b, a, rng.normal(0, 1, N + 2000))[2000:]
        pairs, residual = _fit(e[:, None], harmonics=8)
        coefficients.append(pairs[:, 0, :])
        estimates.append(harmonic_variance(residual, LAG, 8)[:, 0])
    spread = np.var(np.array(coefficients), axis=0).mean(axis=1)
    mean = np.mean(estimates, axis=0)
    assert np.all(mean[1:5] > 0.8 * spread[1:5]) and np.all(mean[1:5] < 1.6 * spread[1:5])
    assert spread[1:5].min() > 20 * spread[6:].max()  # the test means something


def test_a_pure_sinusoid_in_white_noise_keeps_one_harmonic():
    # Harmonics 2-12 are noise: with v known, Σ_axes |ĉ|²/v ~ χ²₄, kept when above 4t
    # (t = 3: P(χ²₄ > 12) = e⁻⁶·7 = 1.7 %, the estimated v only lowers it); the fundamental
    # always stays, and most fits keep it alone.
    false, alone, fits = 0, 0, 60
    for seed in range(fits):
        rng = np.random.default_rng(seed)
        k = np.arange(N)
        y = np.column_stack(
            [5.0 * np.sin(2 * np.pi * k / LAG + 0.4), 2.0 * np.cos(2 * np.pi * k / LAG)]
        ) + rng.normal(0, 1.0, (N, 2))
        pairs, residual = _fit(y)
        kept = risk_selected_harmonics(pairs, harmonic_variance(residual, LAG, 12), 3.0)
        assert kept[0] == 1
        false += len(kept) - 1
        alone += kept == (1,)
    rate = math.exp(-6.0) * 7.0
    assert false <= fits * 11 * rate + 3 * math.sqrt(fits * 11 * rate)
    assert alone >= 0.75 * fits


def test_a_triangle_wave_keeps_its_odd_harmonics_above_the_noise():
    # Triangle of amplitude A: harmonic h (odd) has amplitude 8A/(π²h²), even ones none.
    # With σ = 0.05 mm white noise, v = 2σ²/N ≈ 2.7e-6: odd harmonics up to 11 stand far
    # above 3·2v (11: 8·6/(π²·121) = 0.040 mm, power 1.6e-3), even ones are noise.
    rng = np.random.default_rng(5)
    k = np.arange(N)
    y = 6.0 * sps.sawtooth(2 * np.pi * k / LAG + np.pi / 2, 0.5) + rng.normal(0, 0.05, N)
    pairs, residual = _fit(y[:, None])
    amplitude = np.hypot(pairs[:, 0, 0], pairs[:, 0, 1])
    odd = np.arange(1, 13, 2)
    np.testing.assert_allclose(amplitude[odd - 1], 48 / (np.pi**2 * odd**2), atol=0.01)
    kept = risk_selected_harmonics(pairs, harmonic_variance(residual, LAG, 12), 3.0)
    assert set(odd[:6]) <= set(kept)
    assert len(set(kept) - set(odd)) <= 1  # at most one even harmonic by chance


def test_a_harmonic_below_its_noise_is_left_out_one_above_is_kept():
    # Known coefficients and a known variance: the rule's arithmetic.
    pairs = np.zeros((3, 2, 2))
    pairs[0, 0] = (5.0, 0.0)
    pairs[1, 0] = (0.3, 0.0)  # power 0.09 < 3 · (2 · 2 · 0.01) = 0.12
    pairs[2, 1] = (0.0, 0.4)  # power 0.16 > 0.12
    variance = np.full((3, 2), 0.01)
    assert risk_selected_harmonics(pairs, variance, 3.0) == (1, 3)
    assert risk_selected_harmonics(pairs, variance, 2.0) == (1, 2, 3)


def _pairs_with_ratios(ratios, v=0.01):
    # Harmonic h gets power ratio · 2·Σ_axes v on the first axis's cosine: two axes, v each.
    pairs = np.zeros((len(ratios), 2, 2))
    pairs[:, 0, 0] = np.sqrt(np.asarray(ratios) * 2.0 * 2.0 * v)
    return pairs, np.full((len(ratios), 2), v)


def test_the_harmonic_above_a_strong_one_is_judged_by_the_neighbour_threshold():
    # Known powers over variance: h2 strong (6 ≥ 5), h3 at 2.5 passes 2 but not 3, h4 at
    # 2.5 follows h3, which is not strong, so it faces 3 again.
    pairs, variance = _pairs_with_ratios([1000.0, 6.0, 2.5, 2.5])
    assert risk_selected_harmonics(pairs, variance, 3.0) == (1, 2)
    assert risk_selected_harmonics(pairs, variance, 3.0, neighbour_threshold=2.0) == (1, 2, 3)
    # A strong fundamental does not lower the bar for h2: every shape has a fundamental.
    pairs, variance = _pairs_with_ratios([1000.0, 2.5, 2.5])
    assert risk_selected_harmonics(pairs, variance, 3.0, neighbour_threshold=2.0) == (1,)
    # A strong run continues while each harmonic is strong: 6, 6, then 2.5 is kept.
    pairs, variance = _pairs_with_ratios([1000.0, 6.0, 6.0, 2.5, 2.5])
    got = risk_selected_harmonics(pairs, variance, 3.0, neighbour_threshold=2.0)
    assert got == (1, 2, 3, 4)
    # Strong but not kept (a threshold above ``strong``) lowers nothing.
    pairs, variance = _pairs_with_ratios([1000.0, 5.5, 2.5])
    assert risk_selected_harmonics(pairs, variance, 6.0, neighbour_threshold=2.0) == (1,)
    # A gap below a strong harmonic (a triangle: h3 strong, h2 absent) keeps the bar at 3:
    # its h4 is zero by symmetry.
    pairs, variance = _pairs_with_ratios([1000.0, 0.5, 6.0, 2.5])
    assert risk_selected_harmonics(pairs, variance, 3.0, neighbour_threshold=2.0) == (1, 3)
    # ``strong`` itself: 4.9 is not strong at 5, 5.1 is, 6 is not at 7.
    for ratios, strong, want in (
        ([1000.0, 4.9, 2.5], 5.0, (1, 2)),
        ([1000.0, 5.1, 2.5], 5.0, (1, 2, 3)),
        ([1000.0, 6.0, 2.5], 7.0, (1, 2)),
    ):
        pairs, variance = _pairs_with_ratios(ratios)
        got = risk_selected_harmonics(pairs, variance, 3.0, neighbour_threshold=2.0, strong=strong)
        assert got == want, (ratios, strong)
    # Strength is each harmonic's own power over its own variance: h2's power 6 × its cost,
    # but h3's variance 10× larger, still passes at 2.5 × its own cost.
    pairs, variance = _pairs_with_ratios([1000.0, 6.0, 2.5])
    pairs[2] *= math.sqrt(10.0)
    variance[2] *= 10.0
    assert risk_selected_harmonics(pairs, variance, 3.0, neighbour_threshold=2.0) == (1, 2, 3)


def test_noise_next_to_a_strong_harmonic_passes_at_the_chi_square_rate():
    # Oracle: with the variance known, Σ over two axes of (a² + b²)/v ~ χ²₄ for a harmonic
    # with no power. Beside a strong h2 the noise-only h3 faces 2 (P(χ²₄ > 8)), h5 and
    # above face 3 (P(χ²₄ > 12)) unless the one below passed strongly (P(χ²₄ > 20), rare).
    from scipy import stats

    rng = np.random.default_rng(7)
    draws, v = 4000, 0.01
    passed = np.zeros(8)
    for _ in range(draws):
        pairs = rng.normal(0.0, math.sqrt(v), (8, 2, 2))
        pairs[0, 0, 0] += 5.0
        pairs[1, 0, 0] += 2.0  # h2: power 4 against 2·2·0.01, strong
        kept = risk_selected_harmonics(
            pairs, np.full((8, 2), v), 3.0, neighbour_threshold=2.0, strong=5.0
        )
        passed[np.asarray(kept) - 1] += 1
    for h, rate in ((3, stats.chi2.sf(8.0, 4)), (6, stats.chi2.sf(12.0, 4))):
        spread = math.sqrt(draws * rate * (1 - rate))
        assert abs(passed[h - 1] - draws * rate) < 4 * spread, (h, passed[h - 1], draws * rate)


def test_rolling_origin_sse_equals_refitting_on_every_prefix():
    # Oracle: numpy.linalg.lstsq on the samples before each origin, weighted, scored plainly.
    rng = np.random.default_rng(3)
    n, per_block = 600, 20
    k = np.arange(n) - (n - 1.0)
    design = line_harmonic_design(k, 75.0, 4)
    design[:, 1] /= n
    y = rng.normal(0, 1.0, (n, 2)) + np.sin(2 * np.pi * k / 75.0)[:, None] + 0.01 * k[:, None]
    w = np.exp2(k / 150.0)
    columns = harmonic_columns((1, 3))
    origins = [18, 20, 25]
    got = rolling_origin_sse(
        BlockStatistics.of(design, y, per_block, w),
        BlockStatistics.of(design, y, per_block),
        columns,
        origins,
        horizon=4,
    )
    want = []
    for o in origins:
        train, test = slice(0, o * per_block), slice(o * per_block, (o + 4) * per_block)
        root = np.sqrt(w[train])[:, None]
        coef, *_ = np.linalg.lstsq(design[train][:, columns] * root, y[train] * root, rcond=None)
        want.append(np.sum((y[test] - design[test][:, columns] @ coef) ** 2))
    np.testing.assert_allclose(got, want, rtol=1e-8)


def test_block_statistics_drop_the_leading_rows_that_fill_no_block():
    design = np.ones((23, 2))
    stats = BlockStatistics.of(design, np.arange(23.0)[:, None], 5)
    assert stats.blocks == 4
    assert stats.energy[0] == pytest.approx(sum(i * i for i in range(3, 8)))


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: harmonic_columns((0,)), "harmonic numbers must be >= 1"),
        (lambda: harmonic_variance(np.zeros(10), 20.0, 2), "lag must be in"),
        (
            lambda: risk_selected_harmonics(np.zeros((2, 1, 3)), np.zeros((2, 1))),
            "need coefficients",
        ),
        (
            lambda: risk_selected_harmonics(np.zeros((2, 1, 2)), np.zeros((2, 1)), -1.0),
            "threshold must be >= 0",
        ),
        (
            lambda: risk_selected_harmonics(
                np.zeros((2, 1, 2)), np.zeros((2, 1)), neighbour_threshold=-1.0
            ),
            "neighbour_threshold must be >= 0",
        ),
        (
            lambda: risk_selected_harmonics(np.zeros((2, 1, 2)), np.zeros((2, 1)), strong=-1.0),
            "strong must be >= 0",
        ),
        (lambda: BlockStatistics.of(np.ones((3, 1)), np.ones((3, 1)), 5), "at least one block"),
    ],
)
def test_bad_input_is_named(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_rolling_origin_rejects_origins_outside_the_window():
    stats = BlockStatistics.of(np.ones((40, 2)), np.ones((40, 1)), 10)
    with pytest.raises(ValueError, match="origins must lie in"):
        rolling_origin_sse(stats, stats, np.array([0]), [3], horizon=2)
    assert math.isfinite(float(rolling_origin_sse(stats, stats, np.array([0]), [2], 2)[0]))
