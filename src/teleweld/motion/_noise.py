"""Band-limited Gaussian noise: the raw material of tremor, wobble, drift and wander."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["band_limited_noise"]

_MIN_BINS = 20
"""Frequency bins the noise is generated with in its band, at least (sets the record length)."""


def band_limited_noise(
    rng: np.random.Generator,
    n: int,
    sample_time: float,
    band_hz: tuple[float, float],
    rms: float,
    *,
    columns: int = 1,
) -> np.ndarray:
    """Gaussian noise whose power lies entirely in a frequency band, scaled to an RMS.

    White Gaussian noise is filtered by an ideal band-pass (its FFT bins outside ``band_hz``
    and the DC bin are set to zero) and scaled so that its RMS over the generated record is
    exactly ``rms``. The record is at least long enough for :data:`_MIN_BINS` frequency bins
    to fall in the band (so a slow band such as 0-0.05 Hz is generated over 400 s even when
    only a few seconds are asked for); the first ``n`` samples are returned. For records at
    least that long the RMS of the result is ``rms`` exactly; for shorter ones it is a
    sample of a process with that RMS.

    Parameters
    ----------
    rng : numpy.random.Generator
        The source of randomness.
    n : int
        Number of samples, at least 1.
    sample_time : float
        Time between samples in seconds, positive.
    band_hz : tuple of float
        ``(low, high)`` in Hz with ``0 <= low < high <= 0.5 / sample_time``.
    rms : float
        Root mean square of each column, at least 0 (0 gives zeros).
    columns : int
        Independent noise signals, at least 1.

    Returns
    -------
    ndarray, shape (n, columns)
        The noise, zero mean.
    """
    if n < 1:
        raise ValueError(f"n must be at least 1 (got {n})")
    if not (math.isfinite(sample_time) and sample_time > 0):
        raise ValueError(f"sample_time must be positive (got {sample_time})")
    low, high = (float(f) for f in band_hz)
    nyquist = 0.5 / sample_time
    if not (0.0 <= low < high <= nyquist):
        raise ValueError(
            f"band_hz must satisfy 0 <= low < high <= {nyquist:g} Hz (Nyquist), got {band_hz}"
        )
    if not (math.isfinite(rms) and rms >= 0):
        raise ValueError(f"rms must be at least 0 (got {rms})")
    if columns < 1:
        raise ValueError(f"columns must be at least 1 (got {columns})")
    if rms == 0:
        return np.zeros((n, columns))
    length = max(n, math.ceil(_MIN_BINS / ((high - low) * sample_time)))
    white = rng.standard_normal((length, columns))
    spectrum = np.fft.rfft(white, axis=0)
    frequency = np.fft.rfftfreq(length, d=sample_time)
    outside = (frequency < low) | (frequency > high) | (frequency == 0.0)
    spectrum[outside] = 0.0
    noise = np.fft.irfft(spectrum, n=length, axis=0)
    noise *= rms / np.sqrt(np.mean(noise**2, axis=0))
    return noise[:n].copy()
