"""Parameters, status and per-cycle output shared by every input filter."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

__all__ = ["FilterCounters", "FilterOutput", "FilterParams", "FilterStatus", "RejectReason"]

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


class RejectReason(StrEnum):
    """Why a filter refused a camera frame (one counter each in :class:`FilterCounters`)."""

    NONFINITE = "nonfinite"
    """The time or a pose value was NaN or infinite."""
    OUT_OF_ORDER = "out_of_order"
    """The time was not after the newest accepted frame's (duplicate or reordered)."""
    FUTURE = "future"
    """The time was more than ``max_dropout_s`` after the newest cycle's time."""
    MAGNITUDE = "magnitude"
    """A position outside the gate workspace plus its margin, or an angle beyond
    ``gate_angle_limit_deg``: finite but physically impossible for the hand."""
    INNOVATION = "innovation"
    """The χ² test on the Kalman innovation failed (an outlier for the motion model)."""


@dataclass(slots=True)
class FilterCounters:
    """What a filter did with the frames it was offered, since it was made.

    One instance lives in each filter (``filter.counters``) and is updated in place; every
    :class:`FilterOutput` a filter writes refers to it, so the cell can report the counts each
    cycle without an allocation. Copy it with :meth:`as_dict` to keep a snapshot.

    Attributes
    ----------
    accepted : int
        Frames used (fused into the estimate).
    rejected_nonfinite, rejected_out_of_order, rejected_future : int
        Frames refused, per :class:`RejectReason`.
    rejected_magnitude, rejected_innovation : int
        Frames refused by the magnitude and the innovation gate.
    reinitialised : int
        Starts of the estimate from a single frame: the first frame, the first frame after a
        stale period, and every re-initialisation after persistent innovation rejects.
    reinit_after_rejects : int
        The part of ``reinitialised`` caused by ``gate_reinit_frames`` consecutive innovation
        rejects (a real relocation of the hand, or of the tracker's origin).
    consecutive_rejects : int
        Innovation rejects since the last accepted frame (0 after an accepted one).
    """

    accepted: int = 0
    rejected_nonfinite: int = 0
    rejected_out_of_order: int = 0
    rejected_future: int = 0
    rejected_magnitude: int = 0
    rejected_innovation: int = 0
    reinitialised: int = 0
    reinit_after_rejects: int = 0
    consecutive_rejects: int = 0

    @property
    def rejected(self) -> int:
        """Frames refused for any reason."""
        return (
            self.rejected_nonfinite
            + self.rejected_out_of_order
            + self.rejected_future
            + self.rejected_magnitude
            + self.rejected_innovation
        )

    def count_reject(self, reason: RejectReason) -> None:
        """Add one frame refused for ``reason``."""
        name = f"rejected_{reason.value}"
        setattr(self, name, getattr(self, name) + 1)

    def as_dict(self) -> dict[str, int]:
        """A snapshot: every counter by its attribute name, plus ``rejected`` (the total)."""
        out = {name: getattr(self, name) for name in self.__slots__}
        out["rejected"] = self.rejected
        return out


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
    r"""Tuning of the input filter (Kalman filter + PT-2 error observer) and its status logic.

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
    gate_low_mm, gate_high_mm : tuple of 3 floats
        Corners (x, y, z, mm, input-device frame) of the space the hand can physically reach
        -- by default the paper's input box (:class:`teleweld.control.InputBox`'s default,
        300 × 527 × 296 mm from x = 0, centred on y = z = 0). Magnitude gate: a frame whose
        position lies further than ``gate_margin_mm`` outside this box is refused
        (``rejected_magnitude``), whatever its time; so is a frame with an angle beyond
        ``gate_angle_limit_deg``. This bounds every value that reaches the Kalman state.
        Each low must be below its high; every value finite within ±1e6 mm.
    gate_margin_mm : float
        How far outside the gate box a frame may still lie, mm (tracker calibration error,
        a hand just beyond the wall). Range [0, 1e6].
    gate_angle_limit_deg : float
        Largest magnitude of a frame's raw angle a, b, c, deg (trackers report (-180, 180] or
        [0, 360)). Range (0, 1e6].
    gate_false_reject_probability : float
        Innovation gate: the probability that a frame which does follow the motion model is
        refused. The test is :math:`d^2 = \sum_i \nu_i^2 / (S_i + e_i^2) > \chi^2_6(1 - p)`,
        the 6-degree-of-freedom χ² quantile (``scipy.stats.chi2.isf(p, 6)``), with
        :math:`\nu_i` the Kalman innovation of axis *i*, :math:`S_i` its predicted variance
        and :math:`e_i` the model error below. 0 switches the innovation gate off. Range
        [0, 0.5]. The default 1e-6 puts the threshold at d² = 39.4 (6.3 σ on one axis).
        Only :class:`PoseFilter` has an innovation; the baselines ignore it.
    gate_model_error_mm, gate_model_error_deg : float
        Standard deviation :math:`e_i` of the hand motion the Kalman model does not predict,
        added to the innovation variance in the gate only (mm for x, y, z; deg for a, b, c).
        A hand is not a constant-acceleration model driven by the tuned white jerk: its
        8-12 Hz tremor and the camera's timing jitter make innovations of up to 2.8 mm and
        0.9 deg on the synthetic welder (30 s of each pattern, three camera seeds), about
        14 times the model's own innovation std (0.2 mm). With the defaults (1 mm, 0.5 deg)
        the gate passes all of those and refuses a frame more than 6.4 mm (3.4 deg) off the
        prediction in one axis. With both 0 the test is the exact χ² test of the model
        (a false-reject rate equal to ``gate_false_reject_probability`` when the motion
        follows the model, which the tests check). Range [0, 1000].
    gate_reinit_frames : int
        After this many consecutive innovation rejects the filter re-initialises on the
        newest frame (``reinit_after_rejects``): a hand (or a tracker origin) that really
        moved is followed again on the frame after N refused ones -- 80 ms at 50 Hz with the
        default 3 -- while a single glitch, or a burst of at most N frames, never reaches the
        state. (The gate also widens by itself: the predicted variance grows with the time
        since the last accepted frame, so a move of a few tens of mm is taken back before.)
        N frame periods should stay below ``max_dropout_s`` (3 × 20 ms < 100 ms): refused
        frames do not refresh the frame age, so a longer N lets the filter go ``stale``
        first -- which restarts it from the next frame too, but with the watchdog's hold.
        The output is pulled onto the new position by the PT-2 observer without a position
        or velocity step, and the status is ``not_initialised`` for ``init_frames`` frames,
        as after a dropout. Range [1, 1000].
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
    gate_low_mm: tuple[float, ...] = (0.0, -263.5, -148.0)
    gate_high_mm: tuple[float, ...] = (300.0, 263.5, 148.0)
    gate_margin_mm: float = 200.0
    gate_angle_limit_deg: float = 360.0
    gate_false_reject_probability: float = 1e-6
    gate_model_error_mm: float = 1.0
    gate_model_error_deg: float = 0.5
    gate_reinit_frames: int = 3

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
        self._check_gate()

    def for_box(self, low: Sequence[float], high: Sequence[float]) -> FilterParams:
        """These parameters with the magnitude gate around an input box's corners.

        Parameters
        ----------
        low, high : sequence of 3 floats
            The box's corners, mm (e.g. :attr:`teleweld.control.InputBox.low` and
            ``high``); the gate is that box widened by ``gate_margin_mm``.
        """
        return dataclasses.replace(
            self,
            gate_low_mm=tuple(float(v) for v in low),
            gate_high_mm=tuple(float(v) for v in high),
        )

    def _check_gate(self) -> None:
        for name in ("gate_low_mm", "gate_high_mm"):
            corner = getattr(self, name)
            if not (
                isinstance(corner, tuple)
                and len(corner) == 3
                and all(
                    isinstance(v, int | float)
                    and not isinstance(v, bool)
                    and math.isfinite(v)
                    and abs(v) <= 1e6
                    for v in corner
                )
            ):
                raise ValueError(
                    f"{name} must be 3 finite numbers (x, y, z) within ±1e6 mm, got {corner!r}"
                )
        for axis, lo, hi in zip("xyz", self.gate_low_mm, self.gate_high_mm, strict=True):
            if not lo < hi:
                raise ValueError(
                    f"gate_low_mm must be below gate_high_mm on every axis, got {axis} "
                    f"{lo:g} >= {hi:g}"
                )
        _check_range("gate_margin_mm", self.gate_margin_mm, 0.0, 1e6, low_open=False, unit=" mm")
        _check_range("gate_angle_limit_deg", self.gate_angle_limit_deg, 0.0, 1e6, unit=" deg")
        _check_range(
            "gate_false_reject_probability",
            self.gate_false_reject_probability,
            0.0,
            0.5,
            low_open=False,
        )
        _check_range("gate_model_error_mm", self.gate_model_error_mm, 0.0, 1000.0, low_open=False)
        _check_range("gate_model_error_deg", self.gate_model_error_deg, 0.0, 1000.0, low_open=False)
        n = self.gate_reinit_frames
        if not isinstance(n, int | np.integer) or isinstance(n, bool) or not 1 <= n <= 1000:
            raise ValueError(f"gate_reinit_frames must be an integer in [1, 1000], got {n!r}")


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
    counters : FilterCounters
        The filter's frame counters (accepted, refused per reason, re-initialisations): the
        filter's own live instance, not a copy.
    """

    t: float = math.nan
    position: np.ndarray = field(default_factory=lambda: np.zeros(N_AXES))
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(N_AXES))
    acceleration: np.ndarray = field(default_factory=lambda: np.zeros(N_AXES))
    status: FilterStatus = FilterStatus.NOT_INITIALISED
    frame_age_s: float = math.inf
    counters: FilterCounters = field(default_factory=FilterCounters)
