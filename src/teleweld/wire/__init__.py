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
* :mod:`~teleweld.wire._pagechannel` -- the operator page's own channel to the service, a
  Unix datagram socket only the service's user reaches (the kernel names each sender).
* :mod:`~teleweld.wire._telemetry` -- the per-cycle ``telemetry`` encoder.
* :mod:`~teleweld.wire._kinds` -- the closed enums of states, phases, events, alarms and
  severities.
* :mod:`~teleweld.wire._camview` -- the camera view: decimated JPEG frames of the tracker's
  camera with the marker outline, for the operator page.
"""

from teleweld.wire._camview import (
    MAX_VIEW_DATAGRAM,
    VIEW_DROP_REASONS,
    VIEW_STATUSES,
    VIEW_TOKEN_BYTES,
    CameraView,
    ViewError,
    decode_view,
    encode_view,
)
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
from teleweld.wire._pagechannel import (
    PAGE_CHANNEL_OFF,
    PageChannelError,
    PageSender,
    bind_page_socket,
    page_socket_path,
    receive_page,
    remove_page_socket,
)
from teleweld.wire._sealed import (
    AUTH_REASONS,
    INPUT_REASONS,
    InputGate,
    InputRefusedError,
    open_telemetry,
    seal_footswitch,
    seal_pose,
    seal_telemetry,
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
    "MAX_VIEW_DATAGRAM",
    "MESSAGE_REASONS",
    "PAGE_CHANNEL_OFF",
    "POSE_SOURCES",
    "VIEW_DROP_REASONS",
    "VIEW_STATUSES",
    "VIEW_TOKEN_BYTES",
    "WIRE_VERSION",
    "AlarmKind",
    "BoxLike",
    "CameraView",
    "CellPhase",
    "ControlState",
    "DropCounter",
    "EventKind",
    "FootswitchMessage",
    "InputGate",
    "InputRefusedError",
    "MessageError",
    "PageChannelError",
    "PageSender",
    "PoseMessage",
    "Severity",
    "TelemetryEncoder",
    "ViewError",
    "bind_page_socket",
    "decode_footswitch",
    "decode_pose",
    "decode_telemetry",
    "decode_view",
    "encode_footswitch",
    "encode_pose",
    "encode_view",
    "envelope",
    "jsonable",
    "open_telemetry",
    "page_socket_path",
    "receive_page",
    "remove_page_socket",
    "seal_footswitch",
    "seal_pose",
    "seal_telemetry",
]
