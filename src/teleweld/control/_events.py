"""Typed events, alarms and states of the handover controller, each with a timestamp."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

__all__ = ["Alarm", "AlarmKind", "ControlState", "ControllerEvent", "EventKind", "Footswitch"]


class ControlState(StrEnum):
    """Who commands the robot."""

    TRACKING = "tracking"
    """The robot follows the hand (plus the offset left by the last handover)."""
    EXTRAPOLATING = "extrapolating"
    """The robot continues the fitted motion by itself; the hand is free to reposition."""
    RESUMING = "resuming"
    """Translation follows the hand again; orientation blends towards the hand, Eq. (21)."""


class EventKind(StrEnum):
    """What a :class:`ControllerEvent` reports."""

    STATE = "state"
    """The state changed."""
    REFUSED = "refused"
    """A footswitch press was refused; the message says why."""
    FITTING = "fitting"
    """A press started a fit (outside the cycle); the switch follows."""
    WAITING = "waiting"
    """A press to take over waits for the holding position of the pattern."""
    FIT = "fit"
    """An extrapolation was fitted and the robot now follows it; ``details`` holds its summary."""


class AlarmKind(StrEnum):
    """What went wrong."""

    VELOCITY_LIMIT = "velocity-limit"
    ACCELERATION_LIMIT = "acceleration-limit"
    WORKSPACE = "workspace"
    INPUT_LOST = "input-lost"
    INVALID_INPUT = "invalid-input"


@dataclass(frozen=True, slots=True)
class Footswitch:
    """A footswitch press (from the pedal, a key, or the GUI).

    Attributes
    ----------
    t : float
        When it was pressed (s, the controller's clock).
    source : str
        Where it came from, for the log.
    """

    t: float
    source: str = "footswitch"


@dataclass(frozen=True, slots=True)
class ControllerEvent:
    """Something the controller did, for the GUI and the log.

    Attributes
    ----------
    t : float
        Controller time (s).
    kind : EventKind
        What happened.
    message : str
        A sentence for the operator.
    details : mapping
        Machine-readable facts (e.g. the fit summary, the new state).
    """

    t: float
    kind: EventKind
    message: str
    details: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class Alarm:
    """A safety condition that started at time ``t`` (raised once per occurrence).

    Attributes
    ----------
    t : float
        Controller time (s).
    kind : AlarmKind
        Which condition.
    message : str
        What happened and what the controller did about it.
    """

    t: float
    kind: AlarmKind
    message: str
