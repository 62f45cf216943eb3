"""The paired comparison of two methods' errors against truths known in closed form."""

import math

import numpy as np
import pytest

from teleweld.evaluate import paired_comparison


def test_a_peer_worse_by_exactly_one_on_every_case_is_behind_by_one_for_certain():
    default = np.array([3.0, 7.5, 1.2, 9.9, 4.4, 6.1])
    result = paired_comparison(default, default + 1.0)
    assert result.n == 6 and result.wins == 6
    assert result.difference == pytest.approx(-1.0)
    # every resample of the pairs differs by exactly 1 as well
    assert result.low == pytest.approx(-1.0) and result.high == pytest.approx(-1.0)
    assert result.verdict == "ahead"


def test_a_default_worse_on_every_case_is_behind_and_equal_results_give_a_point():
    default = np.linspace(2.0, 9.0, 8)
    behind = paired_comparison(default, default - 0.5)
    assert behind.wins == 0 and behind.verdict == "behind"
    assert behind.low == pytest.approx(0.5) and behind.high == pytest.approx(0.5)
    same = paired_comparison(np.full(7, 3.0), np.full(7, 2.0))
    assert (same.difference, same.low, same.high) == (1.0, 1.0, 1.0)


def test_cases_either_method_did_not_score_are_left_out():
    default = [1.0, math.nan, 3.0, 4.0, 10.0]
    peer = [2.0, 0.5, math.nan, 3.5, 12.0]
    result = paired_comparison(default, peer)
    # pairs (1, 2), (4, 3.5), (10, 12): medians 4 and 3.5, the default lower on two
    assert result.n == 3 and result.wins == 2
    assert math.isnan(result.low)  # three cases: no interval
    assert result.difference == pytest.approx(0.5)


def test_fewer_than_six_cases_give_no_interval():
    result = paired_comparison([1.0, 2.0, 4.0, 5.0, 6.0], [2.0, 3.0, 5.0, 6.0, 7.0])
    assert result.n == 5 and result.wins == 5
    assert math.isnan(result.low) and math.isnan(result.high)
    assert result.verdict == "open"
    empty = paired_comparison([math.nan], [1.0])
    assert empty.n == 0 and math.isnan(empty.difference)


def test_the_interval_is_as_wide_as_the_statistic_really_varies_and_covers_the_truth():
    # Cases of shared difficulty x, each method's own error on top: the two error
    # distributions are shifts of each other by delta, so their medians differ by delta.
    rng = np.random.default_rng(7)
    delta, n = 0.4, 25

    def draw():
        x = rng.exponential(3.0, n)
        return x + rng.normal(0.0, 1.0, n), x + delta + rng.normal(0.0, 1.0, n)

    # the oracle: how the difference of medians varies over fresh sets of 25 cases
    fresh = [np.median(a) - np.median(b) for a, b in (draw() for _ in range(4000))]
    true_width = float(np.diff(np.quantile(fresh, [0.05, 0.95]))[0])
    widths, covered, trials = [], 0, 160
    for trial in range(trials):
        r = paired_comparison(*draw(), resamples=1000, seed=trial)
        widths.append(r.high - r.low)
        covered += r.low <= -delta <= r.high
    # a percentile interval of a median is a little wide (about 1.1x here, 95 % covered)
    assert 0.8 <= np.mean(widths) / true_width <= 1.3
    assert 0.80 <= covered / trials <= 0.99


def test_bad_arguments_name_the_parameter():
    with pytest.raises(ValueError, match="one length"):
        paired_comparison([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="confidence"):
        paired_comparison([1.0], [1.0], confidence=1.5)
    with pytest.raises(ValueError, match="resamples"):
        paired_comparison([1.0], [1.0], resamples=10)
    with pytest.raises(ValueError, match="min_cases"):
        paired_comparison([1.0], [1.0], min_cases=1)


def test_windows_of_one_recording_count_once_and_give_no_interval():
    # 16 windows cut from one walk: one recording, however many cases
    default = np.linspace(0.2, 3.0, 16)
    result = paired_comparison(default, default + 0.4, groups=["treadmill"] * 16)
    assert (result.n, result.recordings, result.wins) == (16, 1, 16)
    assert math.isnan(result.low) and result.verdict == "open"
    # without the grouping the same numbers are taken for 16 independent cases
    assert paired_comparison(default, default + 0.4).verdict == "ahead"
    with pytest.raises(ValueError, match="groups"):
        paired_comparison(default, default, groups=["a"] * 15)


def test_copies_of_a_case_in_its_own_recording_change_nothing():
    # Each of 20 recordings cut into 5 identical windows: resampling recordings sees the
    # same 20 independent results as the plain bootstrap of 20 cases (the median of a
    # multiset in which every value appears 5 times is the median of the values), while
    # taking the 100 windows for independent cases narrows the interval by about sqrt(5).
    rng = np.random.default_rng(3)
    a, b = rng.exponential(2.0, 20), rng.exponential(2.0, 20) + 0.3
    plain = paired_comparison(a, b, resamples=4000)
    copies = np.repeat(np.arange(20), 5)
    grouped = paired_comparison(a[copies], b[copies], groups=copies.tolist(), resamples=4000)
    naive = paired_comparison(a[copies], b[copies], resamples=4000)
    assert grouped.difference == pytest.approx(plain.difference)
    assert (grouped.n, grouped.recordings) == (100, 20)
    width = plain.high - plain.low
    assert grouped.high - grouped.low == pytest.approx(width, rel=0.15)
    assert grouped.low == pytest.approx(plain.low, abs=0.15 * width)
    assert (naive.high - naive.low) < 0.7 * width


def test_the_recording_interval_covers_the_truth_where_the_case_interval_does_not():
    # 8 recordings of 6 windows each; the peer is better or worse by a whole recording
    # (v per recording, shared by its windows), on top of a true shift of delta.
    rng = np.random.default_rng(11)
    delta, recordings, windows = 0.5, 8, 6
    groups = np.repeat(np.arange(recordings), windows)

    def draw():
        x = rng.exponential(0.2, recordings * windows)
        v = rng.normal(0.0, 1.0, recordings)[groups]
        a = x + rng.normal(0.0, 0.2, x.size)
        return a, x + delta + v + rng.normal(0.0, 0.2, x.size)

    fresh = [np.median(a) - np.median(b) for a, b in (draw() for _ in range(3000))]
    truth = float(np.median(fresh))  # the statistic's centre over fresh recordings
    covered = naive_covered = 0
    trials = 120
    for trial in range(trials):
        a, b = draw()
        r = paired_comparison(a, b, groups=groups.tolist(), resamples=1000, seed=trial)
        covered += r.low <= truth <= r.high
        n = paired_comparison(a, b, resamples=1000, seed=trial)
        naive_covered += n.low <= truth <= n.high
    assert 0.78 <= covered / trials <= 0.99
    # the 48 windows taken for independent cases: about 60 % covered of a promised 90 %
    assert naive_covered / trials < 0.75
