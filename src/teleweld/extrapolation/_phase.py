"""The rhythm's own phase: harmonics fitted along it, not along a clock of one period.

A person does not repeat a weave like a metronome. Each stroke of a pen, each step, each
shoulder swing takes a little more or less time than the last. Fitted against one period P
over a 15 s window, the harmonics of such a motion smear: every cycle sits a little earlier or
later on the clock's phase, a sharp corner is averaged with its neighbours, and the higher
harmonics leak into sidebands where they look like noise and are dropped. A welder's shape is
what repeats from cycle to cycle at the cycle's own pace.

This is what vibration analysis calls order tracking: resample a rotating machine's signal at
equal shaft angle instead of equal time, and its orders (harmonics) stand out sharp. Here the
"shaft angle" is measured from the motion itself:

- :func:`rhythm_phase`: complex demodulation at the chosen period. Each axis times e^(−i2πk/P),
  smoothed with a two-period triangular window (a one-period mean applied twice: zero at every
  harmonic of P, so the shape does not leak into the phase), gives the fundamental's slowly
  varying complex amplitude; the angle of the axes' sum, each weighted by the conjugate of its
  mean, is the phase deviation θ_k from the clock, and φ_k = 2πk/P + θ_k the rhythm's phase.
- :func:`phase_design`: the line and the harmonics of φ, the columns of
  :func:`~teleweld.extrapolation.line_harmonic_design` with φ in place of 2πk/P.
- :func:`uniform_phase_resample`: a signal read at equal steps of φ, where
  :func:`~teleweld.extrapolation.harmonic_variance` reads the noise next to each harmonic
  without the sidebands a wandering pace leaves there.
- :func:`onto_clock`: coefficients fitted along φ, turned so that the clock of the
  extrapolation, 2πk/P from the last sample, starts at the rhythm's phase there.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "onto_clock",
    "phase_design",
    "rhythm_phase",
    "uniform_phase_resample",
]


def _moving_mean(x: np.ndarray, length: int) -> np.ndarray:
    """Mean over ``length`` samples around each sample; at the ends the nearest full window."""
    n = x.shape[0]
    length = max(1, min(length, n))
    prefix = np.concatenate([np.zeros((1, *x.shape[1:]), dtype=x.dtype), np.cumsum(x, axis=0)])
    low = np.clip(np.arange(n) - length // 2, 0, n - length)
    return (prefix[low + length] - prefix[low]) / length


def rhythm_phase(y: np.ndarray, lag: float) -> np.ndarray:
    """Phase deviation θ_k of the motion's fundamental from a clock of period ``lag``.

    Parameters
    ----------
    y : array_like, shape (N,) or (N, m)
        The pattern axes (their residual from the line), uniformly sampled; the last sample
        is k = 0.
    lag : float
        The period P (samples), 2 ≤ P ≤ N.

    Returns
    -------
    ndarray, shape (N,)
        θ_k (rad, unwrapped): the fundamental of y is at phase 2πk/P + θ_k + c, c the
        window's mean phase. Constant (0) for a motion that repeats exactly every P;
        θ_k = 2πk(1/P' − 1/P) + const for one that repeats every P', except within one
        period of either end, where the window cannot be centred and θ is that of the
        nearest full window (the last cycles' mean phase; continuing θ's slope there instead
        was tried and follows the last cycle's wobble: real-track shape error 7.8 → 10.3 %).

    Notes
    -----
    With d_c,k the two-period triangular mean of y_c,k·e^(−i2πk/P) and d̄_c its mean over the
    window, θ_k = arg Σ_c conj(d̄_c)·d_c,k: axes that move in quadrature (a circle) add up
    instead of cancelling, and an axis without the fundamental adds nothing.
    """
    y = np.asarray(y, dtype=float)
    y = y[:, None] if y.ndim == 1 else y
    n = y.shape[0]
    if not 2 <= lag <= n:
        raise ValueError(f"lag must be in [2, {n}] samples, got {lag!r}")
    k = np.arange(n) - (n - 1.0)
    demodulated = y * np.exp(-2j * math.pi * k / lag)[:, None]
    length = max(1, round(lag))
    smooth = _moving_mean(_moving_mean(demodulated, length), length)
    combined = smooth @ np.conj(smooth.mean(axis=0))
    if not np.all(np.isfinite(combined)) or np.max(np.abs(combined)) == 0.0:
        return np.zeros(n)
    return np.unwrap(np.angle(combined))


def phase_design(
    theta: np.ndarray, lag: float, harmonics: int, rows: np.ndarray | None = None
) -> np.ndarray:
    """Columns [1, k/N, cos φ, sin φ, …, cos Hφ, sin Hφ] with φ_k = 2πk/P + θ_k.

    Parameters
    ----------
    theta : ndarray, shape (N,)
        :func:`rhythm_phase` (zeros: the clock's own harmonics).
    lag : float
        P (samples), > 0.
    harmonics : int
        H ≥ 1.
    rows : ndarray of int, optional
        Only these samples' rows (a fit that uses every ``decimation``-th sample need not
        build the others); all N by default.

    Returns
    -------
    ndarray, shape (N, 2 + 2H) or (len(rows), 2 + 2H)
        In the column order of :func:`~teleweld.extrapolation.line_harmonic_design` (k
        divided by N here, as the default method scales it); the rows of the whole design.
    """
    theta = np.asarray(theta, dtype=float)
    if not lag > 0 or harmonics < 1:
        raise ValueError(f"need lag > 0 and harmonics >= 1, got {lag!r}, {harmonics!r}")
    n = theta.shape[0]
    index = np.arange(n) if rows is None else np.asarray(rows)
    k = index - (n - 1.0)
    phi = 2.0 * math.pi * np.mod(k, lag) / lag + theta[index]
    angle = np.multiply.outer(phi, np.arange(1, harmonics + 1))
    out = np.empty((index.shape[0], 2 + 2 * harmonics))
    out[:, 0] = 1.0
    out[:, 1] = k / n
    out[:, 2::2] = np.cos(angle)
    out[:, 3::2] = np.sin(angle)
    return out


def uniform_phase_resample(
    x: np.ndarray, theta: np.ndarray, lag: float
) -> tuple[np.ndarray, float]:
    """``x`` read at N equal steps of the rhythm's phase φ_k = 2πk/P + θ_k.

    Parameters
    ----------
    x : ndarray, shape (N,) or (N, m)
    theta : ndarray, shape (N,)
        :func:`rhythm_phase`.
    lag : float
        P (samples).

    Returns
    -------
    resampled : ndarray, shape (N, m)
        Linear interpolation at equal phase steps from φ_0 to φ_(N−1).
    lag : float
        The period in steps of the new grid: 2π over the phase step.

    Raises
    ------
    ValueError
        If φ does not increase (a phase track that runs backwards is no rhythm).
    """
    x = np.asarray(x, dtype=float)
    x = x[:, None] if x.ndim == 1 else x
    n = x.shape[0]
    phi = 2.0 * math.pi * (np.arange(n) - (n - 1.0)) / lag + np.asarray(theta, dtype=float)
    if np.any(np.diff(phi) <= 0):
        raise ValueError("the rhythm's phase does not increase from sample to sample")
    grid = np.linspace(phi[0], phi[-1], n)
    out = np.column_stack([np.interp(grid, phi, x[:, c]) for c in range(x.shape[1])])
    return out, 2.0 * math.pi * (n - 1) / (phi[-1] - phi[0])


def onto_clock(
    cosines: np.ndarray, sines: np.ndarray, theta_end: float
) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients along φ turned onto the clock 2πk/P that starts at φ = θ_end at k = 0.

    a_h·cos(h(2πk/P + θ)) + b_h·sin(h(2πk/P + θ)) = a'_h·cos(h·2πk/P) + b'_h·sin(h·2πk/P)
    with a'_h − i·b'_h = (a_h − i·b_h)·e^(ihθ).

    Parameters
    ----------
    cosines, sines : ndarray, shape (H,) or (H, m)
        a_h, b_h fitted along φ.
    theta_end : float
        θ at the last sample.

    Returns
    -------
    tuple of ndarray
        a'_h, b'_h.
    """
    a = np.asarray(cosines, dtype=float)
    b = np.asarray(sines, dtype=float)
    h = np.arange(1, a.shape[0] + 1).reshape((-1,) + (1,) * (a.ndim - 1))
    turned = (a - 1j * b) * np.exp(1j * h * theta_end)
    return turned.real, -turned.imag
