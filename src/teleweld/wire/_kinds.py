"""The closed sets of names that cross a wire: states, phases, event and alarm kinds.

Every kind the cell reports is a member of one of these enums, and ``docs/wire-formats.md``
lists each member (a test checks both ways). Python code compares members; the wire carries
their string values.
"""

from __future__ import annotations

from enum import StrEnum

__all__ = ["ALARM_SEVERITY", "AlarmKind", "CellPhase", "ControlState", "EventKind", "Severity"]


class ControlState(StrEnum):
    """Who commands the robot."""

    TRACKING = "tracking"
    """The robot follows the hand (plus the offset left by the last handover)."""
    EXTRAPOLATING = "extrapolating"
    """The robot continues the fitted motion by itself; the hand is free to reposition."""
    RESUMING = "resuming"
    """Translation follows the hand again; orientation blends towards the hand, Eq. (21)."""


class CellPhase(StrEnum):
    """Where the cell is in its start-up: a state, never an alarm."""

    WAITING_FOR_ROBOT = "waiting-for-robot"
    """No robot pose known yet: the robot is answered with zero correction."""
    WAITING_FOR_CAMERA = "waiting-for-camera"
    """The robot is known, no usable hand pose has arrived yet: the robot holds."""
    RUNNING = "running"
    """Hand and robot are both known; from now on a missing input is an alarm."""


class EventKind(StrEnum):
    """What an event reports (something that happened once, not a condition)."""

    STATE = "state"
    """The controller's state changed."""
    REFUSED = "refused"
    """A footswitch press was refused; the message says why."""
    FITTING = "fitting"
    """A press started a fit (outside the cycle); the switch follows."""
    WAITING = "waiting"
    """A press to take over waits for the holding position of the pattern."""
    FIT = "fit"
    """An extrapolation was fitted and the robot now follows it; ``details`` holds its summary."""
    PHASE = "phase"
    """The cell's start-up phase changed (:class:`CellPhase`); ``details`` has from/to."""
    HOLD = "hold"
    """The robot is brought to a standstill, reached it, or was released (``details``:
    ``action`` start | standstill | release, ``reason`` request | unattended)."""
    ROBOT = "robot"
    """The robot link locked to a robot (configured address or handshake); says who."""


class AlarmKind(StrEnum):
    """A condition that is active until it clears (one alarm per condition, not per cycle)."""

    VELOCITY_LIMIT = "velocity-limit"
    """The motion limiter clamped the commanded velocity."""
    ACCELERATION_LIMIT = "acceleration-limit"
    """The motion limiter clamped the commanded acceleration."""
    WORKSPACE = "workspace"
    """The command was held at the workspace's wall."""
    INPUT_LOST = "input-lost"
    """Pose frames arrive but the filter has no usable hand pose: the robot holds (or, while
    extrapolating, continues the extrapolation; the message says which)."""
    INVALID_INPUT = "invalid-input"
    """The hand pose was not 6 finite numbers: ignored."""
    WATCHDOG = "watchdog"
    """The pose source has been silent longer than the watchdog timeout: the robot holds (or,
    while extrapolating, continues the extrapolation; the message says which)."""
    LATE_LIMIT = "late-limit"
    """The robot reports as many late replies as its limit: it has stopped."""
    CORRECTION_LIMIT = "correction-limit"
    """The robot link's correction limit capped the command: the robot no longer follows it."""
    LATE_PACKETS = "late-packets"
    """The GUI server saw the link's late count rise (derived from telemetry)."""
    MALFORMED_PACKETS = "malformed-packets"
    """The GUI server saw the link's malformed count rise (derived from telemetry)."""
    FIT_WORKER = "fit-worker"
    """The fit worker process died and was restarted (a fit pending then was refused)."""
    UNATTENDED_LIMIT = "unattended-limit"
    """The robot extrapolated unattended for its configured limit: it slows to a standstill."""
    LOG_FAILED = "log-failed"
    """The session log cannot be written (full disk, unwritable path): the cell goes on."""
    ROBOT_RESTART = "robot-restart"
    """A new robot session (IPOC reset or jump, robot silent, or its pose far from the last
    command): the cell starts again from the robot's pose with zero correction."""
    ROBOT_CYCLE = "robot-cycle"
    """The robot's cycle (measured, or its IPOC step) differs from the configured one."""
    ROBOT_POSE = "robot-pose"
    """The robot reports a pose away from where the last correction put it (no new session:
    it still runs RSI with its correction)."""
    FOREIGN_PACKETS = "foreign-packets"
    """``<Rob>`` packets from other senders than the locked robot: counted, never answered."""


class Severity(StrEnum):
    """How urgent an alarm is for the operator (ISA-18.2 style priorities)."""

    ADVISORY = "advisory"
    """Worth knowing; the weld goes on as commanded."""
    WARNING = "warning"
    """The robot does not do exactly what was asked; look soon."""
    CRITICAL = "critical"
    """The robot holds or has stopped; act now."""


ALARM_SEVERITY: dict[AlarmKind, Severity] = {
    AlarmKind.VELOCITY_LIMIT: Severity.ADVISORY,
    AlarmKind.ACCELERATION_LIMIT: Severity.ADVISORY,
    AlarmKind.WORKSPACE: Severity.WARNING,
    AlarmKind.INPUT_LOST: Severity.CRITICAL,
    AlarmKind.INVALID_INPUT: Severity.WARNING,
    AlarmKind.WATCHDOG: Severity.CRITICAL,
    AlarmKind.LATE_LIMIT: Severity.CRITICAL,
    AlarmKind.CORRECTION_LIMIT: Severity.WARNING,
    AlarmKind.LATE_PACKETS: Severity.ADVISORY,
    AlarmKind.MALFORMED_PACKETS: Severity.ADVISORY,
    AlarmKind.FIT_WORKER: Severity.WARNING,
    AlarmKind.UNATTENDED_LIMIT: Severity.CRITICAL,
    AlarmKind.LOG_FAILED: Severity.WARNING,
    AlarmKind.ROBOT_RESTART: Severity.WARNING,
    AlarmKind.ROBOT_CYCLE: Severity.WARNING,
    AlarmKind.ROBOT_POSE: Severity.WARNING,
    AlarmKind.FOREIGN_PACKETS: Severity.WARNING,
}
"""The severity of each alarm kind."""
