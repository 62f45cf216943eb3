"""Input filter: 50 Hz camera poses in, a smooth 250 Hz pose for the robot out.

The paper's group used a linear Kalman filter with a PT-2 error observer (reference [30] of
Ebel et al., Robotics 2021); :class:`PoseFilter` is our design of that structure (see
:mod:`teleweld.filtering._kalman` for the model). :class:`HoldLastFrame` and
:class:`LinearInterpolationLate` are baselines behind the same interface, and the metrics
measure lag, error and smoothness against ground truth.

Every filter is allocated once and then driven by two calls: ``push_frame(t, pose)`` when a
camera frame arrives and ``step(t)`` once per 4 ms cycle. Every frame is gated first (a
position outside the hand's workspace plus a margin, an angle beyond a limit, a time out of
order or far ahead of the cycle; for :class:`PoseFilter` also a χ² test of the Kalman
innovation, with re-initialisation after persistent refusals): a frame is evidence, not a
command. :class:`FilterCounters` (``filter.counters``, also in every
:class:`FilterOutput`) counts what was accepted and refused per :class:`RejectReason`.
"""

from teleweld.filtering._base import FrameFilter
from teleweld.filtering._baselines import HoldLastFrame, LinearInterpolationLate
from teleweld.filtering._kalman import PoseFilter, observer_transition
from teleweld.filtering._metrics import lag_by_cross_correlation, peak_jerk, rms_error
from teleweld.filtering._params import (
    FilterCounters,
    FilterOutput,
    FilterParams,
    FilterStatus,
    RejectReason,
)
from teleweld.filtering._run import FilterRun, run_filter

__all__ = [
    "FilterCounters",
    "FilterOutput",
    "FilterParams",
    "FilterRun",
    "FilterStatus",
    "FrameFilter",
    "HoldLastFrame",
    "LinearInterpolationLate",
    "PoseFilter",
    "RejectReason",
    "lag_by_cross_correlation",
    "observer_transition",
    "peak_jerk",
    "rms_error",
    "run_filter",
]
