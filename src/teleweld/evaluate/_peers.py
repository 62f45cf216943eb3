"""Peer methods behind the core's :class:`~teleweld.extrapolation.Method` interface.

* :class:`SineTemplate` — the method the paper compares itself with (its reference [20],
  Eto & Asada 2019): per axis a linear trend plus one sine at the dominant DFT frequency.
* :class:`SeasonalNaive` — repeat the last period of the residual plus the linear drift,
  the period from the ACF.
* :class:`HoltWinters` — additive trend and season (statsmodels ``ExponentialSmoothing``,
  an optional dependency), fitted on a decimated grid.

Every peer makes the same line-or-pattern decision as the paper (each axis's residual RMS
against the tremor threshold), holds x and the angles, and joins its output to the last
measured sample with the paper's decaying position blend, Eq. (20) — on every extrapolated
axis, lines included — so continuity is scored on the forecast, not on a missing blend.
"""

from __future__ import annotations

import logging
import math
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any, Protocol

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.signal import butter, sosfiltfilt

from teleweld.extrapolation import (
    AXES,
    Blend,
    ExtrapolationModel,
    ExtrapolationParams,
    LinearFit,
    MethodFactory,
    NoPatternError,
    acf_fft,
    check_window,
    classify_residual,
    fit_linear_direction,
    highest_acf_peak,
    register_method,
)

__all__ = [
    "PEERS",
    "HoltWinters",
    "PeerModel",
    "SeasonalNaive",
    "SineTemplate",
    "acf_common_period",
    "decimate_to_season",
    "dominant_sine",
    "holtwinters_available",
    "register_peers",
]

_log = logging.getLogger(__name__)


class _Axis(Protocol):
    mode: str

    def value(self, k: float) -> float: ...

    def values(self, k: np.ndarray) -> np.ndarray: ...

    def summary(self) -> dict[str, Any]: ...


def _axis_summary(axis: Any, **extra: float) -> dict[str, Any]:
    """A peer axis's fit as plain JSON-ready values, read from its accessors.

    Parameters
    ----------
    axis : peer axis
        Has ``mode``, ``residual_rms_mm``, ``slope_mm_per_s`` and ``period_s``.
    **extra : float
        Method-specific values appended to the summary.

    Returns
    -------
    dict
        ``mode``, ``residual_rms_mm``, ``slope_mm_per_s``, ``period_s`` and ``extra``.
    """
    return {
        "mode": axis.mode,
        "residual_rms_mm": axis.residual_rms_mm,
        "slope_mm_per_s": axis.slope_mm_per_s,
        "period_s": axis.period_s,
        **extra,
    }


@dataclass(frozen=True)
class _LineAxis:
    """π1 + π2·k·T + ε_k."""

    linear: LinearFit
    residual_rms_mm: float
    blend: Blend
    mode: str = "line"

    def value(self, k: float) -> float:
        return (
            self.linear.intercept
            + self.linear.slope * self.linear.sample_time * k
            + (self.blend.value(k))
        )

    def values(self, k: np.ndarray) -> np.ndarray:
        k = np.asarray(k, dtype=float)
        return (
            self.linear.intercept
            + self.linear.slope * self.linear.sample_time * k
            + (self.blend.values(k))
        )

    period_s = None

    @property
    def slope_mm_per_s(self) -> float:
        return self.linear.slope

    def summary(self) -> dict[str, Any]:
        return _axis_summary(self)


@dataclass(frozen=True)
class _SineAxis:
    """π1 + π2·k·T + A·sin(2π f k T + φ) + ε_k."""

    linear: LinearFit
    residual_rms_mm: float
    blend: Blend
    frequency_hz: float
    amplitude_mm: float
    phase_rad: float
    mode: str = "pattern"

    def value(self, k: float) -> float:
        t = k * self.linear.sample_time
        return (
            self.linear.intercept
            + self.linear.slope * t
            + self.amplitude_mm * math.sin(2.0 * math.pi * self.frequency_hz * t + self.phase_rad)
            + self.blend.value(k)
        )

    def values(self, k: np.ndarray) -> np.ndarray:
        t = np.asarray(k, dtype=float) * self.linear.sample_time
        return (
            self.linear.intercept
            + self.linear.slope * t
            + self.amplitude_mm * np.sin(2.0 * math.pi * self.frequency_hz * t + self.phase_rad)
            + self.blend.values(np.asarray(k, dtype=float))
        )

    @property
    def period_s(self) -> float:
        return 1.0 / self.frequency_hz

    @property
    def slope_mm_per_s(self) -> float:
        return self.linear.slope

    def summary(self) -> dict[str, Any]:
        return _axis_summary(self, amplitude_mm=self.amplitude_mm, phase_rad=self.phase_rad)


