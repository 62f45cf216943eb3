"""The service's input sockets: pose frames and footswitch presses into a cycle's input.

:class:`InputSockets` drains both non-blocking sockets once per cycle (at most 64 pose and
16 footswitch datagrams), decodes each with :mod:`teleweld.wire` (a bad one is counted per
reason and dropped), takes a press once per ``(source, seq)`` and hands frames and presses
to a :class:`~teleweld.cell.CycleInput`, stamped with the cycle's time.
"""

from __future__ import annotations

import logging
import socket
from collections import Counter, OrderedDict, deque
from collections.abc import Iterator
from typing import Any

from teleweld.cell import CycleInput
from teleweld.wire import MessageError, decode_footswitch, decode_pose

__all__ = ["InputSockets"]

_log = logging.getLogger("teleweld.service")

_MAX_POSE_PER_CYCLE = 64
_MAX_FOOTSWITCH_PER_CYCLE = 16
_MAX_SOURCES = 32
_SEEN_PER_SOURCE = 256
_RECV_BYTES = 65536


class InputSockets:
    """Pose and footswitch datagrams, drained once per cycle.

    Parameters
    ----------
    pose_sock, foot_sock : socket.socket
        Bound, non-blocking sockets.
    """

    def __init__(self, pose_sock: socket.socket, foot_sock: socket.socket) -> None:
        self.pose_sock = pose_sock
        self.foot_sock = foot_sock
        self.pose: Counter[str] = Counter()
        self.pose_reasons: Counter[str] = Counter()
        self.foot: Counter[str] = Counter()
        self.foot_reasons: Counter[str] = Counter()
        self._seen: OrderedDict[str, tuple[deque[int], set[int]]] = OrderedDict()

    def drain(self, cycle_input: CycleInput, t_read: float) -> None:
        """Move what has arrived into ``cycle_input``, read at ``t_read`` (the cycle's time)."""
        for datagram in _datagrams(self.pose_sock, _MAX_POSE_PER_CYCLE, self.pose):
            try:
                message = decode_pose(datagram)
            except MessageError as exc:
                self._dropped(self.pose, self.pose_reasons, exc)
                continue
            cycle_input.add_frame(message.t, t_read, message.pose)
        for datagram in _datagrams(self.foot_sock, _MAX_FOOTSWITCH_PER_CYCLE, self.foot):
            try:
                press = decode_footswitch(datagram)
            except MessageError as exc:
                self._dropped(self.foot, self.foot_reasons, exc)
                continue
            if self._first_time(press.source, press.seq):
                self.foot["presses"] += 1
                if press.action == "hold":
                    cycle_input.add_hold(press.source, t_read)
                else:
                    cycle_input.add_press(press.source, t_read)
                _log.info("footswitch press %d from %s", press.seq, press.source)
            else:
                self.foot["duplicates"] += 1

    @staticmethod
    def _dropped(counts: Counter[str], reasons: Counter[str], exc: MessageError) -> None:
        counts["malformed"] += 1
        reasons[exc.reason] += 1
        _log.debug("datagram dropped (%s)", exc)

    def _first_time(self, source: str, seq: int) -> bool:
        entry = self._seen.get(source)
        if entry is None:
            if len(self._seen) >= _MAX_SOURCES:
                self._seen.popitem(last=False)
            entry = (deque(), set())
            self._seen[source] = entry
        order, members = entry
        if seq in members:
            return False
        order.append(seq)
        members.add(seq)
        if len(order) > _SEEN_PER_SOURCE:
            members.discard(order.popleft())
        return True

    def summary(self, accepted: int, rejected: int, resyncs: int) -> tuple[dict, dict]:
        """The ``pose`` and ``footswitch`` sections of the service summary."""
        pose: dict[str, Any] = {
            "received": self.pose["received"],
            "accepted": accepted,
            "malformed": self.pose["malformed"],
            "rejected": rejected,
            "malformed_reasons": dict(self.pose_reasons),
            "clock_resyncs": resyncs,
        }
        foot = {
            "received": self.foot["received"],
            "presses": self.foot["presses"],
            "duplicates": self.foot["duplicates"],
            "malformed": self.foot["malformed"],
            "malformed_reasons": dict(self.foot_reasons),
        }
        return pose, foot


def _datagrams(sock: socket.socket, limit: int, counts: Counter[str]) -> Iterator[bytes]:
    """What is waiting on a non-blocking socket, at most ``limit`` datagrams, counted."""
    for _ in range(limit):
        datagram = _recv(sock)
        if datagram is None:
            return
        counts["received"] += 1
        yield datagram


def _recv(sock: socket.socket) -> bytes | None:
    try:
        return sock.recv(_RECV_BYTES)
    except OSError:  # BlockingIOError (nothing waiting), InterruptedError, ICMP errors
        return None
