"""The period at the press: the whole window's rhythm or a drifting cadence's, by forecasts.

A welder's cadence drifts: an operator slows down along a seam, speeds up after a pause. The
period the robot should continue is the one the hand has *at the press*. The whole window's
period (:func:`refined_period`, nonlinear least squares of the line and the model's harmonics;
for one sinusoid in white noise the periodogram's peak, the maximum-likelihood estimate) is
the best there is while the rhythm is steady, but under a drift it is the rhythm of the
window's middle, 7.5 s before the press. A cadence whose frequency changes linearly over the
window (a chirp, :func:`drift_refined_period`) is the simplest model of a drift, and its
frequency at the window's last sample is the rhythm at the press, estimated from the whole
window's evidence rather than from its last few periods alone.

Which of the two holds is not decided by a threshold on the drift but by what the period is
for, continuing the motion (:func:`rhythm_by_forecast`): at the rolling forecast origins of
the model's own cross-validation, each estimate is made from the data before the origin only,
the model (its harmonics and its weighting) is fitted there with that period and chirp, and
it is continued at that period over the motion it has not seen. The estimate whose forecasts
miss least is made once more on the whole window: a steady rhythm keeps the window's period
(the extra parameter only adds variance to the forecasts), a drifting one gets its rhythm at
the press. The drift is bounded (``max_drift``): a change of more than that within one window
is no steady drift to extrapolate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from teleweld.extrapolation._harmonic import line_harmonic_design
from teleweld.extrapolation._selection import harmonic_columns

__all__ = [
    "RHYTHMS",
    "drift_refined_period",
    "fit_sse",
    "refined_period",
    "rhythm_by_forecast",
    "rhythm_estimate",
]

RHYTHMS = ("window", "drifting")
"""The period estimates :func:`rhythm_by_forecast` chooses from, in order of preference."""


def fit_sse(
    joint: np.ndarray,
    lags: np.ndarray,
    harmonics: Sequence[int],
    step: int,
    half_life: float = math.inf,
    drifts: np.ndarray | None = None,
) -> np.ndarray:
    """In-sample weighted squared error of the line and ``harmonics`` of each period in ``lags``.

    Every ``step``-th sample, ending at the last; weights halving every ``half_life``
    samples back from it (uniform for inf). With ``drifts`` the frequency of each model
    changes linearly over the window: f(k) = (1/P)·(1 + c·(k − k̄)/N), k̄ the window's middle
    sample, so that P is the period in the middle and P/(1 + c/2) the period at the last
    sample. The designs of all lags are built and solved together (one batch).

    Parameters
    ----------
    joint : ndarray, shape (N, m)
        The motion of the pattern axes.
    lags : ndarray, shape (L,)
        Periods P (samples).
    harmonics : sequence of int
        The harmonics of each model.
    step : int
        Every how many samples are used.
    half_life : float
        Half-life of the weights (samples).
    drifts : ndarray, shape (L,), optional
        Relative frequency change c over the window of each model (0 by default).

    Returns
    -------
    ndarray, shape (L,)
        The weighted residual sum of squares of each model.
    """
    n = joint.shape[0]
    index = np.arange(n - 1, -1, -step)
    k = index - (n - 1.0)
    lags = np.asarray(lags, dtype=float)
    if drifts is None:
        cycles = np.mod(k[None, :], lags[:, None]) / lags[:, None]
    else:
        middle = -(n - 1.0) / 2.0
        warp = np.asarray(drifts, dtype=float)[:, None] * (k - middle) ** 2 / (2.0 * n)
        cycles = (k[None, :] + warp) / lags[:, None]
        cycles -= np.floor(cycles)
    top = max(harmonics)
    first = np.exp(2j * math.pi * cycles)
    powers = np.cumprod(np.broadcast_to(first[..., None], (*first.shape, top)), axis=2)
    picked = np.asarray(harmonics, dtype=int) - 1
    root = np.exp2(k / (2.0 * half_life))
    design = np.empty((lags.size, k.size, 2 + 2 * picked.size))
    design[:, :, 0] = 1.0
    design[:, :, 1] = k / n
    design[:, :, 2::2] = powers.real[:, :, picked]
    design[:, :, 3::2] = powers.imag[:, :, picked]
    design *= root[None, :, None]
    values = joint[index] * root[:, None]
    gram = np.matmul(design.transpose(0, 2, 1), design)
    coef = np.linalg.solve(gram, np.matmul(design.transpose(0, 2, 1), values[None]))
    return np.sum((values[None] - design @ coef) ** 2, axis=(1, 2))


def refined_period(
    joint: np.ndarray,
    lag: float,
    harmonics: Sequence[int],
    step: int,
    half_life: float = math.inf,
) -> float:
    """The period near ``lag`` that the window fits best (nonlinear least squares).

    Two parabolic steps on :func:`fit_sse`, at ±1 % and ±0.25 % of the period, each vertex
    kept inside its three points: for one sinusoid in white noise and uniform weights, the
    periodogram's peak (maximum likelihood).

    Parameters
    ----------
    joint : ndarray, shape (N, m)
        The motion of the pattern axes.
    lag : float
        Starting period (samples).
    harmonics : sequence of int
        The harmonics fitted with the line.
    step : int
        Every how many samples are used.
    half_life : float
        Half-life of the weights (samples; inf: uniform).

    Returns
    -------
    float
        The refined period (samples), within 1.25 % of ``lag``.
    """
    for delta in (0.01, 0.0025):
        lags = lag * np.array([1.0 - delta, 1.0, 1.0 + delta])
        e = fit_sse(joint, lags, tuple(harmonics), step, half_life)
        curvature = e[0] - 2.0 * e[1] + e[2]
        if curvature > 0:
            lag = float(lags[1] + 0.5 * delta * lag * (e[0] - e[2]) / curvature)
            lag = min(max(lag, lags[0]), lags[2])
        else:
            lag = float(lags[int(np.argmin(e))])
    return lag


def _quadratic_step(e: np.ndarray) -> tuple[float, float]:
    """Minimum of the quadratic through a 3×3 grid of errors at x, y ∈ {−1, 0, 1}, in the box.

    ``e[i, j]`` at x = i − 1, y = j − 1. Least squares for e ≈ a + b·x + c·y + d·x² + f·xy
    + g·y²; the stationary point if the quadratic is convex, clipped to [−1, 1]², else the
    best grid point.
    """
    x, y = np.meshgrid([-1.0, 0.0, 1.0], [-1.0, 0.0, 1.0], indexing="ij")
    x, y = x.ravel(), y.ravel()
    basis = np.column_stack([np.ones(9), x, y, x * x, x * y, y * y])
    _, b, c, d, f, g = np.linalg.lstsq(basis, e.ravel(), rcond=None)[0]
    hessian = np.array([[2.0 * d, f], [f, 2.0 * g]])
    if d > 0 and np.linalg.det(hessian) > 0:
        sx, sy = np.linalg.solve(hessian, [-b, -c])
        return float(np.clip(sx, -1.0, 1.0)), float(np.clip(sy, -1.0, 1.0))
    best = int(np.argmin(e.ravel()))
    return float(x[best]), float(y[best])


def drift_refined_period(
    joint: np.ndarray,
    lag: float,
    harmonics: Sequence[int],
    step: int,
    half_life: float = math.inf,
    max_drift: float = 0.1,
) -> tuple[float, float]:
    """The period at the window's last sample of a rhythm whose frequency drifts linearly.

    The line and the harmonics of a chirp, f(k) = (1/P)·(1 + c·(k − k̄)/N) (:func:`fit_sse`),
    fitted by two quadratic steps on 3×3 grids of (P, c): P at ±1 % then ±0.25 %, c at
    ±0.8·``max_drift`` then ±0.2·``max_drift`` (:func:`_quadratic_step`). The drift is
    bounded by ``max_drift``: a cadence that changes by more than that within one window is
    no steady drift to extrapolate.

    Parameters
    ----------
    joint : ndarray, shape (N, m)
        The motion of the pattern axes.
    lag : float
        Starting period (samples), e.g. the whole window's (:func:`refined_period`).
    harmonics : sequence of int
        The harmonics fitted with the line.
    step : int
        Every how many samples are used.
    half_life : float
        Half-life of the weights (samples; inf: uniform).
    max_drift : float
        Largest relative change c of the frequency over the window.

    Returns
    -------
    lag : float
        The period at the last sample (samples), P/(1 + c·(N − 1)/(2N)).
    chirp : float
        The frequency's change per sample, β = c/(N·P) (cycles per sample²): the phase is
        k/lag + β·k²/2 for k ≤ 0 (:func:`~teleweld.extrapolation.line_harmonic_design`).
    """
    n = joint.shape[0]
    drift = 0.0
    for delta, span in ((0.01, 0.8 * max_drift), (0.0025, 0.2 * max_drift)):
        lags = np.repeat(lag * np.array([1.0 - delta, 1.0, 1.0 + delta]), 3)
        drifts = np.tile(drift + span * np.array([-1.0, 0.0, 1.0]), 3)
        e = fit_sse(joint, lags, tuple(harmonics), step, half_life, drifts).reshape(3, 3)
        sx, sy = _quadratic_step(e)
        lag, drift = lag * (1.0 + delta * sx), drift + span * sy
    return lag / (1.0 + drift * (n - 1.0) / (2.0 * n)), drift / (n * lag)


def rhythm_estimate(
    rhythm: str,
    joint: np.ndarray,
    lag: float,
    harmonics: Sequence[int],
    step: int,
    half_life: float = math.inf,
    max_drift: float = 0.1,
) -> tuple[float, float]:
    """One estimate of the period at the window's end and its chirp (:data:`RHYTHMS`).

    Parameters
    ----------
    rhythm : {"window", "drifting"}
        ``"window"``: :func:`refined_period` (chirp 0); ``"drifting"``:
        :func:`drift_refined_period` started at the window's period.
    joint, lag, harmonics, step, half_life
        As for :func:`refined_period`: the motion, the starting period (samples), the
        harmonics, the sample step and the half-life of the weights (samples).
    max_drift : float
        Bound of the drift (:func:`drift_refined_period`).

    Returns
    -------
    lag : float
        The period at the last sample (samples).
    chirp : float
        The frequency's change per sample (cycles per sample²).
    """
    if rhythm == "window":
        return refined_period(joint, lag, harmonics, step, half_life), 0.0
    if rhythm == "drifting":
        return drift_refined_period(joint, lag, harmonics, step, half_life, max_drift)
    raise ValueError(f"rhythm must be one of {', '.join(RHYTHMS)}, got {rhythm!r}")


def rhythm_by_forecast(
    y: np.ndarray,
    lag: float,
    harmonics: Sequence[int],
    *,
    grid: np.ndarray,
    starts: Sequence[int],
    length: int,
    step: int,
    half_life: float = math.inf,
    max_drift: float = 0.1,
) -> tuple[str, float, float, dict[str, float]]:
    """The rhythm whose period continues the motion best, and that period on the whole window.

    At each forecast origin, ``grid[s]`` for s in ``starts``, every estimate of
    :func:`rhythm_estimate` is made from the samples before it only; the line and
    ``harmonics`` with that period and chirp are fitted there on ``grid`` (weights halving
    every ``half_life`` samples back from the origin, as the model is fitted) and scored on
    the next ``length`` samples of ``grid``, continued at the period (the rhythm at the
    origin, no further drift). The rhythm with the least summed squared error (ties: the
    first of :data:`RHYTHMS`) is estimated again on all of ``y``: the window's unless the
    drift predicts better.

    Parameters
    ----------
    y : ndarray, shape (N, m)
        The motion of the pattern axes (or their residual from a line).
    lag : float
        The chosen period (samples): the start of every refinement.
    harmonics : sequence of int
        The chosen model's harmonics.
    grid : ndarray of int
        The samples the forecasts are fitted and scored on (increasing, ending at N − 1).
    starts : sequence of int
        Position in ``grid`` of each forecast's first test sample.
    length : int
        Test samples (of ``grid``) per forecast.
    step : int
        Every how many samples the period estimates use.
    half_life : float
        Half-life of the model's weights (samples; inf: uniform): the estimates and the
        forecast fits are weighted alike.
    max_drift : float
        Bound of the ``"drifting"`` estimate (:func:`drift_refined_period`).

    Returns
    -------
    rhythm : str
        The one of :data:`RHYTHMS` that predicts best.
    lag : float
        Its period at the window's end (samples).
    chirp : float
        Its frequency's change per sample over the window (0 unless ``"drifting"``).
    errors : dict of str to float
        Summed forecast squared error of every rhythm (mm²).
    """
    columns = harmonic_columns(harmonics)
    top = max(harmonics)
    options = {"half_life": half_life, "max_drift": max_drift}
    errors = dict.fromkeys(RHYTHMS, 0.0)
    for start in starts:
        origin = int(grid[start])
        train, test = grid[:start], grid[start : start + length]
        k_train, k_test = train - (origin - 1.0), test - (origin - 1.0)
        root = np.exp2(k_train / (2.0 * half_life))[:, None]
        for rhythm in RHYTHMS:
            period, chirp = rhythm_estimate(rhythm, y[:origin], lag, harmonics, step, **options)
            design = line_harmonic_design(k_train, period, top, chirp=chirp)[:, columns]
            design[:, 1] /= y.shape[0]
            coef = np.linalg.lstsq(design * root, y[train] * root, rcond=None)[0]
            ahead = line_harmonic_design(k_test, period, top)[:, columns]
            ahead[:, 1] /= y.shape[0]
            errors[rhythm] += float(np.sum((y[test] - ahead @ coef) ** 2))
    best = min(RHYTHMS, key=lambda rhythm: errors[rhythm])
    period, chirp = rhythm_estimate(best, y, lag, harmonics, step, **options)
    return best, period, chirp, errors
