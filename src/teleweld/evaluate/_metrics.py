"""Phase-invariant metrics of an extrapolated weld against the truth at activation.

Once the hand stops, there is no "true future" to compare sample by sample: the welder meant
to continue the pattern, not a particular phase of it. Every metric here therefore compares
what the extrapolation *is* (its period, travel speed, weave width, the shape of one period
and the path speed along it) with what the welder was drawing at the activation instant,
and it measures those quantities from the extrapolated output itself, so that every method
(the paper's and its peers) is treated alike.

Conventions
-----------
* The output is the extrapolation at k = 0, 1, …, M samples after activation; k = 0 is the
  activation instant itself (the model's value there, which a blended model makes equal to the
  last measured sample).
* Only y and z are scored (the weld plane); x and the angles are held by every method.
* Transients of the transition die out within the settling time (:data:`SETTLE_S`, 2.5 s;
  ``settle_samples`` at the output's sample time): the default method's quintic transition
  lasts at most ``transition_max_s`` = 2 s, the paper's blend e^(−τk) at 4 ms is e^(−12.5)
  for τ = 0.02 per sample. The period, speed, width, shape and
  path-speed metrics use the output after it. Every method compared here forecasts "line +
  periodic part", so any whole period after the settling time is representative, and the
  output analysed is the model read over as many samples after settling as the scored
  horizon has (a model is a function of k: it is read on beyond the horizon rather than
  cut to its last seconds, where two or three periods of a slow weave are all that is left).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.signal import welch

from teleweld.motion import SyntheticWeld, WeavePattern, travel_axis, weave_axis

__all__ = [
    "SETTLE_S",
    "ActivationTruth",
    "OutputAnalysis",
    "activation_jump",
    "activation_step_ratio",
    "align_periods",
    "analyse_output",
    "analyse_settled",
    "excess_velocity_jump",
    "output_period",
    "path_speed_profile_error",
    "repeat_misfit",
    "shape_error",
    "tremor_power_ratio",
    "truth_at_activation",
]

SETTLE_S = 2.5
"""Time after activation (s) that the period and shape metrics skip: longer than any compared
method's transition onto its model (the default's lasts at most ``transition_max_s`` = 2 s).
A method that is not "line + periodic part" after it would be scored on what it does later:
every method compared here is."""


def settle_samples_at(sample_time: float) -> int:
    """:data:`SETTLE_S` in samples of ``sample_time`` (s)."""
    if not sample_time > 0:
        raise ValueError(f"sample_time must be > 0, got {sample_time!r}")
    return round(SETTLE_S / sample_time)


PHASE_POINTS = 512
"""Points per period on which shapes and path-speed profiles are compared."""

_FLAT_RMS_MM = 0.05
"""Detrended output RMS (mm) below which an output has no periodic part (a line)."""


@dataclass(frozen=True)
class ActivationTruth:
    """What the welder was drawing at the activation instant (drift frozen there).

    Attributes
    ----------
    pattern : WeavePattern
        The nominal pattern.
    period_s : float
        True period at activation (s); inf for a line.
    width_mm : float
        True lateral peak-to-peak at activation (mm); 0 for a line.
    travel_speed_mm_s : float
        True speed of the centre point along the travel axis (mm/s).
    direction_deg : float
        True travel direction (degrees from +z towards +y).
    scale : float
        width_mm / pattern.width_mm: the drift's scale of the whole figure (1 for a line).
    """

    pattern: WeavePattern
    period_s: float
    width_mm: float
    travel_speed_mm_s: float
    direction_deg: float
    scale: float

    @property
    def is_pattern(self) -> bool:
        """Whether the welder was drawing a periodic pattern."""
        return self.pattern.is_periodic

    def figure(self, n: int = PHASE_POINTS) -> np.ndarray:
        """One period of the figure in y-z (travel removed), phases 2πj/n, shape (n, 2)."""
        theta = 2.0 * math.pi * np.arange(n) / n
        lateral, along = self.pattern.figure(theta)
        n_axis, d_axis = weave_axis(self.direction_deg), travel_axis(self.direction_deg)
        return self.scale * (lateral[:, None] * n_axis + along[:, None] * d_axis)

    def path_speed(self, n: int = PHASE_POINTS) -> np.ndarray:
        """|v| of the torch (travel + figure) over one period at phases 2πj/n (mm/s).

        The figure's derivative is taken spectrally (exact for the band-limited grid).
        """
        fig = self.figure(n)
        k = np.fft.fftfreq(n, 1.0 / n)
        dfig = np.real(np.fft.ifft(1j * k[:, None] * np.fft.fft(fig, axis=0), axis=0))
        rate = 2.0 * math.pi / self.period_s  # dθ/dt
        v = self.travel_speed_mm_s * travel_axis(self.direction_deg) + rate * dfig
        return np.hypot(v[:, 0], v[:, 1])


def truth_at_activation(weld: SyntheticWeld, index: int) -> ActivationTruth:
    """The true pattern parameters of a synthetic weld at one sample.

    Parameters
    ----------
    weld : SyntheticWeld
        The synthetic weld.
    index : int
        The activation sample, 0 ≤ index < len(weld.t).

    Returns
    -------
    ActivationTruth
        Period, width, travel speed and direction at that sample.
    """
    n = weld.t.shape[0]
    if not 0 <= index < n:
        raise ValueError(f"index must be in [0, {n - 1}], got {index}")
    pattern = weld.pattern
    width = float(weld.width[index])
    scale = width / pattern.width_mm if pattern.is_periodic else 1.0
    return ActivationTruth(
        pattern=pattern,
        period_s=float(weld.period[index]),
        width_mm=width,
        travel_speed_mm_s=float(weld.travel_speed[index]),
        direction_deg=float(weld.direction_deg[index]),
        scale=scale,
    )


def _detrend(yz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least-squares line through each column: (residual, intercept, slope per sample)."""
    k = np.arange(yz.shape[0], dtype=float)
    a = np.column_stack([np.ones_like(k), k])
    coef, *_ = np.linalg.lstsq(a, yz, rcond=None)
    return yz - a @ coef, coef[0], coef[1]


