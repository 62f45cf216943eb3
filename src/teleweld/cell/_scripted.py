"""A robot link that replays a recorded robot session from a file (JSON lines).

Written only against :class:`~teleweld.cell.RobotLink`: it proves the seam, and it drives a
:class:`~teleweld.cell.CellCycle` offline from what a real robot once sent. Each line is
one received packet::

    {"t": 0.004, "sequence": 4, "pose": [x, y, z, a, b, c] | null, "late": 0 | null,
     "sender": ["127.0.0.1", 50000]}

:func:`write_packet_log` writes such a file from :class:`~teleweld.cell.LinkPacket` objects.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from teleweld.cell._link import LinkCounters, LinkPacket

__all__ = ["ScriptedLink", "read_packet_log", "write_packet_log"]


def _packet(line: str, number: int, where: str) -> LinkPacket:
    def bad(what: str) -> ValueError:
        return ValueError(f"{where} line {number}: {what}")

    try:
        item = json.loads(line)
    except (ValueError, RecursionError) as exc:
        raise bad(f"not JSON ({exc})") from None
    if not isinstance(item, dict):
        raise bad("expected a JSON object")
    t, sequence = item.get("t"), item.get("sequence")
    if type(t) not in (int, float) or not math.isfinite(t):
        raise bad(f'"t" is {t!r:.40}, expected a finite number of seconds')
    if type(sequence) is not int:
        raise bad(f'"sequence" is {sequence!r:.40}, expected an integer')
    pose = item.get("pose")
    if pose is not None and not (
        type(pose) is list
        and len(pose) == 6
        and all(type(v) in (int, float) and math.isfinite(v) for v in pose)
    ):
        raise bad(f'"pose" is {pose!r:.60}, expected 6 finite numbers or null')
    late = item.get("late")
    if late is not None and type(late) is not int:
        raise bad(f'"late" is {late!r:.40}, expected an integer or null')
    sender = item.get("sender", ["replay", 0])
    if type(sender) is not list:
        raise bad(f'"sender" is {sender!r:.40}, expected [host, port]')
    return LinkPacket(
        t=float(t),
        t_recv_ns=round(float(t) * 1e9),
        pose=None if pose is None else tuple(float(v) for v in pose),
        late=late,
        sender=tuple(sender),
        sequence=sequence,
    )


def read_packet_log(path: str | Path) -> list[LinkPacket]:
    """Read a packet log; a bad line raises ``ValueError`` naming the file and the line."""
    packets = []
    with open(path, encoding="utf-8") as handle:
        for number, line in enumerate(handle, start=1):
            if line.strip():
                packets.append(_packet(line, number, str(path)))
    return packets


def write_packet_log(path: str | Path, packets: Iterable[LinkPacket]) -> int:
    """Write packets as a packet log (one JSON object per line); returns how many."""
    count = 0
    with open(path, "w", encoding="utf-8") as handle:
        for packet in packets:
            item: dict[str, Any] = {
                "t": packet.t,
                "sequence": packet.sequence,
                "pose": None if packet.pose is None else list(packet.pose),
                "late": packet.late,
                "sender": list(packet.sender),
            }
            handle.write(json.dumps(item, allow_nan=False) + "\n")
            count += 1
    return count


class ScriptedLink:
    """Replays a packet log as a :class:`~teleweld.cell.RobotLink`; records every answer.

    Parameters
    ----------
    path : str or Path
        The packet log.
    on_end : callable, optional
        Called once when the log is exhausted (e.g. to stop the loop driving the link).

    Attributes
    ----------
    answers : list of (sequence, correction or None)
        Every reply in order (None for a hold).
    """

    def __init__(self, path: str | Path, *, on_end: Callable[[], None] | None = None) -> None:
        self._packets = read_packet_log(path)
        self._on_end = on_end
        self._next = 0
        self._counters = LinkCounters()
        self._last_sequence: int | None = None
        self.answers: list[tuple[int, tuple[float, ...] | None]] = []

    def receive(self, timeout_s: float) -> LinkPacket | None:
        """The next packet of the log, or None when it is exhausted."""
        if self._next >= len(self._packets):
            if self._on_end is not None:
                self._on_end()
                self._on_end = None
            return None
        packet = self._packets[self._next]
        self._next += 1
        counters = self._counters
        counters.packets += 1
        last = self._last_sequence
        if last is not None and packet.sequence != last + 4:
            counters.sequence_gaps += 1
        self._last_sequence = packet.sequence
        return packet

    def reply(self, packet: LinkPacket, correction: Sequence[float]) -> str:
        """Record the correction."""
        self.answers.append((packet.sequence, tuple(float(v) for v in correction)))
        self._counters.replies += 1
        return ""

    def hold(self, packet: LinkPacket) -> None:
        """Record a hold."""
        self.answers.append((packet.sequence, None))
        self._counters.replies += 1
        self._counters.held += 1

    def counters(self) -> LinkCounters:
        """The replay's counters."""
        return self._counters
