"""The operator page's presses and holds from its own channel, into a cycle's input.

:class:`PageInput` reads the service's end of :mod:`teleweld.wire`'s page channel (a Unix
datagram socket only the service's user can reach): each datagram's sender must be this
user (or root) by the kernel's word (``SCM_CREDENTIALS``; else ``foreign-user``), its body a plain
``footswitch`` message (the wire's decoder; else its reason), each ``(source, seq)``
taken once (the page repeats every press three times). What passes is handed to the
cycle as *authenticated*: a hold set this way is released only by an authenticated press
(the page's own, or one sealed with the cell's key), never by a keyless cell's plain
datagram, which any local process can send. Presses have their own bucket (50/s, burst
10, as a footswitch source on the UDP port); a hold is never cut. It is read before the
UDP ports each cycle, so no flood on them delays it.
"""

from __future__ import annotations

import logging
import os
import socket
from collections import Counter
from typing import Any

from teleweld.cell import CycleInput
from teleweld.security import TokenBucket
from teleweld.service._seen import SeenPresses
from teleweld.wire import MessageError, decode_footswitch, receive_page

__all__ = ["PAGE_PER_CYCLE", "PageInput"]

_log = logging.getLogger("teleweld.service")

PAGE_PER_CYCLE = 16
"""Datagrams read from the page channel per cycle at most (the page sends 3 per press)."""
_MAX_SOURCES = 8
_LOG_EVERY_S = 1.0


class PageInput:
    """The page channel's datagrams, read once per cycle before the UDP ports.

    Parameters
    ----------
    sock : socket.socket
        The bound, non-blocking page socket (:func:`teleweld.wire.bind_page_socket`).
    rate, burst : float
        The bucket of presses (holds never wait for it).
    uid : int, optional
        The only user id taken (default: this process's effective one).
    """

    def __init__(
        self, sock: socket.socket, *, rate: float = 50.0, burst: float = 10.0, uid: int = -1
    ) -> None:
        self.sock = sock
        self.uid = os.geteuid() if uid < 0 else uid
        self.counts: Counter[str] = Counter()
        self.reasons: Counter[str] = Counter()
        self._rate, self._burst = rate, burst
        self._bucket: TokenBucket | None = None
        self._seen = SeenPresses(_MAX_SOURCES)
        self._last_log = -float("inf")

    def take(self, cycle_input: CycleInput, t_read: float, now: float) -> int:
        """Move up to :data:`PAGE_PER_CYCLE` datagrams' presses and holds into the cycle.

        ``t_read`` stamps them (the cycle's time), ``now`` is the monotonic clock of the
        presses' bucket. Returns how many presses and holds were taken.
        """
        taken = 0
        for _ in range(PAGE_PER_CYCLE):
            item = receive_page(self.sock)
            if item is None:
                break
            self.counts["received"] += 1
            message = self._admit(*item, now)
            if message is None:
                continue
            taken += 1
            if message.action == "hold":
                self.counts["holds"] += 1
                cycle_input.add_hold(message.source, t_read, authenticated=True)
            else:
                self.counts["presses"] += 1
                cycle_input.add_press(message.source, t_read, authenticated=True)
            _log.info("page %s %d from %s", message.action, message.seq, message.source)
        return taken

    def _admit(self, data: bytes, uid: int | None, now: float) -> Any:
        """The datagram's message if it is to be taken, else None (the refusal counted)."""
        if uid is None:
            return self._refuse("no-credentials", "came without the sender's credentials", now)
        if uid != self.uid and uid != 0:
            return self._refuse("foreign-user", f"sent by user id {uid}", now)
        try:
            message = decode_footswitch(data)
        except MessageError as exc:
            return self._refuse(exc.reason, str(exc), now)
        if not self._first_time(message.source, message.seq, message.action == "hold", now):
            return None
        if message.action != "hold":
            if self._bucket is None:
                self._bucket = TokenBucket(self._rate, self._burst, now)
            if not self._bucket.take(now):
                return self._refuse("rate", "above the page channel's press rate", now)
        return message

    def _first_time(self, source: str, seq: int, hold: bool, now: float) -> bool:
        """Whether ``(source, seq)`` is new (:class:`~teleweld.service._seen.SeenPresses`).

        A hold from a source a full table has no room for is taken unrecorded (a HOLD is
        never cut; a repeated one changes nothing).
        """
        new = self._seen.first_time(source, seq, hold)
        if new is None:
            self._refuse("table-full", f"source {source!r} is one too many", now)
            return False
        if not new:
            self.counts["duplicates"] += 1
        return new

    def _refuse(self, reason: str, why: str, now: float) -> None:
        self.counts["refused"] += 1
        self.reasons[reason] += 1
        if now - self._last_log >= _LOG_EVERY_S:
            self._last_log = now
            _log.warning("page channel datagram refused (%s): %s", reason, why)
        return None

    def summary(self) -> dict[str, Any]:
        """The ``page`` part of the service summary's ``footswitch`` section."""
        return {
            "received": self.counts["received"],
            "presses": self.counts["presses"],
            "holds": self.counts["holds"],
            "duplicates": self.counts["duplicates"],
            "refused": self.counts["refused"],
            "refused_reasons": dict(self.reasons),
        }
