"""What every teleweld datagram shares: version, size limit, envelope checks, drop reasons.

Every message is one UTF-8 JSON object per UDP datagram, at most :data:`MAX_DATAGRAM` bytes,
with ``"v": 1`` and a ``"type"``. A receiver counts and drops a datagram that breaks the
contract and never stops because of one: every decoder raises :class:`MessageError` -- and
nothing else, whatever the bytes -- with a machine-readable :attr:`~MessageError.reason`,
one of :data:`MESSAGE_REASONS`.
"""

from __future__ import annotations

import json
import math
import reprlib
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "DEFAULT_FOOTSWITCH_PORT",
    "DEFAULT_POSE_PORT",
    "DEFAULT_RSI_PORT",
    "DEFAULT_TELEMETRY_PORT",
    "MAX_DATAGRAM",
    "MESSAGE_REASONS",
    "WIRE_VERSION",
    "DropCounter",
    "MessageError",
    "envelope",
    "finite_number",
    "show",
]

WIRE_VERSION = 1
"""The ``"v"`` of every message."""
MAX_DATAGRAM = 2048
"""Largest teleweld datagram, in bytes."""
DEFAULT_RSI_PORT = 49152
DEFAULT_POSE_PORT = 49153
DEFAULT_FOOTSWITCH_PORT = 49154
DEFAULT_TELEMETRY_PORT = 49155

MESSAGE_REASONS: tuple[str, ...] = (
    "oversize",
    "encoding",
    "json",
    "not-object",
    "version",
    "type",
    "field",
)
"""Why a datagram was dropped: too large, not UTF-8, not JSON, not an object, another
``v``, another ``type``, or a field missing or of the wrong kind."""

_REPR = reprlib.Repr()
_REPR.maxstring = 40
_REPR.maxother = 40
_REPR.maxlevel = 2


class MessageError(ValueError):
    """A datagram that was dropped, with a machine-readable reason.

    Attributes
    ----------
    reason : str
        One of :data:`MESSAGE_REASONS`.
    """

    def __init__(self, reason: str, message: str):
        self.reason = reason
        super().__init__(f"{reason}: {message}")


@dataclass
class DropCounter:
    """How many datagrams a receiver accepted, and how many it dropped for which reason."""

    accepted: int = 0
    dropped: Counter = field(default_factory=Counter)

    def as_dict(self) -> dict[str, Any]:
        """The counts as plain JSON-ready values."""
        return {"accepted": self.accepted, "dropped": dict(self.dropped)}


def show(value: object) -> str:
    """A short, always-safe text of a hostile value for an error message."""
    try:
        return _REPR.repr(value)
    except Exception:  # e.g. an integer too long to print
        return f"<{type(value).__name__}>"


def finite_number(value: Any, name: str) -> float:
    """``value`` as a float if it is a finite JSON number (not a bool), else MessageError."""
    if type(value) is int or type(value) is float:
        try:
            number = float(value)
        except OverflowError:  # an integer beyond the double range
            number = math.inf
        if math.isfinite(number):
            return number
    raise MessageError("field", f'"{name}" is {show(value)}, expected a finite number')


def envelope(data: object, kind: str) -> dict[str, Any]:
    """The checks every datagram passes: size, UTF-8, a JSON object, version and type.

    Parameters
    ----------
    data : bytes
        The UDP payload as received.
    kind : str
        The expected ``"type"``.

    Returns
    -------
    dict
        The message.

    Raises
    ------
    MessageError
        With reason ``oversize``, ``encoding``, ``json``, ``not-object``, ``version`` or
        ``type``.
    """
    if not isinstance(data, bytes | bytearray | memoryview):
        raise MessageError("encoding", f"a datagram is bytes, got {type(data).__name__}")
    if len(data) > MAX_DATAGRAM:
        raise MessageError(
            "oversize", f"datagram is {len(data)} bytes, the limit is {MAX_DATAGRAM}"
        )
    try:
        text = bytes(data).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise MessageError("encoding", f"not UTF-8 ({exc.reason} at byte {exc.start})") from None
    try:
        message = json.loads(text)
    except ValueError as exc:  # JSONDecodeError, and integers longer than Python prints
        raise MessageError("json", f"not JSON ({exc})") from None
    except RecursionError:
        raise MessageError("json", "JSON nested too deeply") from None
    if not isinstance(message, dict):
        raise MessageError("not-object", f"JSON {type(message).__name__}, expected an object")
    version = message.get("v")
    if type(version) is not int or version != WIRE_VERSION:
        raise MessageError("version", f'"v" is {show(version)}, expected {WIRE_VERSION}')
    if message.get("type") != kind:
        raise MessageError("type", f'"type" is {show(message.get("type"))}, expected {kind!r}')
    return message
