"""The cell's JSON datagrams (``docs/wire-formats.md``): ``pose`` and ``footswitch`` in.

Every teleweld message is one UTF-8 JSON object per UDP datagram, at most
:data:`MAX_DATAGRAM` bytes, with ``"v": 1`` and a ``"type"``. A receiver counts and drops a
datagram that is too large, not UTF-8, not a JSON object, of another version or type, or
missing a field, and never stops because of one: :func:`decode_pose` and
:func:`decode_footswitch` raise :class:`MessageError` with a machine-readable
:attr:`~MessageError.reason` (one of :data:`MESSAGE_REASONS`) for the counters.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence

__all__ = [
    "MAX_DATAGRAM",
    "MESSAGE_REASONS",
    "WIRE_VERSION",
    "MessageError",
    "decode_footswitch",
    "decode_pose",
    "encode_footswitch",
    "encode_pose",
]

MAX_DATAGRAM = 2048
"""Largest teleweld datagram, in bytes."""

WIRE_VERSION = 1
"""The ``"v"`` of every message."""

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

_MAX_SOURCE = 64
_POSE_TEMPLATE = '{"v":1,"type":"pose","seq":%d,"t":%.6f,"pose":[%.5f,%.5f,%.5f,%.5f,%.5f,%.5f]'
_MAX_SEQ = 2**63 - 1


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


def _object(data: bytes | bytearray | memoryview, kind: str) -> dict:
    if len(data) > MAX_DATAGRAM:
        raise MessageError("oversize", f"datagram is {len(data)} bytes, the limit is 2048")
    try:
        text = bytes(data).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise MessageError("encoding", f"not UTF-8 ({exc.reason} at byte {exc.start})") from None
    try:
        message = json.loads(text)
    except ValueError as exc:
        raise MessageError("json", f"not JSON ({exc})") from None
    except RecursionError:
        raise MessageError("json", "JSON nested too deeply") from None
    if not isinstance(message, dict):
        raise MessageError("not-object", f"JSON {type(message).__name__}, expected an object")
    version = message.get("v")
    if type(version) is not int or version != WIRE_VERSION:
        raise MessageError("version", f'"v" is {version!r}, expected 1')
    if message.get("type") != kind:
        raise MessageError("type", f'"type" is {message.get("type")!r}, expected {kind!r}')
    return message


def _seq(message: dict) -> int:
    seq = message.get("seq")
    if type(seq) is not int or not 0 <= seq <= _MAX_SEQ:
        raise MessageError("field", f'"seq" is {seq!r}, expected an integer >= 0')
    return seq


def _number(value: object) -> float:
    if type(value) not in (int, float):
        raise TypeError
    number = float(value)  # type: ignore[arg-type]
    if not math.isfinite(number):
        raise TypeError
    return number


def decode_pose(data: bytes | bytearray | memoryview) -> tuple[int, float, tuple[float, ...]]:
    """Read a ``pose`` datagram.

    Parameters
    ----------
    data : bytes
        The UDP payload, ``{"v": 1, "type": "pose", "seq": n, "t": s, "pose": [6 numbers]}``.

    Returns
    -------
    seq : int
        The frame number (increases by one per frame; gaps are dropped frames).
    t : float
        Capture time on the sender's clock, s.
    pose : tuple of 6 floats
        x, y, z (mm), a, b, c (deg) in the input-device frame.

    Raises
    ------
    MessageError
        If the datagram is to be dropped.
    """
    message = _object(data, "pose")
    seq = _seq(message)
    try:
        t = _number(message.get("t"))
    except TypeError:
        raise MessageError(
            "field", f'"t" is {message.get("t")!r}, expected a finite number'
        ) from None
    pose = message.get("pose")
    try:
        if type(pose) is not list or len(pose) != 6:
            raise TypeError
        values = tuple(_number(v) for v in pose)
    except TypeError:
        raise MessageError(
            "field", f'"pose" is {pose!r:.80}, expected 6 finite numbers x, y, z, a, b, c'
        ) from None
    source = message.get("source")
    if source is not None and type(source) is not str:
        raise MessageError("field", f'"source" is {source!r:.40}, expected a string')
    return seq, t, values


def decode_footswitch(data: bytes | bytearray | memoryview) -> tuple[str, int]:
    """Read a ``footswitch`` datagram.

    Parameters
    ----------
    data : bytes
        The UDP payload, ``{"v": 1, "type": "footswitch", "seq": n, "source": "gui"}``.

    Returns
    -------
    source : str
        Who pressed (at most 64 characters).
    seq : int
        The press number; a press is taken once per ``(source, seq)``.

    Raises
    ------
    MessageError
        If the datagram is to be dropped.
    """
    message = _object(data, "footswitch")
    seq = _seq(message)
    source = message.get("source")
    if type(source) is not str or not 0 < len(source) <= _MAX_SOURCE:
        raise MessageError(
            "field", f'"source" is {source!r:.80}, expected a string of 1 to 64 characters'
        )
    return source, seq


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

    Returns
    -------
    bytes
        The datagram.
    """
    values = [float(v) for v in pose]
    if len(values) != 6 or not all(math.isfinite(v) for v in values):
        raise ValueError(f"pose must be 6 finite numbers x, y, z, a, b, c, got {pose!r}")
    if not math.isfinite(t):
        raise ValueError(f"t must be finite, got {t!r}")
    if not (isinstance(seq, int) and seq >= 0):
        raise ValueError(f"seq must be an integer >= 0, got {seq!r}")
    text = _POSE_TEMPLATE % (seq, t, *values)
    if source is not None:
        text += ',"source":' + json.dumps(source)
    return (text + "}").encode()


def encode_footswitch(seq: int, source: str) -> bytes:
    """Format a ``footswitch`` datagram.

    Parameters
    ----------
    seq : int
        Press number (>= 0); repeat a datagram with the same ``seq`` to survive loss.
    source : str
        Who pressed (1 to 64 characters).

    Returns
    -------
    bytes
        The datagram.
    """
    if not (isinstance(seq, int) and seq >= 0):
        raise ValueError(f"seq must be an integer >= 0, got {seq!r}")
    if not (isinstance(source, str) and 0 < len(source) <= _MAX_SOURCE):
        raise ValueError(f"source must be a string of 1 to 64 characters, got {source!r}")
    return json.dumps({"v": 1, "type": "footswitch", "seq": seq, "source": source}).encode()
