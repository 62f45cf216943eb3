"""The cell's wire: every message between its processes, in one place.

Service, GUI server, pose simulator and any bridge import their messages from here, and
nothing here imports numpy, FastAPI or matplotlib (``docs/wire-formats.md`` is the text).

* :mod:`~teleweld.wire._envelope` -- version, size limit, default ports, the envelope every
  datagram passes, drop reasons and :class:`MessageError`.
* :mod:`~teleweld.wire._messages` -- ``pose`` and ``footswitch`` as typed messages, and the
  ``telemetry`` check; encoders and decoders (decoders raise only :class:`MessageError`).
* :mod:`~teleweld.wire._sealed` -- sealing ``pose`` / ``footswitch`` with the cell's key, and
  :class:`InputGate`, a port's admission (MAC, parse, replay, rate; only
  :class:`InputRefusedError` escapes).
* :mod:`~teleweld.wire._telemetry` -- the per-cycle ``telemetry`` encoder.
* :mod:`~teleweld.wire._kinds` -- the closed enums of states, phases, events, alarms and
  severities.
"""

from teleweld.wire._envelope import (
    DEFAULT_FOOTSWITCH_PORT,
    DEFAULT_POSE_PORT,
    DEFAULT_RSI_PORT,
    DEFAULT_TELEMETRY_PORT,
    MAX_DATAGRAM,
    MESSAGE_REASONS,
    WIRE_VERSION,
    DropCounter,
    MessageError,
    envelope,
)
from teleweld.wire._kinds import (
    ALARM_SEVERITY,
    AlarmKind,
    CellPhase,
    ControlState,
    EventKind,
    Severity,
)
from teleweld.wire._messages import (
    FOOTSWITCH_ACTIONS,
    MAX_SEQ,
    MAX_SOURCE,
    POSE_SOURCES,
    FootswitchMessage,
    PoseMessage,
    decode_footswitch,
    decode_pose,
    decode_telemetry,
    encode_footswitch,
    encode_pose,
)
from teleweld.wire._sealed import (
    AUTH_REASONS,
    INPUT_REASONS,
    InputGate,
    InputRefusedError,
    seal_footswitch,
    seal_pose,
)
from teleweld.wire._telemetry import BoxLike, TelemetryEncoder, jsonable

__all__ = [
    "ALARM_SEVERITY",
    "AUTH_REASONS",
    "DEFAULT_FOOTSWITCH_PORT",
    "DEFAULT_POSE_PORT",
    "DEFAULT_RSI_PORT",
    "DEFAULT_TELEMETRY_PORT",
    "FOOTSWITCH_ACTIONS",
    "INPUT_REASONS",
    "MAX_DATAGRAM",
    "MAX_SEQ",
    "MAX_SOURCE",
    "MESSAGE_REASONS",
    "POSE_SOURCES",
    "WIRE_VERSION",
    "AlarmKind",
    "BoxLike",
    "CellPhase",
    "ControlState",
    "DropCounter",
    "EventKind",
    "FootswitchMessage",
    "InputGate",
    "InputRefusedError",
    "MessageError",
    "PoseMessage",
    "Severity",
    "TelemetryEncoder",
    "decode_footswitch",
    "decode_pose",
    "decode_telemetry",
    "encode_footswitch",
    "encode_pose",
    "envelope",
    "jsonable",
    "seal_footswitch",
    "seal_pose",
]
