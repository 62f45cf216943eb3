"""Parameters, status and per-cycle output shared by every input filter."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

__all__ = ["FilterOutput", "FilterParams", "FilterStatus"]

N_AXES = 6
"""x, y, z (mm) and a, b, c (deg)."""

ANGLE_AXES = slice(3, 6)
"""The orientation axes of a pose, in degrees."""


class FilterStatus(StrEnum):
    """What a filter's output of one cycle may be used for.

    The values are plain strings, so ``status == "ok"`` works.
    """

    NOT_INITIALISED = "not_initialised"
    """Too few frames since the start or since a stale period; the output is not usable."""
    OK = "ok"
    """A frame arrived recently (frame age at most ``FilterParams.bridging_after_s``)."""
    BRIDGING = "bridging"
    """No frame for longer than ``bridging_after_s`` but at most ``max_dropout_s``: the output
    is a prediction and may be used."""
    STALE = "stale"
    """No frame for longer than ``max_dropout_s``: alarm. The output holds still; the consumer
    must hold and must not extrapolate from it."""


def _check_range(
    name: str,
    value: float,
    low: float,
    high: float,
    *,
    low_open: bool = True,
    high_open: bool = False,
    unit: str = "",
) -> None:
    """Raise ValueError unless ``low < value <= high`` (or the closed/open variants asked for)."""
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if ok:
        ok = (value > low if low_open else value >= low) and (
            value < high if high_open else value <= high
        )
    if not ok:
        lo = "(" if low_open else "["
        hi = ")" if high_open else "]"
        hi_text = "inf" if math.isinf(high) else f"{high:g}"
        raise ValueError(
            f"{name} must be a finite number in {lo}{low:g}, {hi_text}{hi}{unit}, got {value!r}"
        )


@dataclass(frozen=True)
class FilterParams:
    """Tuning of the input filter (Kalman filter + PT-2 error observer) and its status logic.

    The baselines (:class:`HoldLastFrame`, :class:`LinearInterpolationLate`) use only the
    timing fields (``frame_period_s``, ``bridging_after_s``, ``max_dropout_s``,
    ``init_frames``, ``wrap_angles``).

    Attributes
    ----------
    cycle_time_s : float
        Output cycle of the robot interface, s (KUKA RSI IPO_FAST: 0.004). Range (0, 0.1].
    frame_period_s : float
        Nominal camera frame period, s (50 Hz: 0.02). Used by
        :class:`LinearInterpolationLate` after a start. Range (0, 1].
    bridging_after_s : float
        Frame age above which the status is ``bridging`` instead of ``ok``, s. The default is
        1.5 camera periods at 50 Hz, so one late frame is already reported. Range
        (0, max_dropout_s).
    max_dropout_s : float
        Frame age above which the status is ``stale``, s. Range (0, 10].
    kalman_states : int
        States per axis of the Kalman model: 3 = constant acceleration driven by white jerk,
        4 = constant jerk driven by white snap. Allowed: 3 or 4.
    process_noise_mm : float
        Power spectral density q of the white noise that drives the model of each
        translation axis: jerk (mm²/s⁵) for 3 states, snap (mm²/s⁷) for 4. Range (0, 1e15].
    process_noise_deg : float
        The same for the orientation axes, deg²/s⁵ or deg²/s⁷. Range (0, 1e15].
    measurement_noise_mm : float
        Standard deviation of the camera's position noise per axis, mm. Range (0, 100].
    measurement_noise_deg : float
        Standard deviation of the camera's angle noise per axis, deg. Range (0, 100].
    observer_frequency_hz : float
        Natural frequency f_n of the PT-2 error observer, Hz (ω_n = 2π f_n). Range
        (0, 0.25 / cycle_time_s].
    observer_damping : float
        Damping ratio ζ of the PT-2 error observer; 1 is critically damped (no overshoot).
        Range (0, 10].
    initial_velocity_std : float
        Prior standard deviation of the velocity when the Kalman filter starts from a single
        frame, mm/s and deg/s. Range (0, 1e6].
    initial_acceleration_std : float
        Prior standard deviation of the acceleration at that start, mm/s² and deg/s².
        Range (0, 1e8].
    initial_jerk_std : float
        Prior standard deviation of the jerk at that start (4 states only), mm/s³ and
        deg/s³. Range (0, 1e10].
    init_frames : int
        Frames that must be fused after a (re-)initialisation before the status leaves
        ``not_initialised``. Range [1, 1000].
    wrap_angles : bool
        Treat a, b, c as angles in degrees: a frame's angle is unwrapped to within 180° of the
        previous frame's, so a crossing of ±180° is no jump. The output angles are then
        continuous and may leave (-180, 180]; wrap them where a bounded angle is needed.
    """

    cycle_time_s: float = 0.004
    frame_period_s: float = 0.02
    bridging_after_s: float = 0.03
    max_dropout_s: float = 0.1
    kalman_states: int = 3
    process_noise_mm: float = 3.0e5
    process_noise_deg: float = 3.0e5
    measurement_noise_mm: float = 0.1
    measurement_noise_deg: float = 0.1
    observer_frequency_hz: float = 10.0
    observer_damping: float = 1.0
    initial_velocity_std: float = 200.0
    initial_acceleration_std: float = 2000.0
    initial_jerk_std: float = 20000.0
    init_frames: int = 3
    wrap_angles: bool = True

    def __post_init__(self) -> None:
        _check_range("cycle_time_s", self.cycle_time_s, 0.0, 0.1, unit=" s")
        _check_range("frame_period_s", self.frame_period_s, 0.0, 1.0, unit=" s")
        _check_range("max_dropout_s", self.max_dropout_s, 0.0, 10.0, unit=" s")
        _check_range(
            "bridging_after_s",
            self.bridging_after_s,
            0.0,
            self.max_dropout_s,
            high_open=True,
            unit=" s (below max_dropout_s)",
        )
        if isinstance(self.kalman_states, bool) or self.kalman_states not in (3, 4):
            raise ValueError(
                "kalman_states must be 3 (constant acceleration) or 4 (constant jerk), "
                f"got {self.kalman_states!r}"
            )
        _check_range("process_noise_mm", self.process_noise_mm, 0.0, 1e15)
        _check_range("process_noise_deg", self.process_noise_deg, 0.0, 1e15)
        _check_range("measurement_noise_mm", self.measurement_noise_mm, 0.0, 100.0, unit=" mm")
        _check_range("measurement_noise_deg", self.measurement_noise_deg, 0.0, 100.0, unit=" deg")
        _check_range(
            "observer_frequency_hz",
            self.observer_frequency_hz,
            0.0,
            0.25 / self.cycle_time_s,
            unit=" Hz (a quarter of the cycle rate)",
        )
        _check_range("observer_damping", self.observer_damping, 0.0, 10.0)
        _check_range("initial_velocity_std", self.initial_velocity_std, 0.0, 1e6)
        _check_range("initial_acceleration_std", self.initial_acceleration_std, 0.0, 1e8)
        _check_range("initial_jerk_std", self.initial_jerk_std, 0.0, 1e10)
        if (
            not isinstance(self.init_frames, int | np.integer)
            or isinstance(self.init_frames, bool)
            or not 1 <= self.init_frames <= 1000
        ):
            raise ValueError(
                f"init_frames must be an integer in [1, 1000], got {self.init_frames!r}"
            )
        if not isinstance(self.wrap_angles, bool | np.bool_):
            raise ValueError(f"wrap_angles must be True or False, got {self.wrap_angles!r}")


@dataclass(slots=True)
class FilterOutput:
    """One cycle of a filter's output.

    Pass an instance back to ``step(t, out=...)`` to have it overwritten in place instead of
    allocating a new one each cycle.

    Attributes
    ----------
    t : float
        The cycle time, s.
    position : ndarray, shape (6,)
        x, y, z (mm) and a, b, c (deg).
    velocity : ndarray, shape (6,)
        Time derivative of ``position``, mm/s and deg/s.
    acceleration : ndarray, shape (6,)
        Second time derivative of ``position``, mm/s² and deg/s².
    status : FilterStatus
        What the output may be used for.
    frame_age_s : float
        Time since the newest accepted frame's timestamp, s (inf before the first frame).
    """

    t: float = math.nan
    position: np.ndarray = field(default_factory=lambda: np.zeros(N_AXES))
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(N_AXES))
    acceleration: np.ndarray = field(default_factory=lambda: np.zeros(N_AXES))
    status: FilterStatus = FilterStatus.NOT_INITIALISED
    frame_age_s: float = math.inf
