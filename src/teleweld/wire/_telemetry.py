"""The ``telemetry`` datagram (service → GUI server), cheap enough for every 4 ms cycle.

The fixed part of the message is one %-format template prepared at start-up (the box never
changes, so it is formatted once); events and alarms are encoded with :mod:`json` only in
the cycle they happen. A datagram never exceeds :data:`~teleweld.wire.MAX_DATAGRAM` bytes:
events and alarms that do not fit wait for the next cycle (none is lost), and one that
cannot fit even alone is sent with its ``details`` replaced by ``{"truncated": true}``.
The output is always strict JSON: a non-finite hand or margin is sent as ``null``, a
non-finite command or time is refused (``ValueError``) -- the controller never makes one.
"""

from __future__ import annotations

import json
import math
from collections import deque
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

from teleweld.wire._envelope import MAX_DATAGRAM

__all__ = ["BoxLike", "TelemetryEncoder", "jsonable"]

_SIX = "[%.4f,%.4f,%.4f,%.4f,%.4f,%.4f]"
_FIXED_RESERVE = 1000  # bytes kept for the fixed part (it is about 450 with large numbers)
_MAX_MESSAGE = 300
_LARGEST = 1e12  # larger numbers would not fit the fixed part's reserve


class BoxLike(Protocol):
    """What the encoder reads of the input box (``teleweld.control.InputBox`` has it)."""

    center: Sequence[float]
    size: Sequence[float]
    warning_margin_mm: float


def jsonable(value: Any) -> Any:
    """``value`` with numpy types made plain and non-finite floats made ``None`` (JSON null)."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple) or hasattr(value, "tolist"):
        items = value.tolist() if hasattr(value, "tolist") else value
        if not isinstance(items, list):  # a numpy scalar
            return jsonable(items)
        return [jsonable(v) for v in items]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, bool | int | float | str) or value is None:
        return value
    return str(value)


def _item_json(item: Mapping[str, Any]) -> str:
    return json.dumps(jsonable(item), separators=(",", ":"), ensure_ascii=False, allow_nan=False)


def _finite_six(values: Sequence[float] | None) -> bool:
    if values is None or len(values) != 6:
        return False
    return all(math.isfinite(v) and abs(v) < _LARGEST for v in values)


def _counters_json(counters: Mapping[str, int]) -> str:
    """Counters as a JSON object: string names, integer values (bools and floats refused)."""
    for name, value in counters.items():
        if type(name) is not str or type(value) is not int:
            raise ValueError(f"telemetry counters are names and integers, got {name!r}: {value!r}")
    return json.dumps(counters, separators=(",", ":"), sort_keys=True)


class TelemetryEncoder:
    """Formats one ``telemetry`` datagram per cycle (docs/wire-formats.md).

    Parameters
    ----------
    box : BoxLike
        The input box, sent in every datagram.
    limit : int
        Largest datagram in bytes.
    """

    def __init__(self, box: BoxLike, *, limit: int = MAX_DATAGRAM) -> None:
        box_json = json.dumps(
            {
                "center": [float(v) for v in box.center],
                "size": [float(v) for v in box.size],
                "warning_margin_mm": float(box.warning_margin_mm),
            },
            separators=(",", ":"),
            allow_nan=False,
        ).replace("%", "%%")
        self._head = (
            '{"v":1,"type":"telemetry","cycle":%d,"t":%.4f,"state":"%s","phase":"%s",'
            '"hand":%s,"command":' + _SIX + ',"margin_mm":%s,"near_edge":%s,"box":' + box_json + ","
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
        """Queue an event (a :class:`~teleweld.wire.EventKind` value) for the next datagram."""
        item = {"t": round(float(t), 4), "kind": str(kind), "message": message}
        item["details"] = details if details is not None else {}
        self._events.append(self._fit(_item_json(item)))

    def add_alarm(
        self,
        t: float,
        kind: str,
        message: str,
        *,
        severity: str = "warning",
        active: bool = True,
        count: int = 1,
    ) -> None:
        """Queue an alarm record (raised or cleared condition) for the next datagram."""
        item = {
            "t": round(float(t), 4),
            "kind": str(kind),
            "severity": str(severity),
            "active": bool(active),
            "count": int(count),
            "message": message,
        }
        self._alarms.append(self._fit(_item_json(item)))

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
        phase: str = "running",
        inputs: Mapping[str, int] | None = None,
    ) -> bytes:
        """One datagram; takes as many queued events and alarms as fit.

        ``inputs``, when given, becomes ``link.inputs``: the input sockets' and the filter's
        counters (names to integers; anything else is refused).

        Raises
        ------
        ValueError
            If ``t`` or ``command`` is not finite (a hand or margin that is not finite is
            sent as ``null``).
        """
        if not (_finite_six(command) and math.isfinite(t)):
            raise ValueError(f"telemetry needs a finite t and command, got {t!r}, {command!r}")
        hand_text = _SIX % tuple(hand) if _finite_six(hand) else "null"  # type: ignore[arg-type]
        finite_margin = margin_mm is not None and math.isfinite(margin_mm)
        margin = f"{margin_mm:.3f}" if finite_margin and abs(margin_mm) < _LARGEST else "null"  # type: ignore[arg-type]
        head = self._head % (
            cycle,
            t,
            state,
            phase,
            hand_text,
            *command,
            margin,
            "true" if near_edge else "false",
        )
        tail = self._tail % (packets, late, malformed, "true" if watchdog else "false")
        if inputs is not None:
            tail = tail[:-2] + ',"inputs":' + _counters_json(inputs) + "}}"
        if not self._events and not self._alarms:
            return (head + '"events":[],"alarms":[],' + tail).encode()
        room = self.limit - len(head) - len(tail) - len('"events":[],"alarms":[],')
        events = self._take(self._events, room)
        room -= sum(len(e) + 1 for e in events)
        alarms = self._take(self._alarms, room)
        data = self._join(head, events, alarms, tail)
        while len(data) > self.limit:  # multi-byte characters: fall back to fewer items
            if events:
                self._events.appendleft(events.pop())
            elif alarms:
                self._alarms.appendleft(alarms.pop())
            else:  # pragma: no cover - the fixed part alone always fits
                break
            data = self._join(head, events, alarms, tail)
        return data

    @staticmethod
    def _join(head: str, events: list[str], alarms: list[str], tail: str) -> bytes:
        return (
            head + '"events":[' + ",".join(events) + '],"alarms":[' + ",".join(alarms) + "]," + tail
        ).encode()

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
