"""Typed events, alarms and states of the handover controller, each with a timestamp.

The kinds are the wire's closed enums (:mod:`teleweld.wire`), re-exported here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from teleweld.wire import AlarmKind, ControlState, EventKind

__all__ = [
    "Alarm",
    "AlarmKind",
    "ControlState",
    "ControllerEvent",
    "EventKind",
    "Footswitch",
    "HoldRequest",
]


@dataclass(frozen=True, slots=True)
class _OperatorRequest:
    """What the operator asks of the controller, and when: the shape of every request.

    Attributes
    ----------
    t : float
        When it was made (s, the controller's clock).
    source : str
        Where it came from, for the log.
    authenticated : bool
        Whether its sender is known to be the operator's: the operator page's own channel,
        or a sender holding the cell's key (``docs/security.md``). False for a plain
        datagram a keyless cell takes from any local process.
    """

    t: float
    source: str
    authenticated: bool = True


@dataclass(frozen=True, slots=True)
class Footswitch(_OperatorRequest):
    """A footswitch press (from the pedal, a key, or the GUI): ``t`` and ``source``."""

    source: str = "footswitch"


@dataclass(frozen=True, slots=True)
class HoldRequest(_OperatorRequest):
    """A request to bring the robot to a standstill (the operator's hold button).

    The robot decelerates within the motion limits and stays; the next footswitch press
    releases it (tracking then takes up the hand relative to where the robot stands). A
    hold an authenticated request set is released only by an authenticated press: a plain
    press from an unknown sender cannot take the robot out of it. ``t``, ``source`` and
    ``authenticated`` as for every request (default source ``"gui"``).
    """

    source: str = "gui"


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
