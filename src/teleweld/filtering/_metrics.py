"""Quality metrics of a filtered signal against its ground truth: lag, error, smoothness.

Pure functions of sampled arrays; time runs along axis 0.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["lag_by_cross_correlation", "peak_jerk", "rms_error"]


def _as_signal(name: str, x: object) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim not in (1, 2) or a.shape[0] == 0:
        raise ValueError(
            f"{name} must be a non-empty array of shape (N,) or (N, k), got shape {a.shape}"
        )
    if not np.isfinite(a).all():
        raise ValueError(f"{name} contains NaN or infinite values; drop or fill them first")
    return a


def _check_dt(dt: float) -> float:
    dt = float(dt)
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be a finite number > 0 s, got {dt!r}")
    return dt


def lag_by_cross_correlation(
    reference: np.ndarray, signal: np.ndarray, dt: float, max_lag_s: float
) -> float:
    r"""Delay of ``signal`` behind ``reference``, from the peak of their cross-correlation.

    For every integer lag :math:`k` with :math:`|k|\,dt \le` ``max_lag_s`` the Pearson
    correlation of ``reference[n]`` with ``signal[n + k]`` over the overlapping samples is
    computed (means and scales taken over that overlap, columns of 2-D inputs pooled into
    one common lag). The best lag is refined to a fraction of a sample by a parabola through
    the peak and its two neighbours.

    Parameters
    ----------
    reference : array_like, shape (N,) or (N, k)
        The true signal, sampled every ``dt``.
    signal : array_like, same shape
        The signal whose delay is measured, on the same time grid.
    dt : float
        Sample interval, s.
    max_lag_s : float
        Largest delay searched, either way, s; at least one sample and less than the
        signals' duration.

    Returns
    -------
    float
        The lag in seconds; positive if ``signal`` lags ``reference``
        (``signal(t) ≈ reference(t - lag)``).

    Raises
    ------
    ValueError
        If the shapes differ, a value is not finite, a signal is constant over an overlap,
        or the correlation peaks at ±``max_lag_s`` (then the true lag may be larger: raise
        ``max_lag_s``).
    """
    ref = _as_signal("reference", reference)
    sig = _as_signal("signal", signal)
    if ref.shape != sig.shape:
        raise ValueError(
            f"reference and signal must have the same shape, got {ref.shape} and {sig.shape}"
        )
    dt = _check_dt(dt)
    n = ref.shape[0]
    max_lag_s = float(max_lag_s)
    if not (math.isfinite(max_lag_s) and dt <= max_lag_s < (n - 2) * dt):
        raise ValueError(
            f"max_lag_s must be in [{dt:g}, {(n - 2) * dt:g}) s (one sample up to the signals' "
            f"duration), got {max_lag_s!r}"
        )
    if ref.ndim == 1:
        ref, sig = ref[:, None], sig[:, None]
    kmax = math.floor(max_lag_s / dt + 1e-9)
    lags = np.arange(-kmax, kmax + 1)
    corr = np.empty(lags.size)
    for i, k in enumerate(lags):
        if k >= 0:
            a, b = ref[: n - k], sig[k:]
        else:
            a, b = ref[-k:], sig[: n + k]
        a = a - a.mean(axis=0)
        b = b - b.mean(axis=0)
        den = math.sqrt(float(np.sum(a * a)) * float(np.sum(b * b)))
        if den == 0.0:
            raise ValueError(
                "reference or signal is constant over the overlap at lag "
                f"{k * dt:g} s; a lag cannot be measured on a constant"
            )
        corr[i] = float(np.sum(a * b)) / den
    i = int(np.argmax(corr))
    if i == 0 or i == lags.size - 1:
        raise ValueError(
            f"the cross-correlation peaks at the edge of the search ({lags[i] * dt:g} s); "
            f"raise max_lag_s above {max_lag_s:g} s"
        )
    c_m, c_0, c_p = corr[i - 1], corr[i], corr[i + 1]
    curvature = c_m - 2.0 * c_0 + c_p
    frac = 0.5 * (c_m - c_p) / curvature if curvature < 0.0 else 0.0
    return float((lags[i] + frac) * dt)


def rms_error(reference: np.ndarray, signal: np.ndarray) -> float | np.ndarray:
    """Root-mean-square difference of ``signal`` from ``reference`` along time (axis 0).

    Parameters
    ----------
    reference, signal : array_like, shape (N,) or (N, k)
        Samples on the same time grid.

    Returns
    -------
    float or ndarray of shape (k,)
        The RMS error, per column for 2-D inputs, in the signals' unit.
    """
    ref = _as_signal("reference", reference)
    sig = _as_signal("signal", signal)
    if ref.shape != sig.shape:
        raise ValueError(
            f"reference and signal must have the same shape, got {ref.shape} and {sig.shape}"
        )
    r = np.sqrt(np.mean((sig - ref) ** 2, axis=0))
    return float(r) if r.ndim == 0 else r


def peak_jerk(signal: np.ndarray, dt: float) -> float | np.ndarray:
    r"""Largest magnitude of the third finite difference divided by :math:`dt^3`.

    :math:`\max_n |x_{n+3} - 3x_{n+2} + 3x_{n+1} - x_n| / dt^3`, exact for a cubic.
    A step of height :math:`h` in ``signal`` shows as :math:`2h/dt^3`.

    Parameters
    ----------
    signal : array_like, shape (N,) or (N, k)
        Samples every ``dt``, N >= 4.
    dt : float
        Sample interval, s.

    Returns
    -------
    float or ndarray of shape (k,)
        Peak jerk in the signal's unit per s³, per column for 2-D inputs.
    """
    x = _as_signal("signal", signal)
    dt = _check_dt(dt)
    if x.shape[0] < 4:
        raise ValueError(
            f"signal needs at least 4 samples for a third difference, got {x.shape[0]}"
        )
    j = np.max(np.abs(np.diff(x, n=3, axis=0)), axis=0) / dt**3
    return float(j) if j.ndim == 0 else j