@dataclass(frozen=True)
class _TableAxis:
    """intercept + slope·k + table((k + phase0)/spacing, periodic, linear) + ε_k."""

    intercept: float
    slope_per_sample: float
    table: np.ndarray
    spacing: float
    phase0: float
    residual_rms_mm: float
    blend: Blend
    sample_time: float
    mode: str = "pattern"

    def __post_init__(self) -> None:
        object.__setattr__(self, "_closed", np.append(self.table, self.table[0]))
        object.__setattr__(self, "_list", [*self.table.tolist(), float(self.table[0])])

    @property
    def period_samples(self) -> float:
        """Period of the table in samples."""
        return self.table.shape[0] * self.spacing

    def value(self, k: float) -> float:
        n = self.table.shape[0]
        u = math.fmod((k + self.phase0) / self.spacing, n)
        if u < 0.0:
            u += n
        i = min(int(u), n - 1)
        frac = u - i
        tab = self._list  # type: ignore[attr-defined]
        periodic = tab[i] + frac * (tab[i + 1] - tab[i])
        return self.intercept + self.slope_per_sample * k + periodic + self.blend.value(k)

    def values(self, k: np.ndarray) -> np.ndarray:
        k = np.asarray(k, dtype=float)
        n = self.table.shape[0]
        u = np.mod((k + self.phase0) / self.spacing, n)
        periodic = np.interp(u, np.arange(n + 1), self._closed)  # type: ignore[attr-defined]
        return self.intercept + self.slope_per_sample * k + periodic + self.blend.values(k)

    @property
    def period_s(self) -> float:
        return self.period_samples * self.sample_time

    @property
    def slope_mm_per_s(self) -> float:
        return self.slope_per_sample / self.sample_time

    def summary(self) -> dict[str, Any]:
        return _axis_summary(self)


class PeerModel(ExtrapolationModel):
    """A fitted peer extrapolation: the :class:`~teleweld.extrapolation.Model` protocol.

    Parameters
    ----------
    method : str
        Name of the method.
    sample_time : float
        T in seconds.
    last_pose : array_like, shape (6,)
        The pose at activation; components that are not extrapolated hold it.
    axes : mapping of str to axis
        The extrapolated axes by name (``"y"``, ``"z"``).
    info : mapping, optional
        Method-specific facts for the summary.
    """


def _blend_to(measured_last: float, unblended_at_0: float, decay: float) -> Blend:
    return Blend(position=float(measured_last - unblended_at_0), decay=decay)


def _blended(make: Callable[..., _Axis], measured_last: float, decay: float) -> _Axis:
    """A pattern axis joined to the last measured sample by the position blend, Eq. (20).

    The axis is built once without a blend to read its value at k = 0, then again with the
    blend that carries the difference to ``measured_last`` away at rate ``decay``.

    Parameters
    ----------
    make : callable
        Builds the axis from its blend, ``make(blend=...)``.
    measured_last : float
        The axis's last measured sample (mm).
    decay : float
        Blend decay per sample.

    Returns
    -------
    axis
        The blended axis; its value at k = 0 is ``measured_last``.
    """
    unblended = make(blend=Blend(decay=decay))
    return make(blend=_blend_to(measured_last, unblended.value(0), decay))


class _PeerBase:
    """Shared steps: window, linear direction, per-axis decision, line axes."""

    name = "peer"

    def __init__(
        self, params: ExtrapolationParams | None = None, *, axes: Sequence[str] = ("y", "z")
    ) -> None:
        self.params = params if params is not None else ExtrapolationParams()
        self.axes = tuple(axes)
        self._started = 0.0

    def _prepare(self, poses: np.ndarray) -> tuple[np.ndarray, dict[str, LinearFit], set[str]]:
        self._started = time.perf_counter()
        p = self.params
        window = check_window(poses, p)
        linear = {
            name: fit_linear_direction(window[:, AXES.index(name)], p.sample_time)
            for name in self.axes
        }
        pattern = {
            name
            for name, fit in linear.items()
            if classify_residual(fit.residual, p.tremor_threshold_mm).is_pattern
        }
        return window, linear, pattern

    def _common_lag(self, linear: dict[str, LinearFit], pattern: set[str]) -> int:
        """One period lag for the pattern axes (:func:`acf_common_period`), 0 without any.

        Parameters
        ----------
        linear : dict of str to LinearFit
            The linear fit of every extrapolated axis, from :meth:`_prepare`.
        pattern : set of str
            The axes decided to be patterns.

        Returns
        -------
        int
            The lag in samples.
        """
        if not pattern:
            return 0
        residuals = [linear[a].residual for a in self.axes if a in pattern]
        return acf_common_period(residuals, self.params.acf_horizon)

    def _elapsed(self) -> float:
        """Seconds since :meth:`_prepare` began this fit."""
        return time.perf_counter() - self._started

    def _line(self, window: np.ndarray, name: str, fit: LinearFit) -> _LineAxis:
        blend = _blend_to(window[-1, AXES.index(name)], fit.intercept, self.params.blend_decay)
        return _LineAxis(linear=fit, residual_rms_mm=fit.residual_rms, blend=blend)


