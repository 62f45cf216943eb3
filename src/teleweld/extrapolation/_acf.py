"""The dominant period from the autocorrelation function of the residual, Eq. (4)-(5)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from teleweld.extrapolation._errors import NoPatternError

__all__ = [
    "PeriodEstimate",
    "acf_at",
    "acf_direct",
    "acf_fft",
    "highest_acf_peak",
    "sampled_acf_period",
]


def _as_signal(r: np.ndarray) -> np.ndarray:
    r = np.asarray(r, dtype=float)
    if r.ndim != 1:
        raise ValueError(f"the residual must be one-dimensional, got shape {r.shape}")
    return r


def _check_max_lag(max_lag: int, n: int) -> None:
    if not 0 <= max_lag < n:
        raise ValueError(f"max_lag must be in [0, {n - 1}] for {n} samples, got {max_lag}")


def acf_at(r: np.ndarray, lag: int) -> float:
    """One value of the autocorrelation function, Eq. (4).

    Ψ(j) = Σ_m r_m·r_(m−j), summed over the overlap m = j … N−1 (no normalisation).

    Parameters
    ----------
    r : ndarray, shape (N,)
        The residual.
    lag : int
        The lag j in samples, 0 ≤ j < N.

    Returns
    -------
    float
        Ψ(j).
    """
    n = r.shape[0]
    return float(np.dot(r[lag:], r[: n - lag]))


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
    r : array_like, shape (N,)
        The residual of one axis after removing the linear direction.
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
    r = _as_signal(r)
    if probe_spacing < 1:
        raise ValueError(f"probe_spacing must be >= 1, got {probe_spacing}")
    n = r.shape[0]
    horizon = min(int(horizon), n - 1)
    probe_lags = np.arange(0, horizon + 1, probe_spacing)
    if probe_lags.size < 3:
        raise NoPatternError(
            f"the ACF horizon of {horizon} samples holds only {probe_lags.size} probes "
            f"at spacing {probe_spacing}; at least 3 are needed"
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
