"""The ``pose``, ``footswitch`` and ``telemetry`` messages: typed, encoded, decoded.

Decoders take any bytes and either return the message or raise
:class:`~teleweld.wire.MessageError` -- never anything else (a fuzz test holds them to it).
Encoders refuse what they could not encode as valid JSON.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from teleweld.wire._envelope import MessageError, envelope, finite_number, show
from teleweld.wire._kinds import CellPhase, ControlState

__all__ = [
    "FOOTSWITCH_ACTIONS",
    "MAX_SEQ",
    "MAX_SOURCE",
    "POSE_SOURCES",
    "FootswitchMessage",
    "PoseMessage",
    "decode_footswitch",
    "decode_pose",
    "decode_telemetry",
    "encode_footswitch",
    "encode_pose",
]

MAX_SOURCE = 64
"""Longest ``"source"`` string."""
MAX_SEQ = 2**63 - 1
"""Largest ``"seq"``."""
POSE_SOURCES = ("camera", "pen", "replay", "welder-sim")
"""The documented values of a pose's ``"source"`` (others are accepted and logged)."""

_POSE_TEMPLATE = '{"v":1,"type":"pose","seq":%d,"t":%.6f,"pose":[%.5f,%.5f,%.5f,%.5f,%.5f,%.5f]'
_STATES = frozenset(s.value for s in ControlState)
_PHASES = frozenset(p.value for p in CellPhase)
_TELEMETRY_FIELDS = ("cycle", "t", "state", "hand", "command", "margin_mm", "near_edge", "box")


@dataclass(frozen=True, slots=True)
class PoseMessage:
    """One ``pose`` datagram.

    Attributes
    ----------
    seq : int
        Frame number (+1 per frame; gaps are dropped frames).
    t : float
        Capture time on the sender's clock (s).
    pose : tuple of 6 floats
        x, y, z (mm), a, b, c (deg) in the input-device frame.
    source : str or None
        Who sent it (``camera``, ``pen``, ``replay``, ``welder-sim``).
    """

    seq: int
    t: float
    pose: tuple[float, ...]
    source: str | None = None


@dataclass(frozen=True, slots=True)
class FootswitchMessage:
    """One ``footswitch`` datagram: a press or a hold request, once per ``(source, seq)``."""

    seq: int
    source: str
    action: str = "press"
    """``"press"`` or ``"hold"`` (:data:`FOOTSWITCH_ACTIONS`)."""


def _seq(message: dict[str, Any]) -> int:
    seq = message.get("seq")
    if type(seq) is not int or not 0 <= seq <= MAX_SEQ:
        raise MessageError("field", f'"seq" is {show(seq)}, expected an integer >= 0')
    return seq


def _six(value: Any, name: str) -> tuple[float, ...]:
    if type(value) is not list or len(value) != 6:
        raise MessageError("field", f'"{name}" is {show(value)}, expected 6 finite numbers')
    return tuple(finite_number(v, name) for v in value)


def _source(value: Any, *, required: bool) -> str | None:
    if value is None and not required:
        return None
    if type(value) is not str or not 0 < len(value) <= MAX_SOURCE:
        raise MessageError(
            "field", f'"source" is {show(value)}, expected a string of 1 to {MAX_SOURCE} characters'
        )
    return value


def decode_pose(data: bytes | bytearray | memoryview) -> PoseMessage:
    """Read a ``pose`` datagram, ``{"v":1,"type":"pose","seq":n,"t":s,"pose":[6]}``.

    Raises
    ------
    MessageError
        If the datagram is to be dropped (and for no other reason, whatever ``data`` is).
    """
    message = envelope(data, "pose")
    seq = _seq(message)
    t = finite_number(message.get("t"), "t")
    pose = _six(message.get("pose"), "pose")
    return PoseMessage(seq, t, pose, _source(message.get("source"), required=False))


def decode_footswitch(data: bytes | bytearray | memoryview) -> FootswitchMessage:
    """Read a ``footswitch`` datagram, ``{"v":1,"type":"footswitch","seq":n,"source":s}``.

    Raises
    ------
    MessageError
        If the datagram is to be dropped (and for no other reason).
    """
    message = envelope(data, "footswitch")
    seq = _seq(message)
    action = message.get("action", "press")
    if type(action) is not str or action not in FOOTSWITCH_ACTIONS:
        raise MessageError(
            "field", f'"action" is {show(action)}, expected one of {", ".join(FOOTSWITCH_ACTIONS)}'
        )
    source = _source(message.get("source"), required=True)
    return FootswitchMessage(seq, source, action)  # type: ignore[arg-type]


def _objects(value: Any, name: str) -> list[dict[str, Any]]:
    if type(value) is not list or not all(type(e) is dict for e in value):
        raise MessageError("field", f'"{name}" must be a list of objects')
    for item in value:
        if type(item.get("kind")) is not str or type(item.get("message", "")) is not str:
            raise MessageError("field", f'each of "{name}" needs a string "kind" and "message"')
        if "t" in item:
            item["t"] = finite_number(item["t"], f"{name}[].t")
    return value