class SineTemplate(_PeerBase):
    """Linear trend plus one sine per axis (the paper's reference [20], Eto & Asada 2019).

    For each pattern axis, the residual r of the linear fit (Eq. 1-2) is modelled as
    A·sin(2π f t + φ). f starts at the peak of the Hann-windowed, 8× zero-padded DFT of r
    within [``f_min``, ``f_max_hz``] (``f_min`` = 2 periods per window) and is refined by
    least squares (for each f, A and φ by linear least squares; f by a bounded scalar search
    within one zero-padded bin of the peak). Line or pattern as the paper decides.

    Parameters
    ----------
    params : ExtrapolationParams, optional
        Sample time, fit window, tremor threshold, blend decay.
    f_max_hz : float
        Highest weave frequency considered (Hz); above is tremor.
    """

    name = "sine"

    def __init__(
        self,
        params: ExtrapolationParams | None = None,
        *,
        axes: Sequence[str] = ("y", "z"),
        f_max_hz: float = 4.0,
    ) -> None:
        super().__init__(params, axes=axes)
        if not 0 < f_max_hz < 0.5 / self.params.sample_time:
            raise ValueError(f"f_max_hz must be in (0, Nyquist), got {f_max_hz!r}")
        self.f_max_hz = f_max_hz

    def fit(self, poses: np.ndarray) -> PeerModel:
        """Fit on the fit window ending at the last row of ``poses`` (N, 6)."""
        p = self.params
        window, linear, pattern = self._prepare(poses)
        axes: dict[str, _Axis] = {}
        for name, fit in linear.items():
            if name not in pattern:
                axes[name] = self._line(window, name, fit)
                continue
            f, amp, phase = dominant_sine(fit.residual, p.sample_time, self.f_max_hz)
            make = partial(
                _SineAxis, fit, fit.residual_rms, frequency_hz=f, amplitude_mm=amp, phase_rad=phase
            )
            axes[name] = _blended(make, window[-1, AXES.index(name)], p.blend_decay)
        return PeerModel(self.name, p.sample_time, window[-1], axes, fit_s=self._elapsed())


def dominant_sine(
    r: np.ndarray, sample_time: float, f_max_hz: float, pad: int = 8
) -> tuple[float, float, float]:
    """The dominant sine of a residual: frequency (Hz), amplitude (mm), phase at the last sample.

    Parameters
    ----------
    r : ndarray, shape (N,)
        Residual, the last sample at t = 0.
    sample_time : float
        T in seconds.
    f_max_hz : float
        Highest frequency searched.
    pad : int
        Zero-padding factor of the DFT.

    Returns
    -------
    frequency_hz, amplitude_mm, phase_rad : float
        r(t) ≈ A·sin(2π f t + φ) with t = 0 at the last sample.
    """
    r = np.asarray(r, dtype=float)
    n = r.shape[0]
    t = (np.arange(n) - (n - 1)) * sample_time
    size = pad * (1 << int(np.ceil(np.log2(n))))
    spec = np.abs(np.fft.rfft(r * np.hanning(n), size))
    freqs = np.fft.rfftfreq(size, sample_time)
    f_min = 2.0 / (n * sample_time)
    band = (freqs >= f_min) & (freqs <= f_max_hz)
    if not np.any(band):
        raise NoPatternError(f"no frequency in [{f_min:.3f}, {f_max_hz:g}] Hz for the sine")
    f0 = float(freqs[band][np.argmax(spec[band])])
    df = freqs[1] - freqs[0]

    def lsq(f: float) -> tuple[float, np.ndarray]:
        basis = np.column_stack([np.sin(2 * math.pi * f * t), np.cos(2 * math.pi * f * t)])
        coef, *_ = np.linalg.lstsq(basis, r, rcond=None)
        return float(np.sum((r - basis @ coef) ** 2)), coef

    res = minimize_scalar(
        lambda f: lsq(f)[0],
        bounds=(max(f0 - df, f_min), f0 + df),
        method="bounded",
        options={"xatol": 1e-7},
    )
    f = float(res.x)
    _, (s, c) = lsq(f)
    return f, float(math.hypot(s, c)), float(math.atan2(c, s))


