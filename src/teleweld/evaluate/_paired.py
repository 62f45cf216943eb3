"""How sure a per-source verdict is: the default against a peer, case by case.

A source of the real track holds a few to a few dozen cases. Its median is a verdict on
those cases, and a lead of 0.02 % of period or 0.2 % of width in a median of four walks says
nothing about the next four. :func:`paired_comparison` puts beside each median verdict what
the cases themselves say: on how many cases the default was the better, and how far the
difference of the two medians could move had other cases of the same kind been recorded (the
percentile bootstrap over cases, each case resampled with both methods' results on it, so
that a hard case counts against both).
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.stats import bootstrap

__all__ = ["PairedComparison", "paired_comparison"]


@dataclass(frozen=True)
class PairedComparison:
    """The default against one peer over the cases both scored.

    Attributes
    ----------
    n : int
        Cases with a finite result of both.
    recordings : int
        The independent recordings among them (``n`` when no ``groups`` were given).
    wins : int
        Cases where the default's error is the lower.
    difference : float
        median(default) − median(peer) over those cases (negative: the default ahead).
    low, high : float
        The bootstrap interval of ``difference`` (``confidence``); nan with fewer than
        ``min_cases`` recordings.
    confidence : float
        Its confidence level.
    """

    n: int
    recordings: int
    wins: int
    difference: float
    low: float
    high: float
    confidence: float

    @property
    def verdict(self) -> str:
        """``"ahead"`` (the whole interval below 0), ``"behind"`` (above) or ``"open"``."""
        if self.high < 0.0:
            return "ahead"
        if self.low > 0.0:
            return "behind"
        return "open"


def paired_comparison(
    default: Sequence[float],
    peer: Sequence[float],
    *,
    confidence: float = 0.9,
    resamples: int = 4000,
    seed: int = 0,
    min_cases: int = 6,
    groups: Sequence[Hashable] | None = None,
) -> PairedComparison:
    """Compare two methods' errors on the same cases.

    Parameters
    ----------
    default, peer : sequence of float
        Errors per case, in the same case order (nan: not scored; the case is left out).
    confidence : float
        Level of the interval, in (0, 1).
    resamples : int
        Bootstrap resamples.
    seed : int
        Seed of the resampling (the report is reproducible).
    min_cases : int
        Fewest cases for an interval (≥ 2): below six, a resample of n cases is one of only
        C(2n − 1, n) ≤ 126 distinct multisets, and a percentile interval of a median from so
        few is no interval (a resample of four cases has at most ten distinct medians).
        With ``groups``, the fewest recordings.
    groups : sequence of hashable, optional
        The recording each case was cut from (same length as ``default``): the bootstrap
        then resamples recordings with all their cases. None: every case its own.

    Returns
    -------
    PairedComparison
    """
    a = np.asarray(default, dtype=float)
    b = np.asarray(peer, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"need two sequences of one length, got {a.shape} and {b.shape}")
    if groups is not None and len(groups) != a.size:
        raise ValueError(f"groups must have one entry per case ({a.size}), got {len(groups)}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    if resamples < 100:
        raise ValueError(f"resamples must be >= 100, got {resamples!r}")
    if min_cases < 2:
        raise ValueError(f"min_cases must be >= 2, got {min_cases!r}")
    both = np.isfinite(a) & np.isfinite(b)
    a, b = a[both], b[both]
    if groups is None:
        label = np.arange(a.size)
    else:
        label = np.unique(
            [str(g) for g, kept in zip(groups, both, strict=True) if kept], return_inverse=True
        )[1]
    recordings = int(np.unique(label).size)
    if a.size == 0:
        return PairedComparison(0, 0, 0, np.nan, np.nan, np.nan, confidence)
    difference = float(np.median(a) - np.median(b))
    low = high = np.nan
    if recordings >= min_cases:
        if np.all(a == a[0]) and np.all(b == b[0]):  # every resample gives the same
            low = high = difference
        elif recordings == a.size:
            result = bootstrap(
                (a, b),
                _median_difference,
                n_resamples=resamples,
                vectorized=True,
                paired=True,
                confidence_level=confidence,
                method="percentile",
                rng=np.random.default_rng(seed),
            )
            low = float(result.confidence_interval.low)
            high = float(result.confidence_interval.high)
        else:
            low, high = _cluster_interval(a, b, label, confidence, resamples, seed)
    wins = int(np.sum(a < b))
    return PairedComparison(int(a.size), recordings, wins, difference, low, high, confidence)


def _cluster_interval(
    a: np.ndarray, b: np.ndarray, label: np.ndarray, confidence: float, resamples: int, seed: int
) -> tuple[float, float]:
    """Percentile interval of median(a) − median(b), resampling whole recordings.

    Each resample draws as many recordings as there are, with replacement, and takes every
    case of each drawn recording (both methods' results on it).
    """
    rng = np.random.default_rng(seed)
    members = [np.flatnonzero(label == g) for g in range(int(label.max()) + 1)]
    draws = rng.integers(0, len(members), size=(resamples, len(members)))
    statistic = np.empty(resamples)
    for r, drawn in enumerate(draws):
        rows = np.concatenate([members[g] for g in drawn])
        statistic[r] = np.median(a[rows]) - np.median(b[rows])
    tail = 50.0 * (1.0 - confidence)
    low, high = np.percentile(statistic, [tail, 100.0 - tail])
    return float(low), float(high)


def _median_difference(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    """median(a) − median(b) along ``axis`` (vectorised for :func:`scipy.stats.bootstrap`)."""
    return np.median(a, axis=axis) - np.median(b, axis=axis)
