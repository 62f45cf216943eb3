"""The extrapolation pipeline and its interchangeable strategies (paper Section 3).

An :class:`Extrapolator` runs the paper's steps in order — linear direction, line-or-pattern
decision, period, periodic shape, amplitude, blend — and each step that a later method may do
differently is a small strategy object. Callers only see :class:`Method` (``fit(poses)``) and
the :class:`Model` it returns, so new strategies, and whole peer methods, plug in without
touching them.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

from teleweld.extrapolation._acf import (
    PeriodEstimate,
    acf_direct,
    acf_fft,
    highest_acf_peak,
    sampled_acf_period,
)
from teleweld.extrapolation._amplitude import AmplitudeCorrection, amplitude_correction
from teleweld.extrapolation._blend import Blend
from teleweld.extrapolation._decision import MotionDecision, classify_residual
from teleweld.extrapolation._errors import ExtrapolationError, InsufficientDataError
from teleweld.extrapolation._linear import LinearFit, fit_linear_direction
from teleweld.extrapolation._model import AXES, AxisExtrapolation, ExtrapolationModel
from teleweld.extrapolation._params import ExtrapolationParams
from teleweld.extrapolation._spline import (
    CyclicSplineSystem,
    PeriodicSpline,
    spline_through_last_period,
)

__all__ = [
    "AmplitudeStrategy",
    "BlendStrategy",
    "DecisionStrategy",
    "Extrapolator",
    "FullACFPeriod",
    "LastPeriodSpline",
    "MedianExtremesAmplitude",
    "Method",
    "Model",
    "PerAxisDecision",
    "PeriodStrategy",
    "PositionBlend",
    "SampledACFPeriod",
    "ShapeStrategy",
    "check_window",
    "paper_method",
]


@runtime_checkable
class Model(Protocol):
    """A fitted extrapolation: what the controller and the CLI evaluate."""

    sample_time: float

    @property
    def mode(self) -> str:
        """``"line"`` or ``"pattern"``."""

    def sample_into(self, k: float, out: np.ndarray) -> None:
        """Write the pose k samples after activation into ``out``, in constant time."""

    def sample(self, k: float) -> np.ndarray:
        """The pose k samples after activation."""

    def horizon(self, k: np.ndarray) -> np.ndarray:
        """Poses at many sample indices, shape (len(k), 6)."""

    @property
    def period_s(self) -> float | None:
        """The continued pattern's period (s); None for a line."""

    @property
    def travel_velocity(self) -> np.ndarray:
        """The travel velocity that is continued, (x, y, z) in mm/s."""

    @property
    def fit_s(self) -> float | None:
        """Wall time of the fit that built the model (s), measured by the fitter."""

    def summary(self) -> dict[str, Any]:
        """JSON-ready description of the fit (keys in :meth:`ExtrapolationModel.summary`)."""


@runtime_checkable
class Method(Protocol):
    """An extrapolation method: fits a :class:`Model` on the fit window before activation."""

    name: str
    params: ExtrapolationParams

    def fit(self, poses: np.ndarray) -> Model:
        """Fit on uniformly sampled poses (N, 6) whose last row is the activation instant."""


class DecisionStrategy(Protocol):
    """Decides, from the residuals, which axes carry a pattern."""

    def decide(
        self, residuals: Mapping[str, np.ndarray], threshold_mm: float
    ) -> dict[str, MotionDecision]:
        """One decision per axis name."""


class PeriodStrategy(Protocol):
    """Finds the period of each pattern axis."""

    def estimate(
        self, residuals: Mapping[str, np.ndarray], params: ExtrapolationParams
    ) -> dict[str, PeriodEstimate]:
        """One estimate per axis name; raises NoPatternError if there is no period."""


class ShapeStrategy(Protocol):
    """Fits the periodic shape of one axis (and may refine its linear direction with it)."""

    def fit(
        self, linear: LinearFit, estimate: PeriodEstimate, params: ExtrapolationParams
    ) -> tuple[Any, np.ndarray | None, LinearFit]:
        """The shape, its supporting points' window positions, and the line.

        The shape has phase 0 at activation and ``value``/``__call__`` in samples; the
        positions are None if it has no supporting points; the line is refitted or kept.
        """