def _box(value: Any) -> dict[str, Any]:
    if type(value) is not dict:
        raise MessageError("field", '"box" must be an object with center and size')
    center, size = value.get("center"), value.get("size")
    for name, axes in (("center", center), ("size", size)):
        if type(axes) is not list or len(axes) != 3:
            raise MessageError("field", f'"box.{name}" must be 3 finite numbers')
        value[name] = [finite_number(v, f"box.{name}") for v in axes]
    if "warning_margin_mm" in value:
        value["warning_margin_mm"] = finite_number(
            value["warning_margin_mm"], "box.warning_margin_mm"
        )
    return value


def decode_telemetry(data: bytes | bytearray | memoryview) -> dict[str, Any]:
    """Check one ``telemetry`` datagram against its contract and return the message.

    Returns
    -------
    dict
        The message with ``t``, ``margin_mm`` as float, ``hand`` / ``command`` as lists of
        6 floats (``hand`` may be None), ``near_edge`` a bool, ``phase`` present
        (``"running"`` when the sender omits it), ``events`` / ``alarms`` lists of objects
        (empty when absent) and ``link`` an object.

    Raises
    ------
    MessageError
        If the datagram is to be dropped (and for no other reason).
    """
    message = envelope(data, "telemetry")
    missing = [key for key in _TELEMETRY_FIELDS if key not in message]
    if missing:
        raise MessageError("field", f"telemetry misses {', '.join(missing)}")
    cycle = message["cycle"]
    if type(cycle) is not int or cycle < 0:
        raise MessageError("field", f'"cycle" is {show(cycle)}, expected an integer >= 0')
    state = message["state"]
    if type(state) is not str or state not in _STATES:
        raise MessageError("field", f'"state" is {show(state)}, not a ControlState')
    phase = message.setdefault("phase", CellPhase.RUNNING.value)
    if type(phase) is not str or phase not in _PHASES:
        raise MessageError("field", f'"phase" is {show(phase)}, not a CellPhase')
    message["t"] = finite_number(message["t"], "t")
    hand = message["hand"]
    message["hand"] = None if hand is None else list(_six(hand, "hand"))
    message["command"] = list(_six(message["command"], "command"))
    if message["margin_mm"] is not None:
        message["margin_mm"] = finite_number(message["margin_mm"], "margin_mm")
    if type(message["near_edge"]) is not bool:
        raise MessageError("field", f'"near_edge" is {show(message["near_edge"])}, expected a bool')
    message["box"] = _box(message["box"])
    message["events"] = _objects(message.get("events", []), "events")
    message["alarms"] = _objects(message.get("alarms", []), "alarms")
    link = message.get("link", {})
    if type(link) is not dict:
        raise MessageError("field", '"link" must be an object')
    message["link"] = link
    return message


def encode_pose(
    seq: int, t: float, pose: Sequence[float], source: str | None = "welder-sim"
) -> bytes:
    """Format a ``pose`` datagram.

    Parameters
    ----------
    seq : int
        Frame number (>= 0).
    t : float
        Capture time on the sender's clock (s, finite).
    pose : sequence of 6 floats
        x, y, z (mm), a, b, c (deg), finite.
    source : str or None
        The optional ``"source"`` field.

    Raises
    ------
    ValueError
        If an argument could not be sent as a valid datagram.
    """
    values = [float(v) for v in pose]
    if len(values) != 6 or not all(math.isfinite(v) for v in values):
        raise ValueError(f"pose must be 6 finite numbers x, y, z, a, b, c, got {pose!r}")
    if not math.isfinite(t):
        raise ValueError(f"t must be finite, got {t!r}")
    if not (type(seq) is int and 0 <= seq <= MAX_SEQ):
        raise ValueError(f"seq must be an integer >= 0, got {seq!r}")
    text = _POSE_TEMPLATE % (seq, t, *values)
    if source is not None:
        if not (isinstance(source, str) and 0 < len(source) <= MAX_SOURCE):
            raise ValueError(f"source must be a string of 1 to 64 characters, got {source!r}")
        text += ',"source":' + json.dumps(source)
    return (text + "}").encode()


FOOTSWITCH_ACTIONS = ("press", "hold")
"""What a ``footswitch`` datagram asks for: a press, or a hold (standstill until a press)."""


def encode_footswitch(seq: int, source: str, action: str = "press") -> bytes:
    """Format a ``footswitch`` datagram (repeat it with the same ``seq`` to survive loss).

    Raises
    ------
    ValueError
        If ``seq`` is not an integer >= 0 or ``source`` not 1 to 64 characters.
    """
    if not (type(seq) is int and 0 <= seq <= MAX_SEQ):
        raise ValueError(f"seq must be an integer >= 0, got {seq!r}")
    if not (isinstance(source, str) and 0 < len(source) <= MAX_SOURCE):
        raise ValueError(f"source must be a string of 1 to 64 characters, got {source!r}")
    if action not in FOOTSWITCH_ACTIONS:
        raise ValueError(f"action must be one of {', '.join(FOOTSWITCH_ACTIONS)}, got {action!r}")
    message: dict[str, Any] = {"v": 1, "type": "footswitch", "seq": seq, "source": source}
    if action != "press":
        message["action"] = action
    return json.dumps(message).encode()
