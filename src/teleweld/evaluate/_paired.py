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

from collections.abc import Sequence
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
    wins : int
        Cases where the default's error is the lower.
    difference : float
        median(default) − median(peer) over those cases (negative: the default ahead).
    low, high : float
        The bootstrap interval of ``difference`` (``confidence``); nan with fewer than
        ``min_cases`` cases.
    confidence : float
        Its confidence level.
    """

    n: int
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

    Returns
    -------
    PairedComparison
    """
    a = np.asarray(default, dtype=float)
    b = np.asarray(peer, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"need two sequences of one length, got {a.shape} and {b.shape}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    if resamples < 100:
        raise ValueError(f"resamples must be >= 100, got {resamples!r}")
    if min_cases < 2:
        raise ValueError(f"min_cases must be >= 2, got {min_cases!r}")
    both = np.isfinite(a) & np.isfinite(b)
    a, b = a[both], b[both]
    if a.size == 0:
        return PairedComparison(0, 0, np.nan, np.nan, np.nan, confidence)
    difference = float(np.median(a) - np.median(b))
    low = high = np.nan
    if a.size >= min_cases:
        if np.all(a == a[0]) and np.all(b == b[0]):  # every resample gives the same
            low = high = difference
        else:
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
    return PairedComparison(int(a.size), int(np.sum(a < b)), difference, low, high, confidence)


def _median_difference(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    """median(a) − median(b) along ``axis`` (vectorised for :func:`scipy.stats.bootstrap`)."""
    return np.median(a, axis=axis) - np.median(b, axis=axis)
