"""The online part of the cell: the handover controller and its safety limits.

:class:`HandoverController` turns, every 4 ms cycle, the filtered hand pose and the
footswitch events into a command for the robot (SPEC steps 7-8, paper Section 3.3), through
a :class:`MotionLimiter` that keeps the velocity, acceleration and workspace limits.
"""

from teleweld.control._box import InputBox
from teleweld.control._controller import Command, ControllerParams, HandoverController
from teleweld.control._events import (
    Alarm,
    AlarmKind,
    ControllerEvent,
    ControlState,
    EventKind,
    Footswitch,
    HoldRequest,
)
from teleweld.control._history import PoseHistory
from teleweld.control._hold import HoldRamp
from teleweld.control._limits import MotionLimiter, MotionLimits
from teleweld.control._rejoin import Rejoin, hand_velocity, rejoin_weight
from teleweld.control._smoothness import (
    ROTATION,
    TRANSLATION,
    SwitchSmoothness,
    limit_hits,
    step_changes,
    switch_smoothness,
)

__all__ = [
    "ROTATION",
    "TRANSLATION",
    "Alarm",
    "AlarmKind",
    "Command",
    "ControlState",
    "ControllerEvent",
    "ControllerParams",
    "EventKind",
    "Footswitch",
    "HandoverController",
    "HoldRamp",
    "HoldRequest",
    "InputBox",
    "MotionLimiter",
    "MotionLimits",
    "PoseHistory",
    "Rejoin",
    "SwitchSmoothness",
    "hand_velocity",
    "limit_hits",
    "rejoin_weight",
    "step_changes",
    "switch_smoothness",
]
