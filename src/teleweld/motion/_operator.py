"""The human operator: a weave pattern as a hand performs it, with drift, tremor and wobble.

The intended motion (the ground truth) is the pattern with slow drift of its period, width,
direction and speed, and a slow wander of the distance ``x`` and the angles ``a, b, c``.
The observed hand motion is the ground truth plus two band-limited noises on ``x, y, z``
(physiological tremor, 8-12 Hz, and low-frequency wobble, 1-3.5 Hz) and angular tremor on
``a, b, c``. Each random part draws from its own stream of ``numpy.random.SeedSequence(seed)``,
so switching one part off leaves the others unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import cumulative_trapezoid

from teleweld.motion._noise import band_limited_noise
from teleweld.motion._pattern import WeavePattern, travel_axis, weave_axis

__all__ = ["OperatorModel", "SyntheticWeld", "synthesize_weld"]

_STREAMS = (
    "period",
    "width",
    "direction",
    "speed",
    "tremor",
    "wobble",
    "x_wander",
    "angle_wander",
    "angle_tremor",
)
_DEFAULT_START_POSE = (150.0, 0.0, 0.0, 0.0, 15.0, 0.0)
_MAX_DURATION_S = 24 * 3600.0


@dataclass(frozen=True)
class OperatorModel:
    """How a human hand deviates from the pattern it means to draw.

    Every drift is a zero-mean Gaussian process band-limited to ``(0, drift_bandwidth_hz]``;
    a zero drift setting gives an exactly periodic pattern. Period, width and speed drift
    multiplicatively: ``P(t) = P0 · exp(period_drift · n(t))`` with ``n`` of unit RMS.
    RMS values of tremor and wobble are per axis (x, y and z each get that RMS), which is
    how the paper's tremor threshold (3 mm on one axis's residual) reads them.

    Parameters
    ----------
    period_drift : float
        RMS of the log of the period (≈ relative RMS), in [0, 0.5].
    width_drift : float
        RMS of the log of the width, in [0, 0.5]. It scales the whole figure.
    direction_drift_deg : float
        RMS of the travel direction's wander in degrees, in [0, 45].
    speed_drift : float
        RMS of the log of the travel speed, in [0, 0.5].
    drift_bandwidth_hz : float
        Highest frequency of every drift and wander, in (0, 1] Hz.
    tremor_rms_mm : float
        Physiological tremor RMS per axis in mm, in [0, 5] (typical 0.1-0.3).
    tremor_band_hz : tuple of float
        Band of the tremor, ``0 < low < high``; default (8, 12) Hz.
    wobble_rms_mm : float
        Low-frequency wobble RMS per axis in mm, in [0, 10] (the paper's welder: 2.5).
    wobble_band_hz : tuple of float
        Band of the wobble, ``0 < low < high``; default (1, 3.5) Hz.
    x_wander_mm : float
        RMS of the slow wander of the distance x in mm, in [0, 50].
    angle_wander_deg : float
        RMS of the slow wander of each angle a, b, c in degrees, in [0, 30].
    angle_tremor_deg : float
        RMS of the angular tremor of each angle in degrees (tremor band), in [0, 5].
    """

    period_drift: float = 0.03
    width_drift: float = 0.05
    direction_drift_deg: float = 1.0
    speed_drift: float = 0.05
    drift_bandwidth_hz: float = 0.05
    tremor_rms_mm: float = 0.2
    tremor_band_hz: tuple[float, float] = (8.0, 12.0)
    wobble_rms_mm: float = 1.0
    wobble_band_hz: tuple[float, float] = (1.0, 3.5)
    x_wander_mm: float = 1.0
    angle_wander_deg: float = 1.0
    angle_tremor_deg: float = 0.1

    def __post_init__(self) -> None:
        for name, upper in (
            ("period_drift", 0.5),
            ("width_drift", 0.5),
            ("direction_drift_deg", 45.0),
            ("speed_drift", 0.5),
            ("tremor_rms_mm", 5.0),
            ("wobble_rms_mm", 10.0),
            ("x_wander_mm", 50.0),
            ("angle_wander_deg", 30.0),
            ("angle_tremor_deg", 5.0),
        ):
            _check_range(name, getattr(self, name), 0.0, upper)
        bandwidth = self.drift_bandwidth_hz
        if not (_is_number(bandwidth) and 0 < bandwidth <= 1.0):
            raise ValueError(f"drift_bandwidth_hz must be in (0, 1] Hz (got {bandwidth!r})")
        for name in ("tremor_band_hz", "wobble_band_hz"):
            band = getattr(self, name)
            if (
                len(band) != 2
                or not all(_is_number(f) for f in band)
                or not 0 < band[0] < band[1] <= 100.0
            ):
                raise ValueError(f"{name} must be (low, high) with 0 < low < high <= 100 Hz")

    @classmethod
    def exact(cls) -> OperatorModel:
        """A metronome: no drift, no wander, no tremor, no wobble."""
        return cls(
            period_drift=0.0,
            width_drift=0.0,
            direction_drift_deg=0.0,
            speed_drift=0.0,
            tremor_rms_mm=0.0,
            wobble_rms_mm=0.0,
            x_wander_mm=0.0,
            angle_wander_deg=0.0,
            angle_tremor_deg=0.0,
        )

    def describe(self) -> str:
        """One line with every parameter, as written into recordings."""
        return (
            f"operator period_drift={self.period_drift:g} width_drift={self.width_drift:g} "
            f"direction_drift_deg={self.direction_drift_deg:g} "
            f"speed_drift={self.speed_drift:g} drift_bandwidth_hz={self.drift_bandwidth_hz:g} "
            f"tremor_rms_mm={self.tremor_rms_mm:g} "
            f"tremor_band_hz={self.tremor_band_hz[0]:g}-{self.tremor_band_hz[1]:g} "
            f"wobble_rms_mm={self.wobble_rms_mm:g} "
            f"wobble_band_hz={self.wobble_band_hz[0]:g}-{self.wobble_band_hz[1]:g} "
            f"x_wander_mm={self.x_wander_mm:g} angle_wander_deg={self.angle_wander_deg:g} "
            f"angle_tremor_deg={self.angle_tremor_deg:g}"
        )


@dataclass(frozen=True, eq=False)
class SyntheticWeld:
    """A synthetic hand motion with its ground truth, sample by sample.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times in seconds, ``k · sample_time`` from 0.
    poses : ndarray, shape (N, 6)
        Observed hand poses x, y, z (mm), a, b, c (deg): truth + tremor + wobble.
    truth : ndarray, shape (N, 6)
        The intended poses: the drifting pattern and the slow wander, without tremor
        and wobble.
    phase : ndarray, shape (N,)
        Instantaneous phase θ = 2π ∫ f dt in radians (0 for a line).
    period : ndarray, shape (N,)
        Instantaneous true period 1/f in seconds (inf for a line).
    width : ndarray, shape (N,)
        Instantaneous true lateral peak-to-peak in mm (0 for a line).
    direction_deg : ndarray, shape (N,)
        Instantaneous travel direction, degrees from +z towards +y.
    travel_speed : ndarray, shape (N,)
        Instantaneous speed of the centre point along the travel axis in mm/s.
    pattern : WeavePattern
        The nominal pattern.
    operator : OperatorModel
        The operator model.
    seed : int
        The seed.
    sample_time : float
        Time between samples in seconds.
    start_pose : tuple of float
        The nominal pose at t = 0 (the centre point; the figure's offset is added).
    """

    t: np.ndarray
    poses: np.ndarray
    truth: np.ndarray
    phase: np.ndarray
    period: np.ndarray
    width: np.ndarray
    direction_deg: np.ndarray
    travel_speed: np.ndarray
    pattern: WeavePattern
    operator: OperatorModel
    seed: int
    sample_time: float
    start_pose: tuple[float, ...] = field(default=_DEFAULT_START_POSE)

    @property
    def duration(self) -> float:
        """Time from the first to the last sample, in seconds."""
        return float(self.t[-1] - self.t[0])


def _check_weld_args(
    duration_s: float, sample_time: float, seed: int, start_pose: tuple[float, ...]
) -> None:
    """Refuse the arguments of :func:`synthesize_weld` that it cannot honour, by name."""
    _check_range("duration_s", duration_s, 0.0, _MAX_DURATION_S, open_low=True)
    _check_range("sample_time", sample_time, 1e-4, 0.05)
    if not isinstance(seed, int | np.integer) or isinstance(seed, bool) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer (got {seed!r})")
    if len(start_pose) != 6 or not all(_is_number(v) for v in start_pose):
        raise ValueError(f"start_pose must be 6 finite numbers x, y, z, a, b, c (got {start_pose})")
    if duration_s < 2 * sample_time:
        raise ValueError(
            f"duration_s must be at least two samples ({2 * sample_time:g} s), got {duration_s}"
        )


def synthesize_weld(
    pattern: WeavePattern,
    operator: OperatorModel,
    duration_s: float,
    *,
    sample_time: float = 0.004,
    seed: int = 0,
    start_pose: tuple[float, float, float, float, float, float] = _DEFAULT_START_POSE,
) -> SyntheticWeld:
    """Synthesize a hand performing a weave pattern, seeded and reproducible.

    With phase ``θ(t) = 2π (t / P0 + ∫ (f − 1/P0) dt)`` (the instantaneous frequency
    ``f = 1/P(t)`` integrated, so drift never breaks the motion), scale ``s(t) = W(t)/W0``,
    direction ``φ(t)`` and speed ``v(t)``, the intended y-z position is ::

        c(t) = c0 + v0 d(φ0) t + ∫ (v d(φ) − v0 d(φ0)) dt        (centre point)
        p(t) = c(t) + s(t) · (u(θ) n(φ) + v(θ) d(φ))              (figure, see WeavePattern)

    (integrals by the trapezoidal rule on the sample grid). With every drift zero this is
    exactly ``c0 + pattern.evaluate(t)``.

    Parameters
    ----------
    pattern : WeavePattern
        The nominal pattern.
    operator : OperatorModel
        Drift, tremor and wobble; :meth:`OperatorModel.exact` for none.
    duration_s : float
        Length in seconds, in (0, 86400]; the last sample is at the largest
        ``k · sample_time <= duration_s``.
    sample_time : float
        Time between samples in seconds, in [1e-4, 0.05]; the robot's 0.004 s by default.
    seed : int
        Seed of every random part, a non-negative integer.
    start_pose : tuple of 6 float
        Nominal pose ``x, y, z, a, b, c`` of the centre point at t = 0.

    Returns
    -------
    SyntheticWeld
        Observed poses, ground truth and the instantaneous true pattern parameters.
    """
    _check_weld_args(duration_s, sample_time, seed, start_pose)
    op = operator
    streams = dict(
        zip(
            _STREAMS,
            (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(len(_STREAMS))),
            strict=True,
        )
    )
    n = math.floor(duration_s / sample_time + 1e-9) + 1
    t = np.arange(n) * sample_time
    slow = (0.0, op.drift_bandwidth_hz)

    def drift(name: str, rms: float, columns: int = 1) -> np.ndarray:
        noise = band_limited_noise(streams[name], n, sample_time, slow, rms, columns=columns)
        return noise[:, 0] if columns == 1 else noise

    # Phase: integrate the instantaneous frequency (exactly t / P0 without drift).
    period = pattern.period_s * np.exp(drift("period", op.period_drift))
    if pattern.is_periodic:
        f0 = 1.0 / pattern.period_s
        excess = cumulative_trapezoid(1.0 / period - f0, t, initial=0.0)
        phase = 2.0 * math.pi * (t * f0 + excess)
    else:
        period = np.full(n, math.inf)
        phase = np.zeros(n)
    scale = np.exp(drift("width", op.width_drift))
    direction = pattern.direction_deg + drift("direction", op.direction_drift_deg)
    speed = pattern.travel_speed_mm_s * np.exp(drift("speed", op.speed_drift))

    d0 = pattern.travel_velocity
    d_t = travel_axis(direction)
    n_t = weave_axis(direction)
    excess_travel = cumulative_trapezoid(speed[:, None] * d_t - d0, t, axis=0, initial=0.0)
    centre = np.asarray(start_pose[1:3], dtype=float) + t[:, None] * d0 + excess_travel
    lateral, along = pattern.figure(phase)
    yz = centre + scale[:, None] * (lateral[:, None] * n_t + along[:, None] * d_t)

    truth = np.empty((n, 6))
    truth[:, 0] = start_pose[0] + drift("x_wander", op.x_wander_mm)
    truth[:, 1:3] = yz
    truth[:, 3:6] = np.asarray(start_pose[3:6], dtype=float) + drift(
        "angle_wander", op.angle_wander_deg, columns=3
    )

    observed = truth.copy()
    observed[:, 0:3] += band_limited_noise(
        streams["tremor"], n, sample_time, op.tremor_band_hz, op.tremor_rms_mm, columns=3
    )
    observed[:, 0:3] += band_limited_noise(
        streams["wobble"], n, sample_time, op.wobble_band_hz, op.wobble_rms_mm, columns=3
    )
    observed[:, 3:6] += band_limited_noise(
        streams["angle_tremor"], n, sample_time, op.tremor_band_hz, op.angle_tremor_deg, columns=3
    )
    return SyntheticWeld(
        t=t,
        poses=observed,
        truth=truth,
        phase=phase,
        period=period,
        width=pattern.width_mm * scale,
        direction_deg=direction,
        travel_speed=speed,
        pattern=pattern,
        operator=op,
        seed=int(seed),
        sample_time=float(sample_time),
        start_pose=tuple(float(v) for v in start_pose),
    )


def _is_number(value: object) -> bool:
    return (
        isinstance(value, int | float | np.integer | np.floating)
        and not isinstance(value, bool)
        and math.isfinite(value)  # type: ignore[arg-type]
    )


def _check_range(
    name: str, value: object, low: float, high: float, *, open_low: bool = False
) -> None:
    ok = _is_number(value) and (
        (low < value <= high) if open_low else (low <= value <= high)  # type: ignore[operator]
    )
    if not ok:
        bracket = "(" if open_low else "["
        raise ValueError(f"{name} must be in {bracket}{low:g}, {high:g}] (got {value!r})")