def _unbiased_acf(r: np.ndarray, max_lag: int) -> np.ndarray:
    """Σ over columns of Σ_m r_m r_(m−j) / (N − j): the ACF normalised by its overlap."""
    n = r.shape[0]
    size = 1 << int(np.ceil(np.log2(2 * n)))
    spec = np.fft.rfft(r, size, axis=0)
    raw = np.fft.irfft(spec * np.conj(spec), size, axis=0)[: max_lag + 1].sum(axis=1)
    return raw / (n - np.arange(max_lag + 1))


def _parabolic_peak(psi: np.ndarray, j: int) -> float:
    if j <= 0 or j >= psi.shape[0] - 1:
        return float(j)
    y0, y1, y2 = psi[j - 1], psi[j], psi[j + 1]
    denom = y0 - 2.0 * y1 + y2
    return float(j) if denom >= 0 else j + 0.5 * (y0 - y2) / denom


def output_period(yz: np.ndarray, *, min_lag: int = 25) -> float:
    """The period of an output (samples) by its overlap-normalised ACF, sub-sample.

    The ACF of the detrended y and z (summed over both axes, divided by the overlap so every
    multiple of the period stands as high as the first) gives a first period P1: the first
    local maximum whose value is at least 0.8 of the highest, and the peak nearest q·P1, q
    the largest multiple whose overlap is still half the output. That peak is only a first
    guess: on an output of two or three periods of a sharp shape, the overlap normalisation
    and the travel left over by the line fit bend the ACF, and its peak (even refined by a
    parabola) can miss q·P by a percent. The lag is therefore refined to where the output
    repeats itself best (:func:`repeat_misfit`: the mean squared difference between the
    output and itself shifted by the lag, the travel's constant offset removed), searched
    within ±3 % of P1 around the peak: P = lag_q / q (q periods of lever arm). For an output
    that is a line plus an exactly periodic part, the misfit is zero at q·P, so the period is
    exact up to the linear interpolation between samples, whatever the shape.

    Parameters
    ----------
    yz : array_like, shape (M, 2)
        The output's y and z on the sample grid.
    min_lag : int
        Smallest period considered (samples).

    Returns
    -------
    float
        The period in samples, or nan if the output has no periodic part (its detrended RMS
        is below 0.05 mm, or the ACF has no peak that repeats at least half the power).
    """
    yz = np.asarray(yz, dtype=float)
    if yz.ndim != 2 or yz.shape[0] < 4 * min_lag:
        raise ValueError(f"yz must have shape (M, 2) with M >= {4 * min_lag}, got {yz.shape}")
    r, _, _ = _detrend(yz)
    if math.sqrt(np.mean(np.sum(r**2, axis=1))) < _FLAT_RMS_MM:
        return math.nan
    max_lag = yz.shape[0] // 2
    psi = _unbiased_acf(r, max_lag)
    inner = psi[1:-1]
    peaks = np.flatnonzero((inner > psi[:-2]) & (inner >= psi[2:])) + 1
    peaks = peaks[(peaks >= min_lag) & (psi[peaks] > 0.5 * psi[0])]
    if peaks.size == 0:
        return math.nan
    first = int(peaks[np.flatnonzero(psi[peaks] >= 0.8 * psi[peaks].max())[0]])
    p1 = _parabolic_peak(psi, first)
    q = max(1, int(max_lag // p1))
    lo, hi = max(1, round(q * p1 - 0.25 * p1)), min(max_lag - 1, round(q * p1 + 0.25 * p1))
    j = lo + int(np.argmax(psi[lo : hi + 1]))
    return _least_misfit_lag(r, _parabolic_peak(psi, j), 0.03 * p1, max_lag) / q


def repeat_misfit(r: np.ndarray, lag: float) -> float:
    """How badly a signal repeats itself after ``lag`` samples.

    Parameters
    ----------
    r : ndarray, shape (M, c)
        The signal.
    lag : float
        The shift (samples, fractional: r(k + lag) by linear interpolation), 1 ≤ lag ≤ M − 3.

    Returns
    -------
    float
        mean over k of ‖d(k) − d̄‖², d(k) = r(k + lag) − r(k), d̄ its mean over k: zero for
        a line plus a part that repeats every ``lag`` samples (the line's travel over the lag
        is the constant d̄).
    """
    n = r.shape[0]
    if not 1.0 <= lag <= n - 3:
        raise ValueError(f"lag must be in [1, {n - 3}] samples, got {lag!r}")
    whole = math.floor(lag)
    frac = lag - whole
    m = n - whole - 1
    d = (1.0 - frac) * r[whole : whole + m] + frac * r[whole + 1 : whole + 1 + m] - r[:m]
    d -= d.mean(axis=0)
    return float(np.mean(np.sum(d * d, axis=1)))


def _least_misfit_lag(r: np.ndarray, guess: float, reach: float, max_lag: int) -> float:
    """The lag of least :func:`repeat_misfit` within ``reach`` of ``guess``.

    A quarter-sample grid, then a bounded scalar minimisation between the grid minimum's
    neighbours.
    """
    step = 0.25
    # an ACF maximum at its search window's edge has a parabola vertex anywhere: clamp it
    guess = min(max(guess, 1.0), float(max_lag))
    lo, hi = max(1.0, guess - max(reach, 2.0)), min(float(max_lag), guess + max(reach, 2.0))
    grid = np.arange(lo, hi + 0.5 * step, step)
    misfit = np.array([repeat_misfit(r, float(lag)) for lag in grid])
    i = int(np.argmin(misfit))
    a, b = float(grid[max(0, i - 1)]), float(grid[min(grid.size - 1, i + 1)])
    if b <= a:
        return float(grid[i])
    res = minimize_scalar(
        lambda lag: repeat_misfit(r, lag), bounds=(a, b), method="bounded", options={"xatol": 1e-4}
    )
    return float(res.x)


def analyse_settled(
    model: Any,
    samples: int,
    sample_time: float,
    *,
    settle_samples: int | None = None,
    fallback_period: float = math.nan,
    fallback_direction_deg: float = 0.0,
) -> OutputAnalysis:
    """:func:`analyse_output` of a model read over ``samples`` samples after settling.

    The output every score reads: the model's y and z at k = S … S + samples − 1, S the
    settling (default :data:`SETTLE_S` at ``sample_time``), not the scored horizon minus S.

    Parameters
    ----------
    model : Model
        Anything with ``horizon(k)`` returning poses of shape (len(k), 6).
    samples : int
        Samples read after settling.
    sample_time : float
        T in seconds.
    settle_samples : int, optional
        S.
    fallback_period, fallback_direction_deg : float
        As for :func:`analyse_output`.

    Returns
    -------
    OutputAnalysis
    """
    settle = settle_samples_at(sample_time) if settle_samples is None else settle_samples
    out = model.horizon(np.arange(settle, settle + samples))
    return analyse_output(
        out[:, 1:3],
        sample_time,
        settle_samples=0,
        fallback_period=fallback_period,
        fallback_direction_deg=fallback_direction_deg,
    )


def _resample_period(signal: np.ndarray, start: float, period: float, n: int) -> np.ndarray:
    """Signal (M, c) read at start + period·j/n, j = 0..n−1, by linear interpolation."""
    pos = start + period * np.arange(n) / n
    grid = np.arange(signal.shape[0], dtype=float)
    return np.column_stack([np.interp(pos, grid, signal[:, c]) for c in range(signal.shape[1])])


def align_periods(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """The cyclic shift s minimising the RMS distance between a(· + s) and b.

    Both are one period on the same phase grid (n points, columns y and z), means removed.
    The coarse shift is the peak of the circular cross-correlation (FFT); it is refined to a
    fraction of a grid step on the band-limited interpolant.

    Parameters
    ----------
    a, b : array_like, shape (n, c)
        One period each.

    Returns
    -------
    shift : float
        s in grid steps, in [0, n).
    rms : float
        sqrt(mean_j |a(j + s) − b(j)|²) after removing each one's mean.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != b.shape or a.ndim != 2:
        raise ValueError(f"a and b must be (n, c) arrays of one shape, got {a.shape}, {b.shape}")
    a = a - a.mean(axis=0)
    b = b - b.mean(axis=0)
    n = a.shape[0]
    cross = (np.fft.fft(a, axis=0) * np.conj(np.fft.fft(b, axis=0))).sum(axis=1)
    k = np.fft.fftfreq(n, 1.0 / n)

    def corr(s: float) -> float:
        return float(np.real(np.sum(cross * np.exp(2j * math.pi * k * s / n)))) / n

    coarse = np.real(np.fft.ifft(cross))  # coarse[s] = Σ_j a(j + s)·b(j)
    s0 = int(np.argmax(coarse))
    res = minimize_scalar(
        lambda s: -corr(s), bounds=(s0 - 1.0, s0 + 1.0), method="bounded", options={"xatol": 1e-6}
    )
    s = float(res.x) if -res.fun >= coarse[s0] else float(s0)
    msd = np.mean(np.sum(a**2, axis=1)) + np.mean(np.sum(b**2, axis=1)) - 2.0 * corr(s) / n
    return s % n, math.sqrt(max(float(msd), 0.0))


def shape_error(period_yz: np.ndarray, truth: ActivationTruth) -> tuple[float, float]:
    """RMS distance of one extrapolated period to the true figure, relative to the width.

    Parameters
    ----------
    period_yz : array_like, shape (n, 2)
        One period of the output with the travel removed, on n equally spaced phases.
    truth : ActivationTruth
        The truth at activation (a pattern).

    Returns
    -------
    error : float
        RMS distance after the best cyclic phase alignment, divided by the true width
        (0 = the same shape; a flat output gives RMS(figure)/width).
    shift : float
        The aligning shift in grid steps (see :func:`align_periods`).
    """
    if not truth.is_pattern:
        raise ValueError("truth must be a periodic pattern to have a shape error")
    period_yz = np.asarray(period_yz, dtype=float)
    shift, rms = align_periods(period_yz, truth.figure(period_yz.shape[0]))
    return rms / truth.width_mm, shift


def path_speed_profile_error(speed: np.ndarray, truth: ActivationTruth, shift: float) -> float:
    """Relative RMS error of the path speed |v| over one period, phase-aligned.

    Parameters
    ----------
    speed : array_like, shape (n,)
        |v| of the output (travel included, mm/s) over one period on n equally spaced phases.
    truth : ActivationTruth
        The truth at activation (a pattern).
    shift : float
        Phase alignment from :func:`shape_error` (grid steps), applied to ``speed``.

    Returns
    -------
    float
        RMS(|v_out|(j + shift) − |v_true|(j)) / RMS(|v_true|).
    """
    speed = np.asarray(speed, dtype=float)
    true = truth.path_speed(speed.shape[0])
    n = speed.shape[0]
    pos = (np.arange(n) + shift) % n
    aligned = np.interp(pos, np.arange(n + 1), np.append(speed, speed[0]))
    return float(np.sqrt(np.mean((aligned - true) ** 2)) / np.sqrt(np.mean(true**2)))


def _activation_inputs(
    measured: np.ndarray, output: np.ndarray, sample_time: float, *, min_measured: int
) -> tuple[np.ndarray, np.ndarray]:
    """The two sides of an activation as float arrays, checked for the jump metrics.

    Parameters
    ----------
    measured : array_like, shape (N, 3+)
        The measured poses up to activation.
    output : array_like, shape (M, 3+)
        The output from k = 0 (M ≥ 2).
    sample_time : float
        T in seconds (> 0).
    min_measured : int
        Fewest measured samples the metric needs.

    Returns
    -------
    measured, output : ndarray
        The inputs as float arrays.

    Raises
    ------
    ValueError
        If a side is too short or ``sample_time`` is not positive.
    """
    measured = np.asarray(measured, dtype=float)
    output = np.asarray(output, dtype=float)
    if measured.shape[0] < min_measured or output.shape[0] < 2:
        raise ValueError(
            f"measured needs at least {min_measured} samples and output at least 2, "
            f"got {measured.shape[0]} and {output.shape[0]}"
        )
    if not sample_time > 0:
        raise ValueError(f"sample_time must be positive, got {sample_time!r}")
    return measured, output


def activation_jump(
    measured: np.ndarray, output: np.ndarray, sample_time: float
) -> tuple[float, float]:
    """Position and velocity jump at activation, by one-sided first differences.

    Position jump = |out(0) − meas(N−1)| (mm): the model's value at the activation instant
    against the last measured sample. Velocity jump = |v_after − v_before| (mm/s) with the
    backward difference of the measurement v_before = (meas(N−1) − meas(N−2))/T and the
    forward difference of the extrapolation v_after = (out(1) − out(0))/T. (A robot fed
    meas(N−1), out(1), … sees in addition the position jump divided by T.) Only x, y, z count.

    Parameters
    ----------
    measured : array_like, shape (N, 3+)
        The measured poses up to activation (N ≥ 2).
    output : array_like, shape (M, 3+)
        The output from k = 0 (M ≥ 2).
    sample_time : float
        T in seconds.

    Returns
    -------
    position_jump_mm, velocity_jump_mm_s : float
    """
    measured, output = _activation_inputs(measured, output, sample_time, min_measured=2)
    p_jump = float(np.linalg.norm(output[0, :3] - measured[-1, :3]))
    v_before = (measured[-1, :3] - measured[-2, :3]) / sample_time
    v_after = (output[1, :3] - output[0, :3]) / sample_time
    return p_jump, float(np.linalg.norm(v_after - v_before))


def activation_step_ratio(
    measured: np.ndarray, output: np.ndarray, *, head: int = 25, window: int = 250
) -> float:
    """The command's largest per-step velocity change after activation, over the hand's p99.

    On raw 4 ms steps, no smoothing: the robot sees … m(N−2), m(N−1), out(1), out(2), …; the
    per-step velocity change is the norm of the second difference of that sequence in x, y, z
    over its first ``head`` steps (0.1 s), divided by the 99th percentile of the same norm of
    the measurement over its last ``window`` steps (1 s). At most 1: the hand-over asks no
    more of the robot than the hand itself did.

    Parameters
    ----------
    measured : ndarray, shape (N, 6)
        The measured poses up to activation (N ≥ window + 2).
    output : ndarray, shape (M, 6)
        The extrapolation from k = 0 (M ≥ head + 1).
    head, window : int
        Steps after activation, and steps of the hand, compared.

    Returns
    -------
    float
        The ratio (inf if the hand's p99 is 0 and the command's is not).
    """
    path = np.concatenate([measured[-2:, :3], output[1 : head + 1, :3]])
    command = float(np.max(np.linalg.norm(np.diff(path, 2, axis=0), axis=1)))
    hand = np.linalg.norm(np.diff(measured[-window - 2 :, :3], 2, axis=0), axis=1)
    own = float(np.percentile(hand, 99))
    if own <= 0:
        return 0.0 if command <= 0 else math.inf
    return command / own


def excess_velocity_jump(measured: np.ndarray, output: np.ndarray, sample_time: float) -> float:
    """Velocity jump at activation beyond what the hand's own acceleration explains (mm/s).

    The one-sided :func:`activation_jump` charges a continuation with the hand's whole
    velocity change over one cycle, a·T, which for a hand with tremor (8-12 Hz, 0.2 mm RMS:
    a ≈ 1000 mm/s²) is several mm/s even when the hand-over is perfectly smooth. Here the
    measured velocity is first carried one cycle on by the measured acceleration:
    |v_after − (v_before + a_before·T)| with a_before from the last three measured samples,
    i.e. |out(1) − out(0) − 2·(m(N−1) − m(N−2)) + (m(N−2) − m(N−3))| / T. A C2 continuation
    leaves only its jerk, j·T²/… ≈ 0.

    Parameters
    ----------
    measured : array_like, shape (N, 3+)
        The measured poses up to activation (N ≥ 3).
    output : array_like, shape (M, 3+)
        The output from k = 0 (M ≥ 2).
    sample_time : float
        T in seconds.

    Returns
    -------
    float
        The excess velocity jump (x, y, z), mm/s.
    """
    measured, output = _activation_inputs(measured, output, sample_time, min_measured=3)
    m1, m2, m3 = measured[-1, :3], measured[-2, :3], measured[-3, :3]
    predicted_step = 2.0 * (m1 - m2) - (m2 - m3)
    return float(np.linalg.norm(output[1, :3] - output[0, :3] - predicted_step) / sample_time)


def _power_above(x: np.ndarray, fs: float, f_min: float, nperseg: int) -> float:
    f, pxx = welch(x, fs=fs, nperseg=min(nperseg, x.shape[0]), detrend="linear", axis=0)
    df = f[1] - f[0]
    return float(np.sum(pxx[f > f_min]) * df)


def tremor_power_ratio(
    measured_yz: np.ndarray,
    output_yz: np.ndarray,
    sample_time: float,
    *,
    f_min_hz: float = 4.0,
    nperseg: int = 512,
) -> float:
    """Power above ``f_min_hz`` in the output relative to the input (Welch's method).

    Both signals are linearly detrended per Welch segment; the power is the PSD integrated
    over f > f_min_hz, summed over the columns (y and z).

    Parameters
    ----------
    measured_yz : array_like, shape (N, c)
        The input (fit window).
    output_yz : array_like, shape (M, c)
        The output.
    sample_time : float
        T in seconds.
    f_min_hz : float
        Lower edge of the tremor band (Hz), in (0, Nyquist).
    nperseg : int
        Welch segment length in samples (512 = 2.05 s at 250 Hz).

    Returns
    -------
    float
        P_out / P_in (0: all tremor removed; 1: passed unchanged). nan if the input has no
        power above f_min_hz.
    """
    fs = 1.0 / sample_time
    if not 0 < f_min_hz < fs / 2:
        raise ValueError(f"f_min_hz must be in (0, {fs / 2:g}) Hz, got {f_min_hz!r}")
    p_in = _power_above(np.asarray(measured_yz, dtype=float), fs, f_min_hz, nperseg)
    p_out = _power_above(np.asarray(output_yz, dtype=float), fs, f_min_hz, nperseg)
    return p_out / p_in if p_in > 0 else math.nan


@dataclass(frozen=True)
class OutputAnalysis:
    """What an output does after it settles, measured from the output alone.

    Attributes
    ----------
    period_samples : float
        Period by :func:`output_period` (nan: no periodic part).
    velocity : ndarray, shape (2,)
        Mean (y, z) velocity in mm/s, least squares over whole periods.
    period_yz : ndarray, shape (n, 2)
        The first whole period after settling, travel removed, on n phases.
    period_speed : ndarray, shape (n,)
        |v| (travel included) over the same period (mm/s).
    lateral_ptp_mm : float
        Peak-to-peak of ``period_yz`` across the output's own travel direction.
    """

    period_samples: float
    velocity: np.ndarray
    period_yz: np.ndarray
    period_speed: np.ndarray
    lateral_ptp_mm: float

    @property
    def travel_speed(self) -> float:
        """|velocity| in mm/s."""
        return float(np.hypot(*self.velocity))


def analyse_output(
    output_yz: np.ndarray,
    sample_time: float,
    *,
    settle_samples: int | None = None,
    fallback_period: float = math.nan,
    fallback_direction_deg: float = 0.0,
    n: int = PHASE_POINTS,
) -> OutputAnalysis:
    """Measure period, travel velocity, one period's shape and path speed of an output.

    Parameters
    ----------
    output_yz : array_like, shape (M, 2)
        y and z of the output from k = 0.
    sample_time : float
        T in seconds.
    settle_samples : int, optional
        Samples skipped at the start (the transition onto the model); by default
        :data:`SETTLE_S` at ``sample_time``.
    fallback_period : float
        Period (samples) used to cut "one period" when the output has none of its own
        (a line output on a pattern is compared over the true period).
    fallback_direction_deg : float
        Travel direction used for the lateral axis when the output does not travel.
    n : int
        Phase points per period.

    Returns
    -------
    OutputAnalysis
        The measurements.
    """
    yz = np.asarray(output_yz, dtype=float)
    if yz.ndim != 2 or yz.shape[1] != 2:
        raise ValueError(f"output_yz must have shape (M, 2), got {yz.shape}")
    if settle_samples is None:
        settle_samples = settle_samples_at(sample_time)
    if not 0 <= settle_samples < yz.shape[0] // 2:
        raise ValueError(
            f"settle_samples must be in [0, {yz.shape[0] // 2 - 1}] for {yz.shape[0]} samples, "
            f"got {settle_samples}"
        )
    tail = yz[settle_samples:]
    period = output_period(tail)
    cut = period if math.isfinite(period) else fallback_period
    if math.isfinite(cut) and cut > 0:
        whole = max(1, int((tail.shape[0] - 1) // cut))
        span = min(tail.shape[0], math.floor(whole * cut) + 1)
    else:
        span = tail.shape[0]
    _, intercept, slope = _detrend(tail[:span])
    velocity = slope / sample_time
    k = np.arange(tail.shape[0], dtype=float)
    detrended = tail - intercept - k[:, None] * slope
    speed = np.hypot(*np.gradient(tail, sample_time, axis=0).T)
    if math.isfinite(cut) and cut > 0 and cut < tail.shape[0]:
        period_yz = _resample_period(detrended, 0.0, cut, n)
        period_speed = _resample_period(speed[:, None], 0.0, cut, n)[:, 0]
    else:
        period_yz = np.zeros((n, 2))
        period_speed = np.full(n, float(np.hypot(*velocity)))
    v_norm = float(np.hypot(*velocity))
    if v_norm > 1e-9:
        lateral = np.array([velocity[1], -velocity[0]]) / v_norm
    else:
        lateral = weave_axis(fallback_direction_deg)
    proj = period_yz @ lateral
    return OutputAnalysis(
        period_samples=period,
        velocity=velocity,
        period_yz=period_yz,
        period_speed=period_speed,
        lateral_ptp_mm=float(proj.max() - proj.min()),
    )
