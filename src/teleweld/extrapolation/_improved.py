"""Beyond the paper: the strategies of the ACF-and-spline method (``"acf-spline"``).

This was the default method before the cross-validated one (``"teleweld"``,
:mod:`teleweld.extrapolation._teleweld`); it stays for comparison, and several of its pieces
(the joint decision, the principal direction) are the default's too.

Each addresses one weak point of the paper's method that shows on a real operator
(SPEC, "Known weak points"); the paper's method stays available as ``"paper"``.

- :class:`JointDecision`: one line-or-pattern decision for the whole y-z motion, so a
  Christmas tree's travel axis with its small back-step is not cut off as a "line". It uses the
  RMS along the residual's principal direction (:func:`principal_rms`): that is the per-axis
  RMS for isotropic tremor (so the paper's 3 mm threshold keeps its meaning: a line drawn
  with 2.5 mm RMS tremor per axis stays a line, where the RMS of the distance, 2.5·√2 mm,
  would not), and it does not depend on the travel direction (the paper's per-axis RMS of a
  12 mm zigzag at 45° is only 2.45 mm per axis).
- :class:`JointRefinedPeriod`: one fundamental period for the whole y-z motion. The
  candidate is chosen as the paper does (sampled ACF, Eq. 4-5) on the residual's principal
  direction, where the weave is; a candidate near a half or a third of it that is nearly as
  high wins (the fundamental, not a multiple); a multiple of it wins instead when the whole
  motion (every axis) repeats clearly better there (:func:`joint_fundamental_lag`: the
  dominant direction of a walk repeats every step, its other axis only every stride); then
  the period is refined below one sample on
  the summed ACF of the axes with every multiple of the period as lever arm. Refuses when the
  rhythm is weak (normalised ACF peak below ``min_rhythm_confidence``).
- :class:`FoldedLeastSquaresSpline`: the periodic spline of Eq. (6)-(16), but its supporting
  values fitted by least squares to the last periods folded onto one phase, so the tremor of
  single samples does not become part of the shape.
- :class:`NoAmplitudeCorrection`: the least-squares spline already has the measured
  amplitude; the median extremes of Eq. (17) would add the tremor's peaks to it.
- :class:`VelocityBlend`: ε_k = (p + q·k)·e^(−τk) matching position *and* velocity at the
  activation instant, for every axis, lines included.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from scipy.linalg import solve_triangular

from teleweld.extrapolation._acf import (
    PeriodEstimate,
    overlap_normalised_acf,
    refine_period,
    sampled_acf_period,
)
from teleweld.extrapolation._amplitude import AmplitudeCorrection
from teleweld.extrapolation._blend import Blend
from teleweld.extrapolation._decision import MotionDecision, principal_rms
from teleweld.extrapolation._errors import InsufficientDataError, NoPatternError
from teleweld.extrapolation._linear import LinearFit
from teleweld.extrapolation._method import Extrapolator
from teleweld.extrapolation._model import AxisExtrapolation
from teleweld.extrapolation._params import ExtrapolationParams, sample_words
from teleweld.extrapolation._spline import CyclicSplineSystem, PeriodicSpline

__all__ = [
    "FoldedLeastSquaresSpline",
    "JointDecision",
    "JointRefinedPeriod",
    "NoAmplitudeCorrection",
    "VelocityBlend",
    "acf_spline_method",
    "fundamental_lag",
    "joint_fundamental_lag",
    "measured_velocity",
    "principal_direction",
]


class JointDecision:
    """One decision for all axes: the principal RMS of the residual against the threshold."""

    def decide(
        self, residuals: Mapping[str, np.ndarray], threshold_mm: float
    ) -> dict[str, MotionDecision]:
        """The same decision for every axis, from the joint residual."""
        if not threshold_mm >= 0:
            raise ValueError(f"threshold_mm must be >= 0, got {threshold_mm!r}")
        rms = principal_rms(np.column_stack(list(residuals.values())))
        joint = MotionDecision(
            is_pattern=rms > threshold_mm, residual_rms_mm=rms, threshold_mm=threshold_mm
        )
        return dict.fromkeys(residuals, joint)


def principal_direction(residual: np.ndarray) -> np.ndarray:
    """The residual projected on its principal direction (shape (N,))."""
    moment = residual.T @ residual
    _, vectors = np.linalg.eigh(moment)
    return residual @ vectors[:, -1]


def fundamental_lag(r: np.ndarray, estimate: PeriodEstimate, *, ratio: float = 0.8) -> float:
    """Prefer a candidate near L/2 or L/3 that is nearly as high as the chosen lag L.

    The overlap-normalised ACF of a pattern peaks as high at every multiple of its period,
    and noise can lift a multiple above the fundamental; alternate repetitions that differ
    slightly do the same. A candidate near L/3 or L/2 whose normalised ACF reaches
    ``ratio`` of the value at L is the fundamental. A strong second harmonic does not fool
    this: with harmonic amplitudes a1 and a2, Ψ(P/2)/Ψ(P) = (a2² − a1²)/(a2² + a1²), below 0.8
    unless the second harmonic is three times the first.

    Parameters
    ----------
    r : ndarray, shape (N,)
        The signal the estimate was made on.
    estimate : PeriodEstimate
        The paper's choice (from :func:`sampled_acf_period`).
    ratio : float
        How high the shorter candidate must reach.

    Returns
    -------
    float
        The lag of the fundamental (samples).
    """
    lag = estimate.lag
    reference = float(overlap_normalised_acf(r, [int(lag)])[0])
    if reference <= 0:
        return lag
    spacing = int(estimate.probe_lags[1]) if estimate.probe_lags.size > 1 else 1
    for divisor in (3, 2):
        target = lag / divisor
        width = spacing + int(np.ceil(0.05 * target))
        lags = np.arange(max(2, int(target) - width), int(target) + width + 2)
        values = overlap_normalised_acf(r, lags)
        best = int(np.argmax(values))
        inner = 0 < best < lags.size - 1
        if inner and values[best] >= ratio * reference:
            return float(lags[best])
    return lag


def joint_fundamental_lag(
    r: np.ndarray, lag: float, *, max_lag: float, ratio: float = 0.8, multiples: int = 3
) -> float:
    """The shortest multiple of ``lag`` at which the whole motion repeats nearly best.

    :func:`fundamental_lag` looks at the residual's principal direction alone. A motion
    whose dominant axis repeats every L but whose other axis only every 2L (a walk: the
    vertical bounce repeats every step, the sideways sway every stride; alternating
    repetitions of a weave whose back-step differs) repeats as a whole only every 2L, and
    continuing it with L loses the alternation (and the rhythm check at L fails). Here the
    overlap-normalised ACF of every axis together (:func:`overlap_normalised_acf`, summed over
    the axes) is searched near m·L for m = 1, …, ``multiples`` (while m·L ≤ ``max_lag``), and
    the smallest m whose peak reaches ``ratio`` of the highest wins: the same rule the
    evaluation applies to an output's period. Alternate repetitions that differ slightly keep
    L (their ACF at L is still above ``ratio`` of that at 2L).

    Parameters
    ----------
    r : ndarray, shape (N,) or (N, k)
        The residual of every pattern axis.
    lag : float
        The fundamental on the principal direction (samples), from :func:`fundamental_lag`.
    max_lag : float
        Largest multiple considered (samples): the ACF horizon, and short enough that the
        fit window holds the periods the later steps need.
    ratio : float
        How high a shorter multiple must reach, in (0, 1].
    multiples : int
        Largest m tried, ≥ 1.

    Returns
    -------
    float
        The lag (samples) of the chosen multiple's ACF peak (``lag`` itself for m = 1).
    """
    if not 0 < ratio <= 1:
        raise ValueError(f"ratio must be in (0, 1], got {ratio!r}")
    if isinstance(multiples, bool) or not isinstance(multiples, int) or multiples < 1:
        raise ValueError(f"multiples must be an integer >= 1, got {multiples!r}")
    n = r.shape[0]
    width = max(3, math.ceil(0.05 * lag))
    found: list[tuple[float, float]] = [
        (float(lag), float(overlap_normalised_acf(r, [int(lag)])[0]))
    ]
    for m in range(2, multiples + 1):
        centre = round(m * lag)
        if centre + width > max_lag or centre + width >= n:
            break
        lags = np.arange(centre - width, centre + width + 1)
        values = overlap_normalised_acf(r, lags)
        best = int(np.argmax(values))
        if 0 < best < lags.size - 1:
            found.append((float(lags[best]), float(values[best])))
    highest = max(value for _, value in found)
    if highest <= 0:
        return float(lag)
    return next(candidate for candidate, value in found if value >= ratio * highest)


class JointRefinedPeriod:
    """One sub-sample period for the joint motion of all pattern axes."""

    def estimate(
        self, residuals: Mapping[str, np.ndarray], params: ExtrapolationParams
    ) -> dict[str, PeriodEstimate]:
        """The same refined period for every axis; NoPatternError if the rhythm is weak."""
        joint = np.column_stack(list(residuals.values()))
        dominant = principal_direction(joint)
        coarse = sampled_acf_period(
            dominant,
            horizon=params.acf_horizon,
            probe_spacing=params.probe_spacing,
            sample_time=params.sample_time,
        )
        longest = min(
            float(params.acf_horizon),
            (joint.shape[0] - 1) / max(3, params.amplitude_periods) - 1.0,
        )
        start = joint_fundamental_lag(joint, fundamental_lag(dominant, coarse), max_lag=longest)
        lag, confidence, _ = refine_period(
            joint, start, max_periods=params.rhythm_periods, sample_time=params.sample_time
        )
        if confidence < params.min_rhythm_confidence:
            raise NoPatternError(
                f"no stable rhythm: ACF peak {confidence:.2f} < "
                f"{params.min_rhythm_confidence:.2f} (period {lag * params.sample_time:.3f} s)"
            )
        estimate = PeriodEstimate(
            lag=lag,
            sample_time=params.sample_time,
            peak_ratio=confidence,
            probe_lags=coarse.probe_lags,
            probe_values=coarse.probe_values,
            candidate_lags=coarse.candidate_lags,
            search_lags=coarse.search_lags,
            search_values=coarse.search_values,
        )
        return dict.fromkeys(residuals, estimate)


class FoldedLeastSquaresSpline:
    """The line and a periodic spline fitted together by least squares, periods folded.

    The spline of Eq. (6) is linear in its supporting values a_i, S(φ) = Σ_i a_i·B_i(φ) with
    B_i the spline through the i-th unit vector. Here y = π1 + π2·t + Σ_i a_i·B_i(φ_m) is
    solved in one least-squares problem over the samples of the last ``periods`` whole
    periods (all that fit in the window by default), each at its phase
    φ_m = (m − N + 1) mod P. Two things are gained over the paper's separate steps:

    - tremor at single samples averages out instead of being kept in every extrapolated
      period (the shape is the mean of many periods, not one period's samples);
    - the line is no longer pulled by the pattern: a least-squares line through a periodic
      signal tilts by Σ t·r/Σ t² (0.04 mm/s for a 3 mm sine over 15 s, 1.1 mm after 30 s of
      extrapolation), while the joint fit separates the two.

    Parameters
    ----------
    periods : int, optional
        How many of the last whole periods to fit; all in the window if None.
    """

    def __init__(self, periods: int | None = None) -> None:
        if periods is not None and periods < 1:
            raise ValueError(f"periods must be >= 1 or None, got {periods!r}")
        self.periods = periods
        self._systems: dict[int, CyclicSplineSystem] = {}
        self._design: tuple[tuple[int, float, int, int], np.ndarray, np.ndarray] | None = None

    def _system(self, n: int) -> CyclicSplineSystem:
        if n not in self._systems:
            self._systems[n] = CyclicSplineSystem(n)
        return self._systems[n]

    def fit(
        self, linear: LinearFit, estimate: PeriodEstimate, params: ExtrapolationParams
    ) -> tuple[PeriodicSpline, np.ndarray, LinearFit]:
        """The joint least-squares fit; positions are the knots within the last period."""
        lag = estimate.lag
        residual = linear.residual
        n_samples = residual.shape[0]
        available = int(np.floor((n_samples - 1) / lag))
        periods = available if self.periods is None else self.periods
        if periods < params.amplitude_periods or periods > available:
            raise InsufficientDataError(
                f"the fit window of {params.window_words(n_samples)} holds "
                f"{n_samples / lag:.1f} periods of {sample_words(lag, params.sample_time)}; "
                f"the spline fit needs the last {max(periods, params.amplitude_periods)}"
            )
        span = int(np.floor(periods * lag))
        n = params.support_points
        system = self._system(n)
        h = lag / n
        index = np.arange(n_samples - 1 - span, n_samples)
        phase = np.mod(index - (n_samples - 1), lag)
        t = (index - (n_samples - 1)) * linear.sample_time
        y = linear.intercept + linear.slope * t + residual[index]
        key = (n_samples, float(lag), n, span)
        if self._design is None or self._design[0] != key:
            # The design matrix only depends on the window, the period and n: every axis of
            # one fit shares it, so it is factorised once (QR) and reused.
            basis = system.basis(phase, h)
            # The constant is shared by the line and a spline shifted by a constant; fix it
            # by making the spline's values sum to zero: a_n = -(a_1 + ... + a_(n-1)).
            reduced = basis[:, :-1] - basis[:, -1:]
            design = np.column_stack([np.ones_like(t), t, reduced])
            q, r = np.linalg.qr(design)
            self._design = (key, q, r)
        _, q, r = self._design
        solution = solve_triangular(r, q.T @ y)
        values = np.append(solution[2:], -np.sum(solution[2:]))
        intercept, slope = float(solution[0]), float(solution[1])
        full_t = (np.arange(n_samples) - (n_samples - 1)) * linear.sample_time
        refitted = LinearFit(
            intercept=intercept,
            slope=slope,
            residual=linear.intercept
            + linear.slope * full_t
            + residual
            - (intercept + slope * full_t),
            sample_time=linear.sample_time,
        )
        positions = (n_samples - 1) - lag + np.arange(n) * h
        return PeriodicSpline(values, h, system), positions, refitted


class NoAmplitudeCorrection:
    """Gain 1, offset 0: the shape is taken as fitted (it already has the measured amplitude)."""

    def fit(
        self, residual: np.ndarray, lag: float, spline: PeriodicSpline, params: ExtrapolationParams
    ) -> AmplitudeCorrection:
        """The identity correction, reporting the spline's own extremes."""
        spline_max, spline_min = spline.extremes_on_samples()
        return AmplitudeCorrection(gain=1.0, offset=0.0, mu_max=spline_max, mu_min=spline_min)


def measured_velocity(y: np.ndarray, window: int) -> float:
    """The next step the measurement predicts (per sample), y(1) − y(0).

    A parabola through the last ``window`` samples, carried one sample on. With ``window``
    = 3 this is exactly 2(m₀ − m₋₁) − (m₋₁ − m₋₂): the last velocity carried on by the last
    acceleration.
    """
    tail = np.asarray(y[-window:], dtype=float)
    k = np.arange(-tail.size + 1, 1, dtype=float)
    c2, c1, _ = np.polyfit(k, tail, 2)
    return float(c2 + c1)  # (c2 + c1 + c0) − c0 for the parabola c2 k² + c1 k + c0


class VelocityBlend:
    """ε_k = p·e^(−τk) + q·k·e^(−λk) continuing the measured position and velocity.

    p = y_last − base(0) makes the extrapolation start at the last measured value (Eq. 20);
    q is chosen so that the first extrapolated step equals the step the measurement
    predicts (the parabola through the last ``velocity_window`` samples, one sample on), so
    the hand-over is continuous in velocity, including the hand's last acceleration. The
    position term fades within a few 1/τ samples, the velocity term within a few 1/λ. The
    velocity term's excursion, q/(λ·e), is capped at ``max_velocity_blend_mm``: a larger
    mismatch means the measured velocity is noise (a raw recording with white noise), and
    continuing it would throw the torch sideways.
    """

    def fit(
        self, measured: np.ndarray, unblended: AxisExtrapolation, params: ExtrapolationParams
    ) -> Blend:
        """The position- and velocity-continuing blend for one axis."""
        tau, lam = params.blend_decay, params.velocity_blend_decay
        position = float(measured[-1] - unblended.value(0))
        model_step = unblended.value(1) - unblended.value(0)
        wanted_step = measured_velocity(measured, params.velocity_window)
        # out(1) − out(0) = model_step + p·(e^−τ − 1) + q·e^−λ  must equal  wanted_step.
        linear = (wanted_step - model_step - position * (math.exp(-tau) - 1.0)) / math.exp(-lam)
        cap = params.max_velocity_blend_mm * lam * math.e
        linear = max(-cap, min(cap, linear))
        return Blend(position=position, linear=linear, decay=tau, linear_decay=lam)


def acf_spline_method(
    params: ExtrapolationParams | None = None, *, axes: Sequence[str] = ("y", "z")
) -> Extrapolator:
    """The former default: joint decision, ACF period, folded LSQ spline, C1 blend.

    Parameters
    ----------
    params : ExtrapolationParams, optional
        Parameters; Table 1 by default.
    axes : sequence of str
        Extrapolated axes; ``("x", "y", "z")`` continues the distance to the plane too.

    Returns
    -------
    Extrapolator
        The method.
    """
    return Extrapolator(
        params,
        name="acf-spline",
        decision=JointDecision(),
        period=JointRefinedPeriod(),
        shape=FoldedLeastSquaresSpline(),
        amplitude=NoAmplitudeCorrection(),
        blend=VelocityBlend(),
        axes=axes,
        blend_held=True,
    )
