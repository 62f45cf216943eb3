"""The cell's UDP messages as the GUI server sees them (docs/wire-formats.md).

The GUI server receives ``telemetry`` and sends ``footswitch`` and ``pose``. Every message
is one UTF-8 JSON object per datagram, at most 2048 bytes, with ``"v": 1`` and a ``"type"``.
A datagram that breaks the contract is counted and dropped, never fatal: see
:class:`DropCounter` and :func:`parse_telemetry`.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from teleweld.service import _messages as service_messages

__all__ = [
    "DEFAULT_FOOTSWITCH_PORT",
    "DEFAULT_POSE_PORT",
    "DEFAULT_TELEMETRY_PORT",
    "MAX_DATAGRAM",
    "STATES",
    "WIRE_VERSION",
    "DropCounter",
    "TelemetryError",
    "encode_footswitch",
    "encode_pose",
    "parse_pose",
    "parse_telemetry",
]

WIRE_VERSION = 1
"""The ``"v"`` field of every message."""
MAX_DATAGRAM = 2048
"""Largest datagram (bytes) a receiver accepts."""
DEFAULT_POSE_PORT = 49153
DEFAULT_FOOTSWITCH_PORT = 49154
DEFAULT_TELEMETRY_PORT = 49155
STATES = ("tracking", "extrapolating", "resuming")
"""The controller states a telemetry message may report."""

_REQUIRED = ("cycle", "t", "state", "hand", "command", "margin_mm", "near_edge", "box", "link")


class TelemetryError(ValueError):
    """A datagram that is not a valid ``telemetry`` message; ``reason`` names the rule."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


@dataclass
class DropCounter:
    """How many datagrams were accepted, and how many were dropped for which reason."""

    accepted: int = 0
    dropped: Counter = field(default_factory=Counter)

    def as_dict(self) -> dict[str, Any]:
        """The counts as plain JSON-ready values."""
        return {"accepted": self.accepted, "dropped": dict(self.dropped)}


def _pose6(value: Any, name: str, *, nullable: bool) -> list[float] | None:
    if value is None and nullable:
        return None
    if (
        not isinstance(value, list)
        or len(value) != 6
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        or not all(math.isfinite(v) for v in value)
    ):
        raise TelemetryError("bad-field", f"{name} must be a list of 6 finite numbers")
    return [float(v) for v in value]


def _number(value: Any, name: str) -> float:
    if not isinstance(value, int | float) or isinstance(value, bool) or not math.isfinite(value):
        raise TelemetryError("bad-field", f"{name} must be a finite number, got {value!r}")
    return float(value)


def _envelope(data: bytes, kind: str, required: Sequence[str]) -> dict[str, Any]:
    """The checks every datagram passes: size, UTF-8, a JSON object, version, type, fields."""
    if len(data) > MAX_DATAGRAM:
        raise TelemetryError("too-large", f"datagram of {len(data)} bytes > {MAX_DATAGRAM}")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise TelemetryError("not-utf8", f"datagram is not UTF-8: {exc}") from None
    try:
        message = json.loads(text)
    except json.JSONDecodeError as exc:
        raise TelemetryError("not-json", f"datagram is not JSON: {exc}") from None
    if not isinstance(message, dict):
        raise TelemetryError("not-object", "datagram is not a JSON object")
    if message.get("v") != WIRE_VERSION:
        raise TelemetryError("version", f"version {message.get('v')!r}, expected {WIRE_VERSION}")
    if message.get("type") != kind:
        raise TelemetryError("type", f"type {message.get('type')!r}, expected {kind!r}")
    missing = [key for key in required if key not in message]
    if missing:
        raise TelemetryError("missing-field", f"{kind} misses {', '.join(missing)}")
    return message


def parse_telemetry(data: bytes) -> dict[str, Any]:
    """Check one datagram against the ``telemetry`` contract and return the message.

    Parameters
    ----------
    data : bytes
        The datagram as received.

    Returns
    -------
    dict
        The message with ``t``, ``margin_mm`` as float, ``hand`` / ``command`` as lists of
        6 floats, and ``events`` / ``alarms`` present (empty lists when absent).

    Raises
    ------
    TelemetryError
        With ``reason`` one of ``too-large``, ``not-utf8``, ``not-json``, ``not-object``,
        ``version``, ``type``, ``missing-field``, ``bad-field``.
    """
    message = _envelope(data, "telemetry", _REQUIRED)
    if message["state"] not in STATES:
        raise TelemetryError("bad-field", f"state {message['state']!r} not in {STATES}")
    message["t"] = _number(message["t"], "t")
    message["hand"] = _pose6(message["hand"], "hand", nullable=True)
    message["command"] = _pose6(message["command"], "command", nullable=False)
    if message["margin_mm"] is not None:
        message["margin_mm"] = _number(message["margin_mm"], "margin_mm")
    box = message["box"]
    if not isinstance(box, dict) or not all(k in box for k in ("center", "size")):
        raise TelemetryError("bad-field", "box must be an object with center and size")
    for key in ("events", "alarms"):
        value = message.get(key, [])
        if not isinstance(value, list) or not all(isinstance(e, dict) for e in value):
            raise TelemetryError("bad-field", f"{key} must be a list of objects")
        message[key] = value
    if not isinstance(message["link"], dict):
        raise TelemetryError("bad-field", "link must be an object")
    message["near_edge"] = bool(message["near_edge"])
    return message


def _encode(message: dict[str, Any]) -> bytes:
    data = json.dumps(message, separators=(",", ":"), allow_nan=False).encode("utf-8")
    if len(data) > MAX_DATAGRAM:
        raise ValueError(f"message of {len(data)} bytes exceeds the {MAX_DATAGRAM}-byte datagram")
    return data


def encode_footswitch(seq: int, source: str = "gui") -> bytes:
    """One ``footswitch`` datagram (the service's own encoder, with the GUI as source).

    Parameters
    ----------
    seq : int
        Press number of this sender (a repeated datagram keeps its seq), >= 0.
    source : str
        Who pressed (1 to 64 characters).
    """
    return service_messages.encode_footswitch(seq, source)


def encode_pose(seq: int, t: float, pose: list[float], source: str = "pen") -> bytes:
    """One ``pose`` datagram (the service's own encoder, with the pen as source).

    Parameters
    ----------
    seq : int
        Frame number, +1 per frame, >= 0.
    t : float
        Capture time on the sender's monotonic clock (s).
    pose : list of 6 floats
        x, y, z (mm) and a, b, c (deg) in the input-device frame, all finite.
    source : str
        ``camera``, ``pen``, ``replay`` or ``welder-sim``.
    """
    return service_messages.encode_pose(seq, t, pose, source)


def parse_pose(data: bytes) -> dict[str, Any]:
    """Check one datagram against the ``pose`` contract and return the message.

    Parameters
    ----------
    data : bytes
        The datagram as received.

    Returns
    -------
    dict
        With ``seq`` (int), ``t`` (float), ``pose`` (6 floats) and ``source`` (str or None).

    Raises
    ------
    TelemetryError
        With ``reason`` as in :func:`parse_telemetry`.
    """
    message = _envelope(data, "pose", ("seq", "t", "pose"))
    seq = message["seq"]
    if isinstance(seq, bool) or not isinstance(seq, int):
        raise TelemetryError("bad-field", f"seq must be an integer, got {seq!r}")
    source = message.get("source")
    return {
        "seq": seq,
        "t": _number(message["t"], "t"),
        "pose": _pose6(message["pose"], "pose", nullable=False),
        "source": source if isinstance(source, str) else None,
    }