class AmplitudeStrategy(Protocol):
    """Scales and shifts the fitted shape, Eq. (17)-(18)."""

    def fit(
        self, residual: np.ndarray, lag: float, spline: PeriodicSpline, params: ExtrapolationParams
    ) -> AmplitudeCorrection:
        """Gain and offset for one axis."""


class BlendStrategy(Protocol):
    """Sizes the blending term that joins the extrapolation to the measurement."""

    def fit(
        self, measured: np.ndarray, unblended: AxisExtrapolation, params: ExtrapolationParams
    ) -> Blend:
        """The blend for one axis, given its measured window and its unblended model."""


class PerAxisDecision:
    """The paper's decision: each axis's residual RMS against the threshold on its own."""

    def decide(
        self, residuals: Mapping[str, np.ndarray], threshold_mm: float
    ) -> dict[str, MotionDecision]:
        """One decision per axis, each from that axis's residual alone."""
        return {name: classify_residual(r, threshold_mm) for name, r in residuals.items()}


class SampledACFPeriod:
    """The paper's period: sampled ACF per axis, then an exhaustive search, Eq. (4)-(5)."""

    def estimate(
        self, residuals: Mapping[str, np.ndarray], params: ExtrapolationParams
    ) -> dict[str, PeriodEstimate]:
        """The period of each axis, estimated independently."""
        return {
            name: _per_axis(
                name,
                lambda r=r: sampled_acf_period(
                    r,
                    horizon=params.acf_horizon,
                    probe_spacing=params.probe_spacing,
                    sample_time=params.sample_time,
                ),
            )
            for name, r in residuals.items()
        }


class FullACFPeriod:
    """Reference period: the full ACF (direct or FFT) and its highest peak past lag 0.

    Parameters
    ----------
    algorithm : {"fft", "direct"}
        How the full ACF is computed.
    """

    def __init__(self, algorithm: str = "fft") -> None:
        if algorithm not in ("fft", "direct"):
            raise ValueError(f"algorithm must be 'fft' or 'direct', got {algorithm!r}")
        self.algorithm = algorithm

    def estimate(
        self, residuals: Mapping[str, np.ndarray], params: ExtrapolationParams
    ) -> dict[str, PeriodEstimate]:
        """The period of each axis from its full ACF."""
        acf = acf_fft if self.algorithm == "fft" else acf_direct

        def one(r: np.ndarray) -> PeriodEstimate:
            horizon = min(params.acf_horizon, r.shape[0] - 1)
            psi = acf(r, horizon)
            lag = highest_acf_peak(psi)
            return PeriodEstimate(
                lag=float(lag),
                sample_time=params.sample_time,
                peak_ratio=float(psi[lag] / psi[0]) if psi[0] > 0 else 0.0,
                search_lags=np.arange(horizon + 1),
                search_values=psi,
            )

        return {name: _per_axis(name, lambda r=r: one(r)) for name, r in residuals.items()}


def _per_axis(name: str, estimate: Callable[[], PeriodEstimate]) -> PeriodEstimate:
    try:
        return estimate()
    except ExtrapolationError as exc:
        raise type(exc)(f"axis {name}: {exc}") from None


class LastPeriodSpline:
    """The paper's shape: a spline through n points of the last period, Eq. (6)-(16).

    The cyclic system is precomputed once per n and kept.
    """

    def __init__(self) -> None:
        self._systems: dict[int, CyclicSplineSystem] = {}

    def system(self, n: int) -> CyclicSplineSystem:
        """The precomputed cyclic system for n supporting points."""
        if n not in self._systems:
            self._systems[n] = CyclicSplineSystem(n)
        return self._systems[n]

    def fit(
        self, linear: LinearFit, estimate: PeriodEstimate, params: ExtrapolationParams
    ) -> tuple[PeriodicSpline, np.ndarray, LinearFit]:
        """The spline through the last period of the residual; the line is kept."""
        system = self.system(params.support_points)
        spline, positions = spline_through_last_period(
            linear.residual, estimate.lag, system, sample_time=params.sample_time
        )
        return spline, positions, linear


