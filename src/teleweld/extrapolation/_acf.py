"""The dominant period from the autocorrelation function of the residual, Eq. (4)-(5)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from teleweld.extrapolation._errors import NoPatternError
from teleweld.extrapolation._params import sample_words

__all__ = [
    "PeriodEstimate",
    "acf_at",
    "acf_direct",
    "acf_fft",
    "highest_acf_peak",
    "overlap_normalised_acf",
    "refine_period",
    "sampled_acf_period",
]


def _as_signal(r: np.ndarray, *, joint: bool = False) -> np.ndarray:
    r = np.asarray(r, dtype=float)
    if r.ndim != 1 and not (joint and r.ndim == 2):
        allowed = "of shape (N,) or (N, k)" if joint else "one-dimensional"
        raise ValueError(f"the residual must be {allowed}, got shape {r.shape}")
    return r


def _check_max_lag(max_lag: int, n: int) -> None:
    if not 0 <= max_lag < n:
        raise ValueError(f"max_lag must be in [0, {n - 1}] for {n} samples, got {max_lag}")


def acf_at(r: np.ndarray, lag: int) -> float:
    """One value of the autocorrelation function, Eq. (4).

    Ψ(j) = Σ_m r_m·r_(m−j), summed over the overlap m = j … N−1 (no normalisation). For a
    residual of several axes, shape (N, k), the products are summed over the axes too: the ACF
    of the joint motion.

    Parameters
    ----------
    r : ndarray, shape (N,) or (N, k)
        The residual.
    lag : int
        The lag j in samples, 0 ≤ j < N.

    Returns
    -------
    float
        Ψ(j).
    """
    n = r.shape[0]
    return float(np.vdot(r[lag:], r[: n - lag]))


def acf_direct(r: np.ndarray, max_lag: int) -> np.ndarray:
    """The full autocorrelation function by direct summation, Eq. (4).

    Reference implementation: O(N·m).

    Parameters
    ----------
    r : array_like, shape (N,)
        The residual.
    max_lag : int
        Largest lag m, 0 ≤ m < N.

    Returns
    -------
    ndarray, shape (max_lag + 1,)
        Ψ(0), …, Ψ(m).
    """
    r = _as_signal(r)
    _check_max_lag(max_lag, r.shape[0])
    return np.array([acf_at(r, j) for j in range(max_lag + 1)])


def acf_fft(r: np.ndarray, max_lag: int) -> np.ndarray:
    """The full autocorrelation function by FFT, Eq. (4).

    Zero-padded to at least 2N so the circular correlation equals the linear one:
    O(N log N) for all lags at once.

    Parameters
    ----------
    r : array_like, shape (N,)
        The residual.
    max_lag : int
        Largest lag m, 0 ≤ m < N.

    Returns
    -------
    ndarray, shape (max_lag + 1,)
        Ψ(0), …, Ψ(m).
    """
    r = _as_signal(r)
    n = r.shape[0]
    _check_max_lag(max_lag, n)
    size = 1 << int(np.ceil(np.log2(2 * n)))
    spectrum = np.fft.rfft(r, size)
    return np.fft.irfft(spectrum * np.conj(spectrum), size)[: max_lag + 1]


@dataclass(frozen=True)
class PeriodEstimate:
    """The dominant period of a residual and how it was found.

    Attributes
    ----------
    lag : float
        The period in samples (an integer lag j* for the paper's search).
    sample_time : float
        Sample time T (s).
    peak_ratio : float
        Ψ(j*)/Ψ(0): how strongly the signal repeats after one period (1 for a perfect
        repetition over the whole window, less for a finite overlap or a changing pattern).
    probe_lags, probe_values : ndarray
        The probe lags and Ψ there (empty for a full-ACF search).
    candidate_lags : ndarray
        Probe lags whose two neighbour probes are both lower.
    search_lags, search_values : ndarray
        The lags searched exhaustively and Ψ there, Eq. (5).
    """

    lag: float
    sample_time: float
    peak_ratio: float
    probe_lags: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    probe_values: np.ndarray = field(default_factory=lambda: np.zeros(0))
    candidate_lags: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    search_lags: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    search_values: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def confidence(self) -> float:
        """How far to trust the period: here Ψ(j*)/Ψ(0) (a method's estimate may say more)."""
        return self.peak_ratio

    @property
    def period_s(self) -> float:
        """The period in seconds, P = j*·T."""
        return self.lag * self.sample_time

    @property
    def frequency_hz(self) -> float:
        """The dominant frequency ω̃ = 1/(j*·T), Eq. (5)."""
        return 1.0 / self.period_s


def sampled_acf_period(
    r: np.ndarray, *, horizon: int, probe_spacing: int, sample_time: float
) -> PeriodEstimate:
    """The dominant period by the sampled autocorrelation function, Eq. (4)-(5).

    Ψ is first evaluated only at the probe lags 0, s, 2s, … ≤ m. Candidates are probes whose
    two neighbour probes are both lower (so the zero lag, which has no left neighbour, never
    is one). The candidate with the highest Ψ is taken, and every lag strictly between its two
    neighbours l < j < r is searched; the best lag j* gives the period P = j*·T.

    Parameters
    ----------
    r : array_like, shape (N,) or (N, k)
        The residual of one axis after removing the linear direction (or of k axes, whose
        ACFs are summed).
    horizon : int
        The ACF horizon m in samples; capped at N − 1.
    probe_spacing : int
        Spacing s of the probe lags in samples.
    sample_time : float
        Sample time T in seconds.

    Returns
    -------
    PeriodEstimate
        The period and the probes, candidates and lags searched.

    Raises
    ------
    NoPatternError
        If no probe stands above both its neighbours: the residual shows no period within
        the horizon.
    """
    r = _as_signal(r, joint=True)
    if probe_spacing < 1:
        raise ValueError(f"probe_spacing must be >= 1, got {probe_spacing}")
    n = r.shape[0]
    horizon = min(int(horizon), n - 1)
    probe_lags = np.arange(0, horizon + 1, probe_spacing)
    if probe_lags.size < 3:
        raise NoPatternError(
            f"the ACF horizon of {sample_words(horizon, sample_time)} holds only "
            f"{probe_lags.size} probes at spacing {sample_words(probe_spacing, sample_time)}; "
            "at least 3 are needed"
        )
    probe_values = np.array([acf_at(r, int(j)) for j in probe_lags])
    inner = probe_values[1:-1]
    is_candidate = (inner > probe_values[:-2]) & (inner > probe_values[2:])
    candidate_index = np.flatnonzero(is_candidate) + 1
    if candidate_index.size == 0:
        raise NoPatternError(
            f"no periodic pattern: the ACF has no peak within its horizon of "
            f"{horizon * sample_time:g} s"
        )
    best = candidate_index[np.argmax(probe_values[candidate_index])]
    left, right = int(probe_lags[best - 1]), int(probe_lags[best + 1])
    search_lags = np.arange(left + 1, right)
    search_values = np.array([acf_at(r, int(j)) for j in search_lags])
    lag = int(search_lags[np.argmax(search_values)])
    return PeriodEstimate(
        lag=float(lag),
        sample_time=sample_time,
        peak_ratio=float(search_values.max() / probe_values[0]) if probe_values[0] > 0 else 0.0,
        probe_lags=probe_lags,
        probe_values=probe_values,
        candidate_lags=probe_lags[candidate_index],
        search_lags=search_lags,
        search_values=search_values,
    )


def highest_acf_peak(psi: np.ndarray) -> int:
    """The lag of the highest ACF peak past the first zero crossing: the exhaustive search.

    The peak at lag 0 and its shoulder are excluded by looking only beyond the first lag where
    Ψ falls to zero or below (a zero-mean periodic residual always crosses zero before its
    period); there, a local maximum is a lag j with Ψ(j−1) < Ψ(j) ≥ Ψ(j+1). This is the
    exhaustive counterpart of :func:`sampled_acf_period`.

    Parameters
    ----------
    psi : array_like, shape (m + 1,)
        Ψ(0), …, Ψ(m) from :func:`acf_direct` or :func:`acf_fft`.

    Returns
    -------
    int
        The lag j*.

    Raises
    ------
    NoPatternError
        If Ψ does not cross zero, or has no local maximum after it, within the horizon.
    """
    psi = np.asarray(psi, dtype=float)
    below = np.flatnonzero(psi <= 0.0)
    if below.size == 0:
        raise NoPatternError("no periodic pattern: the ACF does not cross zero within its horizon")
    start = max(int(below[0]), 1)
    inner = psi[1:-1]
    peaks = np.flatnonzero((inner > psi[:-2]) & (inner >= psi[2:])) + 1
    peaks = peaks[peaks > start]
    if peaks.size == 0:
        raise NoPatternError("no periodic pattern: the ACF has no peak within its horizon")
    return int(peaks[np.argmax(psi[peaks])])


def overlap_normalised_acf(r: np.ndarray, lags: np.ndarray) -> np.ndarray:
    """Ψ(j)/(N − j): the ACF of Eq. (4) divided by its overlap, at the given lags.

    Dividing by the overlap removes the raw sum's pull towards short lags (SPEC: "the ACF's
    bias"), at the price that every multiple of the period peaks as high as the first.

    Parameters
    ----------
    r : array_like, shape (N,) or (N, k)
        The residual (k axes are summed).
    lags : array_like of int
        Lags, each in [0, N).

    Returns
    -------
    ndarray
        The normalised ACF at each lag.
    """
    r = _as_signal(r, joint=True)
    n = r.shape[0]
    return np.array([acf_at(r, int(j)) / (n - int(j)) for j in np.asarray(lags)])


def _recent_correlation(r: np.ndarray, lags: np.ndarray, length: int) -> np.ndarray:
    """Mean product of the last ``length`` samples with the samples ``lag`` earlier."""
    n = r.shape[0]
    tail = r[n - length :]
    return np.array([np.vdot(tail, r[n - length - j : n - j]) / length for j in lags])


def _parabolic_vertex(values: np.ndarray, centre: float) -> tuple[float, float]:
    """Sub-sample vertex of three equally spaced values around ``centre``: (lag, value)."""
    left, mid, right = values
    curvature = left - 2.0 * mid + right
    if curvature >= 0:
        return float(centre), float(mid)
    offset = min(0.5, max(-0.5, 0.5 * (left - right) / curvature))
    return centre + offset, mid - 0.25 * (left - right) * offset


def refine_period(
    r: np.ndarray,
    coarse_lag: float,
    *,
    min_periods: int = 2,
    max_periods: int | None = None,
    search: int = 3,
    sample_time: float | None = None,
) -> tuple[float, float, np.ndarray]:
    """Refine a period below one sample, using every multiple of it as lever arm.

    For each multiple m·P of the period (m = 1, 2, …), the last L_m samples are correlated
    with the samples j earlier, for j around m·P, where L_m is the whole number of periods
    (at least ``min_periods``) that still fits before them. Correlating over whole periods of
    the most recent motion cancels the cross term that moves the peaks of a finite window's
    ACF, and weighs the latest rhythm. The peak is located to a fraction of a sample by
    parabolic interpolation, and the period is the least-squares slope of peak_m = m·P
    through the origin, updated after each multiple so the next search starts in the right
    place: an error δ in one peak becomes δ/m in the period.

    Parameters
    ----------
    r : array_like, shape (N,) or (N, k)
        The residual (k axes are summed: one period for the joint motion).
    coarse_lag : float
        Starting estimate of the period in samples (e.g. the paper's j*).
    min_periods : int
        Fewest whole periods correlated for one multiple.
    max_periods : int, optional
        Most whole periods correlated for one multiple (all that fit by default); fewer
        weigh the latest rhythm more.
    search : int
        Half-width in samples of the integer search around each predicted multiple (the
        first multiple is searched more widely, to undo the raw ACF's bias).
    sample_time : float, optional
        T (s): an error then says the samples in seconds too.

    Returns
    -------
    lag : float
        The refined period in samples.
    confidence : float
        The correlation at the first peak over the mean square of the same samples, in
        [−1, 1]: how much of the motion repeats after one period.
    peaks : ndarray, shape (M,)
        The sub-sample peak lags of the multiples used.
    """
    r = _as_signal(r, joint=True)
    n = r.shape[0]
    period = float(coarse_lag)
    if not (2 <= period and (min_periods + 1) * period + search + 1 < n):
        raise NoPatternError(
            f"a period of {sample_words(coarse_lag, sample_time)} needs at least "
            f"{min_periods + 1} periods; the window has {sample_words(n, sample_time)}"
        )
    peaks: list[float] = []
    confidence = 0.0
    m = 1
    while True:
        width = max(search, math.ceil(0.02 * period)) if m == 1 else search
        centre = round(m * period)
        whole = math.floor((n - centre - width - 2) / period)
        if whole < min_periods:
            break
        if max_periods is not None:
            whole = min(whole, max_periods)
        length = round(whole * period)
        lags = np.arange(max(2, centre - width), centre + width + 1)
        values = _recent_correlation(r, lags, length)
        best = int(np.argmax(values[1:-1])) + 1
        peak, value = _parabolic_vertex(values[best - 1 : best + 2], float(lags[best]))
        if m == 1:
            energy = float(_recent_correlation(r, np.array([0]), length)[0])
            confidence = min(1.0, max(-1.0, value / energy)) if energy > 0 else 0.0
        peaks.append(peak)
        multiples = np.arange(1, len(peaks) + 1, dtype=float)
        period = float(np.dot(multiples, peaks) / np.dot(multiples, multiples))
        m += 1
    return period, float(confidence), np.asarray(peaks)