def acf_common_period(residuals: Sequence[np.ndarray], horizon: int) -> int:
    """One period (samples) for several axes: the highest peak of their summed raw ACF.

    Ψ = Σ_axes Ψ_axis (Eq. 4, by FFT), then the exhaustive peak search of the core
    (:func:`~teleweld.extrapolation.highest_acf_peak`).

    Parameters
    ----------
    residuals : sequence of ndarray, shape (N,)
        Residuals of the pattern axes.
    horizon : int
        Largest lag (samples), capped at N − 1.

    Returns
    -------
    int
        The period lag.
    """
    if not residuals:
        raise ValueError("residuals must hold at least one axis")
    n = residuals[0].shape[0]
    max_lag = min(int(horizon), n - 1)
    psi = np.sum([acf_fft(r, max_lag) for r in residuals], axis=0)
    return highest_acf_peak(psi)


class SeasonalNaive(_PeerBase):
    """Repeat the last period of the residual, plus the linear drift (seasonal naive).

    One period P for all pattern axes from the ACF (:func:`acf_common_period`); the residual
    of each pattern axis over the last P samples before activation repeats forever (linear
    interpolation between samples), on top of the fitted line.

    Parameters
    ----------
    params : ExtrapolationParams, optional
        Sample time, fit window, tremor threshold, ACF horizon, blend decay.
    """

    name = "seasonal-naive"

    def fit(self, poses: np.ndarray) -> PeerModel:
        """Fit on the fit window ending at the last row of ``poses`` (N, 6)."""
        p = self.params
        window, linear, pattern = self._prepare(poses)
        lag = self._common_lag(linear, pattern)
        axes: dict[str, _Axis] = {}
        for name, fit in linear.items():
            if name not in pattern:
                axes[name] = self._line(window, name, fit)
                continue
            n = fit.residual.shape[0]
            table = fit.residual[n - 1 - lag : n - 1].copy()
            make = partial(
                _TableAxis,
                fit.intercept,
                fit.slope * p.sample_time,
                table,
                1.0,
                0.0,
                fit.residual_rms,
                sample_time=p.sample_time,
            )
            axes[name] = _blended(make, window[-1, AXES.index(name)], p.blend_decay)
        return PeerModel(
            self.name, p.sample_time, window[-1], axes, {"period_lag": lag}, fit_s=self._elapsed()
        )


def holtwinters_available() -> bool:
    """Whether the optional statsmodels dependency (``pip install teleweld[holtwinters]``) is."""
    try:
        import statsmodels.tsa.holtwinters  # noqa: F401
    except ImportError:
        return False
    return True


def decimate_to_season(
    y: np.ndarray, period_samples: float, sample_time: float, step_s: float
) -> tuple[np.ndarray, np.ndarray, int, float]:
    """Low-pass and resample a signal onto a grid with a whole number of steps per period.

    The grid step is Δ = P/m with m = round(P·T/step_s) (at least 4), so the season is exactly
    m steps; the grid ends at the last sample (t = 0). The anti-alias filter is a zero-phase
    4th-order Butterworth at 0.8 of the new Nyquist frequency.

    Parameters
    ----------
    y : ndarray, shape (N,)
        The signal, the last sample at t = 0.
    period_samples : float
        The period P in samples of ``sample_time``.
    sample_time : float
        T in seconds.
    step_s : float
        Wanted grid step (s), e.g. 0.04 (25 Hz).

    Returns
    -------
    times : ndarray
        Grid times (s), the last 0.
    values : ndarray
        The filtered signal on the grid.
    m : int
        Steps per period.
    step : float
        Δ in seconds.
    """
    y = np.asarray(y, dtype=float)
    if not period_samples > 1:
        raise ValueError(f"period_samples must be > 1, got {period_samples!r}")
    if not step_s >= sample_time:
        raise ValueError(f"step_s must be >= sample_time ({sample_time:g} s), got {step_s!r}")
    period_s = period_samples * sample_time
    m = max(4, round(period_s / step_s))
    step = period_s / m
    t = (np.arange(y.shape[0]) - (y.shape[0] - 1)) * sample_time
    cutoff = 0.8 * 0.5 / step
    nyquist = 0.5 / sample_time
    filtered = y
    if cutoff < nyquist:
        sos = butter(4, cutoff / nyquist, output="sos")
        filtered = sosfiltfilt(sos, y)
    count = math.floor((y.shape[0] - 1) * sample_time / step + 1e-9) + 1
    times = -step * np.arange(count)[::-1]
    return times, np.interp(times, t, filtered), m, step


