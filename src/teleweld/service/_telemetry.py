"""The ``telemetry`` datagram (service → GUI server), cheap enough for every 4 ms cycle.

The fixed part of the message is one %-format template prepared at start-up (the box never
changes, so it is formatted once); events and alarms are encoded with :mod:`json` only in
the cycle they happen. A datagram never exceeds :data:`~teleweld.service.MAX_DATAGRAM`
bytes: events and alarms that do not fit wait for the next cycle (none is lost), and one
that cannot fit even alone is sent with its ``details`` replaced by
``{"truncated": true}``.

:class:`TelemetrySender` sends from a non-blocking socket: a full buffer or an unreachable
GUI drops the datagram and counts it; the cycle never waits.
"""

from __future__ import annotations

import json
import math
import socket
from collections import deque
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from teleweld.control import InputBox
from teleweld.service._messages import MAX_DATAGRAM

__all__ = ["TelemetryEncoder", "TelemetrySender", "jsonable"]

_SIX = "[%.4f,%.4f,%.4f,%.4f,%.4f,%.4f]"
_FIXED_RESERVE = 1000  # bytes kept for the fixed part (it is about 450 with large numbers)
_MAX_MESSAGE = 300


def jsonable(value: Any) -> Any:
    """``value`` with numpy types made plain and non-finite floats made ``None`` (JSON null)."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [jsonable(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, bool | int | float | str) or value is None:
        return value
    return str(value)


def _event_json(t: float, kind: str, message: str, details: Mapping[str, Any] | None) -> str:
    item: dict[str, Any] = {"t": round(float(t), 4), "kind": kind, "message": message}
    if details is not None:
        item["details"] = jsonable(details)
    return json.dumps(item, separators=(",", ":"), ensure_ascii=False, allow_nan=False)


class TelemetryEncoder:
    """Formats one ``telemetry`` datagram per cycle (docs/wire-formats.md).

    Parameters
    ----------
    box : InputBox
        The input box, sent in every datagram.
    limit : int
        Largest datagram in bytes.
    """

    def __init__(self, box: InputBox, *, limit: int = MAX_DATAGRAM) -> None:
        box_json = json.dumps(
            {
                "center": [float(v) for v in box.center],
                "size": [float(v) for v in box.size],
                "warning_margin_mm": float(box.warning_margin_mm),
            },
            separators=(",", ":"),
        ).replace("%", "%%")
        self._head = (
            '{"v":1,"type":"telemetry","cycle":%d,"t":%.4f,"state":"%s","hand":%s,'
            '"command":' + _SIX + ',"margin_mm":%s,"near_edge":%s,"box":' + box_json + ","
        )
        self._tail = '"link":{"packets":%d,"late":%d,"malformed":%d,"watchdog":%s}}'
        self.limit = limit
        self._max_item = limit - _FIXED_RESERVE
        self._events: deque[str] = deque()
        self._alarms: deque[str] = deque()
        self.truncated = 0
        """Events or alarms whose details had to be dropped to fit a datagram."""

    @property
    def pending(self) -> int:
        """Events and alarms waiting for room in a datagram."""
        return len(self._events) + len(self._alarms)

    def add_event(
        self, t: float, kind: str, message: str, details: Mapping[str, Any] | None = None
    ) -> None:
        """Queue an event (``state``, ``refused``, ``fit``, ...) for the next datagram."""
        text = _event_json(t, kind, message, details if details is not None else {})
        self._events.append(self._fit(text))

    def add_alarm(self, t: float, kind: str, message: str) -> None:
        """Queue an alarm for the next datagram."""
        self._alarms.append(self._fit(_event_json(t, kind, message, None)))

    def encode(
        self,
        cycle: int,
        t: float,
        state: str,
        hand: Sequence[float] | None,
        command: Sequence[float],
        margin_mm: float | None,
        near_edge: bool,
        packets: int,
        late: int,
        malformed: int,
        watchdog: bool,
    ) -> bytes:
        """One datagram; takes as many queued events and alarms as fit."""
        hand_text = "null" if hand is None else _SIX % tuple(hand)
        margin = "null" if margin_mm is None else f"{margin_mm:.3f}"
        head = self._head % (
            cycle,
            t,
            state,
            hand_text,
            *command,
            margin,
            "true" if near_edge else "false",
        )
        tail = self._tail % (packets, late, malformed, "true" if watchdog else "false")
        if not self._events and not self._alarms:
            return (head + '"events":[],"alarms":[],' + tail).encode()
        room = self.limit - len(head) - len(tail) - len('"events":[],"alarms":[],')
        events = self._take(self._events, room)
        room -= sum(len(e) + 1 for e in events)
        alarms = self._take(self._alarms, room)
        text = (
            head + '"events":[' + ",".join(events) + '],"alarms":[' + ",".join(alarms) + "]," + tail
        )
        data = text.encode()
        while len(data) > self.limit:  # multi-byte characters: fall back to fewer items
            if events:
                self._events.appendleft(events.pop())
            elif alarms:
                self._alarms.appendleft(alarms.pop())
            else:  # pragma: no cover - the fixed part alone always fits
                break
            data = (
                head
                + '"events":['
                + ",".join(events)
                + '],"alarms":['
                + ",".join(alarms)
                + "],"
                + tail
            ).encode()
        return data

    def _take(self, queue: deque[str], room: int) -> list[str]:
        taken: list[str] = []
        while queue and len(queue[0]) + 1 <= room:
            item = queue.popleft()
            taken.append(item)
            room -= len(item) + 1
        return taken

    def _fit(self, text: str) -> str:
        """An item short enough to fit a datagram beside the fixed part (details dropped)."""
        if len(text.encode()) <= self._max_item:
            return text
        self.truncated += 1
        item = json.loads(text)
        if "details" in item:
            item["details"] = {"truncated": True}
        item["message"] = item["message"][:_MAX_MESSAGE]
        return json.dumps(item, separators=(",", ":"))


class TelemetrySender:
    """Sends datagrams without ever blocking; counts what it could not send.

    Parameters
    ----------
    host, port : str, int
        The GUI server's address.
    """

    def __init__(self, host: str, port: int) -> None:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)
        family, _, _, _, address = infos[0]
        self.address = address
        self._sock = socket.socket(family, socket.SOCK_DGRAM)
        self._sock.setblocking(False)
        self.sent = 0
        """Datagrams handed to the kernel."""
        self.dropped = 0
        """Datagrams dropped (full buffer, nobody listening, any other socket error)."""

    def send(self, data: bytes) -> bool:
        """Send one datagram; False (and counted) if it was dropped."""
        try:
            self._sock.sendto(data, self.address)
        except OSError:  # BlockingIOError, ConnectionRefusedError, ...
            self.dropped += 1
            return False
        self.sent += 1
        return True

    def close(self) -> None:
        """Release the socket."""
        self._sock.close()