class MedianExtremesAmplitude:
    """The paper's amplitude: the median extremes of the last periods, Eq. (17)-(18)."""

    def fit(
        self, residual: np.ndarray, lag: float, spline: PeriodicSpline, params: ExtrapolationParams
    ) -> AmplitudeCorrection:
        """Gain and offset that map the spline's extremes onto the measured ones."""
        spline_max, spline_min = spline.extremes_on_samples()
        return amplitude_correction(
            residual,
            lag,
            spline_max,
            spline_min,
            params.amplitude_periods,
            sample_time=params.sample_time,
        )


class PositionBlend:
    """The paper's blend, Eq. (20): ε_k = ε_0·e^(−τk), ε_0 so that k = 0 hits the last sample.

    Parameters
    ----------
    lines : bool
        Blend line axes too. The paper continues a line by Eq. (3) alone, which jumps by the
        last residual at activation; ``False`` keeps that behaviour.
    """

    def __init__(self, lines: bool = False) -> None:
        self.lines = lines

    def fit(
        self, measured: np.ndarray, unblended: AxisExtrapolation, params: ExtrapolationParams
    ) -> Blend:
        """ε_0 = last measured value − unblended model at k = 0."""
        if unblended.mode == "line" and not self.lines:
            return Blend(decay=params.blend_decay)
        return Blend(position=float(measured[-1] - unblended.value(0)), decay=params.blend_decay)


def check_window(poses: np.ndarray, params: ExtrapolationParams) -> np.ndarray:
    """Validate poses and return the fit window (the last ``fit_window_samples`` rows).

    Parameters
    ----------
    poses : array_like, shape (N, 6)
        Uniformly sampled poses, the last at activation.
    params : ExtrapolationParams
        Gives the sample time and the fit window.

    Returns
    -------
    ndarray, shape (W, 6)
        The fit window.

    Raises
    ------
    InsufficientDataError
        If there is less data than the fit window needs.
    ValueError
        If the poses have the wrong shape or are not finite.
    """
    poses = np.asarray(poses, dtype=float)
    if poses.ndim != 2 or poses.shape[1] != len(AXES):
        raise ValueError(f"poses must have shape (N, 6), got {poses.shape}")
    need = params.fit_window_samples
    if poses.shape[0] < need:
        raise InsufficientDataError(
            f"{params.window_words(poses.shape[0])} of data up to activation; the fit window "
            f"needs {params.window_words()}"
        )
    window = poses[-need:]
    if not np.all(np.isfinite(window)):
        raise ValueError("poses in the fit window must be finite (found NaN or inf)")
    return window


