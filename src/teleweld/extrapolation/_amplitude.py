"""Amplitude correction from the last periods of the residual, Eq. (17)-(18)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from teleweld.extrapolation._errors import InsufficientDataError
from teleweld.extrapolation._params import sample_words

__all__ = ["AmplitudeCorrection", "amplitude_correction", "period_extremes"]


@dataclass(frozen=True)
class AmplitudeCorrection:
    """Gain and offset that give the extrapolated pattern the measured extremes.

    Attributes
    ----------
    gain : float
        g = (μmax − μmin)/(max S − min S), Eq. (17).
    offset : float
        o = μmax − g·max S (mm). The paper's Eq. (18) reads o = μmax − max S, which holds only
        for g = 1; with this offset the extrapolated maxima equal μmax and the minima μmin.
    mu_max, mu_min : float
        Medians of the per-period maxima and minima of the residual (mm).
    """

    gain: float
    offset: float
    mu_max: float
    mu_min: float


def period_extremes(
    residual: np.ndarray, lag: float, periods: int, *, sample_time: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Maximum and minimum of the residual in each of the last periods before activation.

    Period q (q = 0 the most recent) covers the window indices in (N−1−(q+1)·P, N−1−q·P].

    Parameters
    ----------
    residual : ndarray, shape (N,)
        The residual over the fit window.
    lag : float
        The period P in samples.
    periods : int
        How many periods.
    sample_time : float, optional
        T (s): the error then says the samples in seconds too.

    Returns
    -------
    maxima, minima : ndarray, shape (periods,)
        Per-period extremes, most recent first.
    """
    residual = np.asarray(residual, dtype=float)
    last = residual.shape[0] - 1
    if last - periods * lag < -1e-9:
        raise InsufficientDataError(
            f"the fit window of {sample_words(residual.shape[0], sample_time)} holds "
            f"{residual.shape[0] / lag:.1f} periods of {sample_words(lag, sample_time)}; "
            f"the amplitude needs the last {periods}"
        )
    maxima = np.empty(periods)
    minima = np.empty(periods)
    for q in range(periods):
        end = last - q * lag
        first = max(0, math.floor(end - lag) + 1)
        segment = residual[first : math.floor(end) + 1]
        maxima[q] = segment.max()
        minima[q] = segment.min()
    return maxima, minima


def amplitude_correction(
    residual: np.ndarray,
    lag: float,
    spline_max: float,
    spline_min: float,
    periods: int = 3,
    *,
    sample_time: float | None = None,
) -> AmplitudeCorrection:
    """Scale and shift the spline to the median extremes of the last periods, Eq. (17)-(18).

    Parameters
    ----------
    residual : ndarray, shape (N,)
        The residual over the fit window.
    lag : float
        The period P in samples.
    spline_max, spline_min : float
        max and min of the spline over one period.
    periods : int
        Number of most recent periods whose extremes are used (the paper: 3).
    sample_time : float, optional
        T (s): an error then says the samples in seconds too.

    Returns
    -------
    AmplitudeCorrection
        Gain, offset and the median extremes.
    """
    maxima, minima = period_extremes(residual, lag, periods, sample_time=sample_time)
    mu_max, mu_min = float(np.median(maxima)), float(np.median(minima))
    spread = spline_max - spline_min
    if spread <= 1e-12 * max(1.0, abs(spline_max)):
        gain = 1.0  # a flat spline has no shape to scale
    else:
        gain = (mu_max - mu_min) / spread
    return AmplitudeCorrection(
        gain=gain, offset=mu_max - gain * spline_max, mu_max=mu_max, mu_min=mu_min
    )