class HoltWinters(_PeerBase):
    """Holt-Winters, additive trend and season (statsmodels), on a decimated grid.

    Each pattern axis is low-passed and resampled to a grid of about ``step_s`` with a whole
    number m of steps per period (:func:`decimate_to_season`; period from the ACF as for
    :class:`SeasonalNaive`), and ``ExponentialSmoothing(trend="add", seasonal="add",
    seasonal_periods=m)`` is fitted there (at most ``max_iter`` optimiser iterations). Its
    forecast l + b·h + s_(h mod m) is evaluated in closed form for any h = k·T/Δ, the
    season read by periodic linear interpolation, so the 4 ms cycle stays constant time.

    statsmodels is optional: without it, construction raises ImportError with the install
    command.

    Parameters
    ----------
    params : ExtrapolationParams, optional
        Sample time, fit window, tremor threshold, ACF horizon, blend decay.
    step_s : float
        Grid step of the fit (s); 0.04 s = 25 Hz.
    max_iter : int
        Iteration cap of the optimiser (bounds the cost).
    """

    name = "holt-winters"

    def __init__(
        self,
        params: ExtrapolationParams | None = None,
        *,
        axes: Sequence[str] = ("y", "z"),
        step_s: float = 0.04,
        max_iter: int = 200,
    ) -> None:
        super().__init__(params, axes=axes)
        if not holtwinters_available():
            raise ImportError("Holt-Winters needs statsmodels: pip install 'teleweld[holtwinters]'")
        if not self.params.sample_time <= step_s <= 1.0:
            raise ValueError(f"step_s must be in [sample_time, 1] s, got {step_s!r}")
        if max_iter < 1:
            raise ValueError(f"max_iter must be >= 1, got {max_iter!r}")
        self.step_s = step_s
        self.max_iter = max_iter

    def fit(self, poses: np.ndarray) -> PeerModel:
        """Fit on the fit window ending at the last row of ``poses`` (N, 6)."""
        from statsmodels.tsa.holtwinters import ExponentialSmoothing

        p = self.params
        window, linear, pattern = self._prepare(poses)
        lag = self._common_lag(linear, pattern)
        axes: dict[str, _Axis] = {}
        info: dict[str, Any] = {"period_lag": lag}
        for name, fit in linear.items():
            if name not in pattern:
                axes[name] = self._line(window, name, fit)
                continue
            y = window[:, AXES.index(name)]
            ref = float(y[-1])
            _, values, m, step = decimate_to_season(y - ref, lag, p.sample_time, self.step_s)
            if values.shape[0] < 2 * m + 2:
                raise NoPatternError(
                    f"axis {name}: Holt-Winters needs two seasons of {m} steps "
                    f"({2 * m * step:.6g} s at {step:.6g} s a step), the window holds "
                    f"{values.shape[0]} steps ({values.shape[0] * step:.6g} s)"
                )
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                result = ExponentialSmoothing(
                    values,
                    trend="add",
                    seasonal="add",
                    seasonal_periods=m,
                    initialization_method="estimated",
                ).fit(minimize_kwargs={"options": {"maxiter": self.max_iter}})
            level, trend = float(result.level[-1]), float(result.trend[-1])
            season = np.asarray(result.season[-m:], dtype=float)
            spacing = step / p.sample_time  # samples per grid step
            args = (
                ref + level,
                trend / spacing,
                season,
                spacing,
                -spacing,  # forecast step h uses season[(h - 1) mod m]
                fit.residual_rms,
            )
            make = partial(_TableAxis, *args, sample_time=p.sample_time)
            axes[name] = _blended(make, ref, p.blend_decay)
            info[f"{name}_smoothing"] = {
                key: float(result.params[key])
                for key in ("smoothing_level", "smoothing_trend", "smoothing_seasonal")
            }
        return PeerModel(self.name, p.sample_time, window[-1], axes, info, fit_s=self._elapsed())


PEERS: dict[str, MethodFactory] = {
    "sine": SineTemplate,
    "seasonal-naive": SeasonalNaive,
    "holt-winters": HoltWinters,
}
"""Peer methods by name (Holt-Winters needs statsmodels; see :func:`holtwinters_available`).

They are registered in :data:`teleweld.extrapolation.METHODS` (one registry, one factory
signature) by :func:`register_peers`, which ``teleweld.evaluate`` calls when imported.
"""


def register_peers() -> None:
    """Register every peer in :data:`teleweld.extrapolation.METHODS` (idempotent)."""
    for name, factory in PEERS.items():
        register_method(name, factory)