class Extrapolator:
    """The extrapolation pipeline with pluggable strategies.

    Parameters
    ----------
    params : ExtrapolationParams, optional
        Parameters; the paper's Table 1 by default.
    name : str
        Method name reported in the summary.
    decision, period, shape, amplitude, blend : strategy objects, optional
        The steps; the paper's by default.
    axes : sequence of str
        Pose components to extrapolate; the others hold their last value (paper: y and z).
    blend_held : bool
        Give the held components the blend too, so their last motion (tremor) stops
        smoothly instead of in one cycle; the paper holds them exactly.
    """

    def __init__(
        self,
        params: ExtrapolationParams | None = None,
        *,
        name: str = "paper",
        decision: DecisionStrategy | None = None,
        period: PeriodStrategy | None = None,
        shape: ShapeStrategy | None = None,
        amplitude: AmplitudeStrategy | None = None,
        blend: BlendStrategy | None = None,
        axes: Sequence[str] = ("y", "z"),
        blend_held: bool = False,
    ) -> None:
        unknown = [a for a in axes if a not in AXES[:3]]
        if unknown or not axes or len(set(axes)) != len(axes):
            raise ValueError(f"axes must be distinct names among x, y, z, got {tuple(axes)}")
        self.params = params if params is not None else ExtrapolationParams()
        self.name = name
        self.decision = decision if decision is not None else PerAxisDecision()
        self.period = period if period is not None else SampledACFPeriod()
        self.shape = shape if shape is not None else LastPeriodSpline()
        self.amplitude = amplitude if amplitude is not None else MedianExtremesAmplitude()
        self.blend = blend if blend is not None else PositionBlend()
        self.axes = tuple(axes)
        self.blend_held = blend_held

    def fit(self, poses: np.ndarray) -> ExtrapolationModel:
        """Fit the extrapolation on the fit window ending at the last sample.

        Parameters
        ----------
        poses : array_like, shape (N, 6)
            Uniformly sampled poses at the sample time, the last row at activation.

        Returns
        -------
        ExtrapolationModel
            Ready to evaluate for any number of samples.

        Raises
        ------
        InsufficientDataError
            Too little data for the fit window or for the amplitude periods.
        NoPatternError
            An axis is above the tremor threshold but has no period.
        """
        started = time.perf_counter()
        p = self.params
        window = check_window(poses, p)
        linear: dict[str, LinearFit] = {
            name: fit_linear_direction(window[:, AXES.index(name)], p.sample_time)
            for name in self.axes
        }
        decisions = self.decision.decide(
            {name: fit.residual for name, fit in linear.items()}, p.tremor_threshold_mm
        )
        pattern_axes = {
            name: linear[name].residual for name in self.axes if decisions[name].is_pattern
        }
        periods = self.period.estimate(pattern_axes, p) if pattern_axes else {}
        prepare = getattr(self.blend, "prepare", None)
        if prepare is not None:  # a blend that looks at every axis at once first
            prepare(window, p)
        axes: list[AxisExtrapolation] = []
        for name in self.axes:
            fit, decision = linear[name], decisions[name]
            if decision.is_pattern:
                estimate = periods[name]
                try:
                    spline, positions, fit = self.shape.fit(fit, estimate, p)
                    amplitude = self.amplitude.fit(fit.residual, estimate.lag, spline, p)
                except ExtrapolationError as exc:  # its message says samples and seconds
                    raise type(exc)(f"axis {name}: {exc}") from None
                unblended = AxisExtrapolation(
                    name=name,
                    mode="pattern",
                    linear=fit,
                    residual_rms_mm=decision.residual_rms_mm,
                    period=estimate,
                    spline=spline,
                    amplitude=amplitude,
                    support_positions=positions,
                )
            else:
                unblended = AxisExtrapolation(
                    name=name, mode="line", linear=fit, residual_rms_mm=decision.residual_rms_mm
                )
            blend = self.blend.fit(window[:, AXES.index(name)], unblended, p)
            axes.append(dataclasses.replace(unblended, blend=blend))
        held: list[AxisExtrapolation] = []
        if self.blend_held:
            zeros = np.zeros(window.shape[0])
            for index, name in enumerate(AXES):
                if name in self.axes:
                    continue
                still = LinearFit(float(window[-1, index]), 0.0, zeros, p.sample_time)
                unblended = AxisExtrapolation(
                    name=name, mode="held", linear=still, residual_rms_mm=0.0
                )
                blend = self.blend.fit(window[:, index], unblended, p)
                held.append(dataclasses.replace(unblended, blend=blend))
        info: dict[str, Any] = {"fit_window_s": p.fit_window_s}
        confidences = [periods[a].confidence for a in periods]
        info["confidence"] = min(confidences) if confidences else None
        choice = next(iter(periods.values()), None)  # the default's: one for all axes
        if hasattr(choice, "rhythm"):
            info["rhythm"] = choice.rhythm
        if hasattr(choice, "phase_deviation"):
            info["phase_tracked"] = choice.phase_deviation is not None
        return ExtrapolationModel(
            method=self.name,
            sample_time=p.sample_time,
            last_pose=window[-1],
            axes=axes,
            info=info,
            held_axes=held,
            fit_s=time.perf_counter() - started,
        )


def paper_method(
    params: ExtrapolationParams | None = None, *, axes: Sequence[str] = ("y", "z")
) -> Extrapolator:
    """The paper's method, as published: per-axis decision, sampled ACF, last-period spline.

    Parameters
    ----------
    params : ExtrapolationParams, optional
        Parameters; Table 1 by default.
    axes : sequence of str
        Extrapolated axes (the paper: y and z).

    Returns
    -------
    Extrapolator
        The method.
    """
    return Extrapolator(params, name="paper", axes=axes)
