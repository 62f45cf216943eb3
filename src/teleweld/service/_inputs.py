"""The service's input sockets: pose frames and footswitch presses into a cycle's input.

:class:`InputSockets` drains both non-blocking sockets completely once per cycle (bounded:
at most :data:`MAX_PER_CYCLE` datagrams per socket and cycle; a cycle that hits the bound
is counted as ``budget_exhausted``), in two parts: at most :data:`BEFORE_REPLY` before the
cycle's reply (what arrived since the last cycle: a camera sends one frame per cycle or
less), the rest of the budget after the reply is sent, held for the next cycle and handed
to it, stamped with its time, as if read then (as they would have been: the session log's
replay reads every frame at its cycle's time); their presses are counted then, so what the
last cycle held when the service stops, which no cycle takes, is not. A flood on an input
port then costs the robot's replies nothing but the few datagrams read before them; the
genuine frames and presses it buries reach the cell one cycle (4 ms) later. It admits
each datagram through a :class:`teleweld.wire.InputGate` (size, MAC, parse, replay window,
per-source rate, ``docs/security.md``), takes a press once per ``(source, seq)`` and hands
frames and presses to a :class:`~teleweld.cell.CycleInput`, stamped with the cycle's time.

Every refusal is counted by reason and by sender (the sender's address before the datagram
is authenticated: a forged ``source`` is never believed), and logged at most once per
second per port with the sender and the count since the last line. The pose backlog that
queued before the first robot packet is dropped unread at the first drain (``stale``), so
the first replies do not wait for a filter working through old frames.

With the operator page's own channel (``page_sock``, :class:`~teleweld.service.PageInput`)
its presses and holds are read first in each cycle, before either UDP port, and marked
authenticated, as are presses sealed with the cell's key; a keyless cell's plain presses
are not (a hold an authenticated request set is released only by an authenticated press).
"""

from __future__ import annotations

import logging
import socket
import time
from collections import Counter
from collections.abc import Callable, Iterator
from typing import Any

from teleweld.cell import CycleInput
from teleweld.service._pageinput import PageInput
from teleweld.service._seen import SeenPresses
from teleweld.wire import InputGate, InputRefusedError

__all__ = ["ADMITTED_STRIKES", "BEFORE_REPLY", "FLOOD_STRIKES", "MAX_PER_CYCLE", "InputSockets"]

_log = logging.getLogger("teleweld.service")

MAX_PER_CYCLE = 256
"""Datagrams read per socket and cycle at most (a flooder's costs about 1 µs, a bad MAC 4:
about 1 ms of the 4 ms cycle per port at worst; a camera sends one per cycle or less)."""
BEFORE_REPLY = 8
"""Datagrams read per socket before a cycle's reply; the rest of :data:`MAX_PER_CYCLE` after
it. Eight covers a camera's frame and a press with their repeats; under a flood, draining the
whole budget before the reply took 0.4-0.7 ms of the cycle and made replies late."""
FLOOD_STRIKES = 50
"""Refusals per second after which a never-admitted sender address is shunned."""
ADMITTED_STRIKES = 200
"""Refusals per second after which even an address admitted before is shunned (for the
rest of that second): no genuine sender is refused that often, a forged or replaying one is."""
_MAX_BACKLOG = 4 * MAX_PER_CYCLE
_MAX_SOURCES = 32
_MAX_SENDERS = 64
_RECV_BYTES = 65536
_LOG_EVERY_S = 1.0
_RCVBUF_BYTES = 4 << 20


class _Port:
    """One input port's gate and counters."""

    def __init__(self, role: str, key: bytes | None, rate: float, burst: float) -> None:
        self.role = role
        self.gate = InputGate(role, key, rate=rate, burst=burst)
        self.counts: Counter[str] = Counter()
        self.reasons: Counter[str] = Counter()
        self.refused_from: Counter[str] = Counter()
        self.admitted_from: Counter[str] = Counter()
        self._last_log = -float("inf")
        self._unlogged = 0
        self._strikes: Counter[Any] = Counter()
        self._window = -float("inf")
        self._good: set[Any] = set()

    def shunned(self, address: Any, now: float) -> bool:
        """Whether ``address`` floods: too many refusals this second, never admitted.

        Over :data:`FLOOD_STRIKES` refusals in this second from an address never admitted,
        or :data:`ADMITTED_STRIKES` from one admitted before (a bad-MAC flood or a replayed
        press from the pedal's address): its datagrams are dropped unopened (``flooding``)
        for a dictionary look-up instead of a MAC, until the second ends. The admitted
        address's own genuine datagrams are dropped with them meanwhile: that costs the
        cell a press or a few frames (the watchdog holds the robot), never the loop.
        """
        if now - self._window >= 1.0:
            self._window = now
            self._strikes.clear()
        good = address in self._good
        if self._strikes[address] < (ADMITTED_STRIKES if good else FLOOD_STRIKES):
            return False
        self.counts["refused"] += 1
        self.reasons["flooding"] += 1
        if good and self._strikes[address] == ADMITTED_STRIKES:
            self._strikes[address] += 1  # logged once per second and address
            self.counts["admitted_shunned"] += 1
            _log.warning(
                "%s datagrams from %s, admitted before, refused %d times this second: "
                "dropped unopened until the second ends (forged from its address, or replayed?)",
                self.role,
                _sender(address),
                ADMITTED_STRIKES,
            )
        return True

    def admitted(self, address: Any, name: str) -> None:
        if len(self._good) < _MAX_SENDERS:
            self._good.add(address)
        _bump(self.admitted_from, name)

    def refused(self, exc: InputRefusedError, address: Any, now: float) -> None:
        self.counts["refused"] += 1
        self.reasons[exc.reason] += 1
        if len(self._strikes) < 4 * _MAX_SENDERS or address in self._strikes:
            self._strikes[address] += 1
        _bump(self.refused_from, _sender(address))
        self._unlogged += 1
        if now - self._last_log >= _LOG_EVERY_S:
            _log.warning(
                "%s datagram from %s refused (%s); %d refused since the last such line",
                self.role,
                _sender(address),
                exc,
                self._unlogged,
            )
            self._last_log, self._unlogged = now, 0

    def datagrams(
        self, sock: socket.socket, limit: int, *, last: bool = True
    ) -> Iterator[tuple[bytes, Any]]:
        """What is waiting on ``sock``, at most ``limit`` datagrams, counted.

        ``last``: this read ends the cycle's budget (reaching ``limit`` then counts as
        ``budget_exhausted``); False for the part read before the reply.
        """
        if limit <= 0:  # this cycle's budget is spent already
            return
        for _ in range(limit):
            item = _recv(sock)
            if item is None:
                return
            self.counts["received"] += 1
            yield item
        if last:
            self.counts["budget_exhausted"] += 1

    def messages(
        self, sock: socket.socket, now: float, limit: int = MAX_PER_CYCLE, *, last: bool = True
    ) -> Iterator[tuple[Any, Any]]:
        """The datagrams on ``sock`` that pass the gate, with their sender (refusals counted).

        At most ``limit`` read; ``last`` as for :meth:`datagrams`.
        """
        for datagram, address in self.datagrams(sock, limit, last=last):
            if self.shunned(address, now):
                continue
            try:
                message = self.gate.receive(datagram, address, now)
            except InputRefusedError as exc:
                self.refused(exc, address, now)
                continue
            yield message, address

    def summary(self) -> dict[str, Any]:
        return {
            "refused": self.counts["refused"],
            "refused_reasons": dict(self.reasons),
            "refused_from": dict(self.refused_from),
            "admitted_from": dict(self.admitted_from),
            "budget_exhausted": self.counts["budget_exhausted"],
            "admitted_shunned": self.counts["admitted_shunned"],
            "authenticated": self.gate.authenticated,
        }


class InputSockets:
    """Pose and footswitch datagrams, drained completely once per cycle.

    Parameters
    ----------
    pose_sock, foot_sock : socket.socket
        Bound, non-blocking sockets.
    key : bytes or None
        The cell's key (``[auth]``); None: plain datagrams, which the configuration only
        allows on loopback bindings (``docs/security.md``).
    rate, burst : float
        Each pose source's token bucket (``[auth] rate_hz``, ``burst``).
    foot_rate, foot_burst : float
        Each footswitch source's own, lower bucket (datagrams; default 50/s, burst 10): a
        press is up to 3 copies (the page's repeats), a person presses a few times a
        second, a double press 0.3 s apart is 6 copies; without a key all plain senders
        share 100/s, burst 10. The camera's 100/s is no
        footswitch's: a flood of presses is cut to this here (the page already cuts its
        own presses to 4/s, ``teleweld.gui.GuiConfig.footswitch_rate_hz``).
    page_sock : socket.socket, optional
        The operator page's own channel (:func:`teleweld.wire.bind_page_socket`), read
        first every cycle (:class:`~teleweld.service._pageinput.PageInput`): its presses
        and holds are authenticated by the kernel, so a hold it sets is released only by
        an authenticated press, and no flood of the UDP port delays it.
    clock : callable
        Monotonic seconds for the rate limits and the log's rate (default
        :func:`time.monotonic`).
    """

    def __init__(
        self,
        pose_sock: socket.socket,
        foot_sock: socket.socket,
        key: bytes | None = None,
        *,
        rate: float = 100.0,
        burst: float = 20.0,
        foot_rate: float = 50.0,
        foot_burst: float = 10.0,
        page_sock: socket.socket | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.pose_sock = pose_sock
        self.foot_sock = foot_sock
        for sock in (pose_sock, foot_sock):  # room for a flood between two drains
            _grow_buffer(sock)
        self._pose = _Port("pose", key, rate, burst)
        self._foot = _Port("footswitch", key, foot_rate, foot_burst)
        self.pose = self._pose.counts
        self.foot = self._foot.counts
        self._clock = clock
        self._page = None if page_sock is None else PageInput(page_sock)
        self._started = False
        self.discard_backlog()
        self._seen = SeenPresses(_MAX_SOURCES)
        self._read = (0, 0)  # datagrams received per port when this cycle's drain began
        self._held = CycleInput()  # read after the last reply: the next cycle's
        self._held_presses = 0  # admitted into _held: counted when a cycle takes them

    def drain(self, cycle_input: CycleInput, t_read: float) -> None:
        """Move what has arrived into ``cycle_input``, read at ``t_read`` (the cycle's time).

        The whole cycle's budget at once, for a caller without a reply in between:
        :meth:`drain_before_reply`, :meth:`drain_after_reply`, and what that held.
        """
        self.drain_before_reply(cycle_input, t_read)
        self.drain_after_reply(t_read)
        self._hand_held(cycle_input, t_read)

    def drain_before_reply(self, cycle_input: CycleInput, t_read: float) -> None:
        """Start a cycle: what the last reply's drain held, and up to eight new datagrams.

        What :meth:`drain_after_reply` held, then at most :data:`BEFORE_REPLY` datagrams per
        socket, into ``cycle_input``, all stamped ``t_read``. The first call drops the
        backlog queued before it.
        """
        if not self._started:
            self._started = True
            self.discard_backlog()
        self._hand_held(cycle_input, t_read)
        if self._page is not None:  # first: the page's HOLD waits for no flood
            self.foot["presses"] += self._page.take(cycle_input, t_read, self._clock())
        self._read = (self._pose.counts["received"], self._foot.counts["received"])
        self.foot["presses"] += self._take(
            cycle_input, t_read, (BEFORE_REPLY, BEFORE_REPLY), last=False
        )

    def drain_after_reply(self, t_read: float) -> None:
        """The rest of this cycle's :data:`MAX_PER_CYCLE` per socket, held for the next cycle.

        Called after the reply is sent: what a flood left waiting is read while the robot
        has its answer; the frames and presses found are handed to the next
        :meth:`drain_before_reply` (``t_read``: this cycle's time, for the rate limits),
        and their presses counted then: a service that stops first took none of them.
        """
        if not self._started:  # no cycle began: its first drain drops the backlog unread
            return
        pose, foot = (
            MAX_PER_CYCLE - (port.counts["received"] - before)
            for port, before in zip((self._pose, self._foot), self._read, strict=True)
        )
        self._held_presses += self._take(self._held, t_read, (pose, foot), last=True)

    def _hand_held(self, cycle_input: CycleInput, t_read: float) -> None:
        """Move what :meth:`drain_after_reply` held into ``cycle_input``, stamped ``t_read``."""
        held = self._held
        for t_sender, _, pose in held.frames:
            cycle_input.add_frame(t_sender, t_read, pose)
        for source, _, authenticated in held.presses:
            cycle_input.add_press(source, t_read, authenticated=authenticated)
        for source, _, authenticated in held.holds:
            cycle_input.add_hold(source, t_read, authenticated=authenticated)
        held.frames.clear()
        held.presses.clear()
        held.holds.clear()
        self.foot["presses"] += self._held_presses
        self._held_presses = 0

    def _take(
        self, cycle_input: CycleInput, t_read: float, limits: tuple[int, int], *, last: bool
    ) -> int:
        """Read up to ``limits`` (pose, footswitch) datagrams through the gates.

        Returns how many presses and holds were admitted (the caller counts them).
        """
        now = self._clock()
        taken = 0
        port = self._pose
        for message, address in port.messages(self.pose_sock, now, limits[0], last=last):
            port.admitted(address, message.source or _sender(address))
            cycle_input.add_frame(message.t, t_read, message.pose)
        port = self._foot
        for press, address in port.messages(self.foot_sock, now, limits[1], last=last):
            hold = press.action == "hold"
            keyed = port.gate.authenticated
            if keyed or self._first_time(press.source, press.seq, port, hold):
                port.admitted(address, press.source)
                taken += 1
                if hold:
                    cycle_input.add_hold(press.source, t_read, authenticated=keyed)
                else:
                    cycle_input.add_press(press.source, t_read, authenticated=keyed)
                _log.info("footswitch press %d from %s", press.seq, press.source)
        return taken

    def discard_backlog(self) -> int:
        """Drop the pose datagrams waiting now, unread (counted ``stale``); return how many.

        Called once at construction (what queued during the warm-up) and at the first
        drain (what queued before the robot's first packet): bounded by
        :data:`_MAX_BACKLOG` datagrams, a few milliseconds of ``recvfrom`` at most.
        """
        dropped = sum(1 for _ in self._pose.datagrams(self.pose_sock, _MAX_BACKLOG))
        self.pose["budget_exhausted"] = 0
        self.pose["stale"] += dropped
        if dropped:
            _log.info("dropped %d pose datagrams queued before start", dropped)
        return dropped

    def _first_time(self, source: str, seq: int, port: _Port, hold: bool = False) -> bool:
        """Keyless de-duplication (:class:`~teleweld.service._seen.SeenPresses`).

        A ``hold`` from a source the full table has no room for is taken all the same,
        unrecorded (docs/security.md: a HOLD is never cut; a repeated one changes nothing),
        so 32 names another local process sent first cannot keep the page from stopping.
        """
        new = self._seen.first_time(source, seq, hold)
        if new is None:
            port.counts["refused"] += 1
            port.reasons["table-full"] += 1
            return False
        if not new:
            self.foot["duplicates"] += 1
        return new

    def summary(self, accepted: int, rejected: int, resyncs: int) -> tuple[dict, dict]:
        """The ``pose`` and ``footswitch`` sections of the service summary."""
        malformed = _malformed(self._pose.reasons)
        pose: dict[str, Any] = {
            "received": self.pose["received"],
            "accepted": accepted,
            "malformed": sum(malformed.values()),
            "rejected": rejected,
            "malformed_reasons": malformed,
            "clock_resyncs": resyncs,
            "stale": self.pose["stale"],
            **self._pose.summary(),
        }
        reasons = self._foot.reasons
        foot = {
            "received": self.foot["received"],
            "presses": self.foot["presses"],
            "duplicates": self.foot["duplicates"] + reasons["duplicate"] + reasons["too-old"],
            "malformed": sum(_malformed(reasons).values()),
            "malformed_reasons": _malformed(reasons),
            **self._foot.summary(),
        }
        if self._page is not None:
            foot["page"] = self._page.summary()
        return pose, foot

    def telemetry(self, filter_counters: Any = None) -> dict[str, int]:
        """Flat counters for ``link.inputs`` of telemetry (every value an int).

        ``<port>_received``, ``<port>_refused``, ``<port>_refused_<reason>``,
        ``pose_stale``, ``footswitch_presses`` and, given the filter's
        :class:`~teleweld.filtering.FilterCounters`, ``filter_<counter>``.
        """
        out: dict[str, int] = {"pose_stale": self.pose["stale"]}
        if filter_counters is not None:
            for name, value in filter_counters.as_dict().items():
                out[f"filter_{name}"] = int(value)
        for port in (self._pose, self._foot):
            out[f"{port.role}_received"] = port.counts["received"]
            out[f"{port.role}_refused"] = port.counts["refused"]
            for reason, n in port.reasons.items():
                out[f"{port.role}_refused_{reason}"] = n
        out["footswitch_presses"] = self.foot["presses"]
        if self._page is not None:
            for name in ("received", "refused", "holds"):
                out[f"page_{name}"] = self._page.counts[name]
        return out


_MALFORMED = frozenset(("oversize", "encoding", "json", "not-object", "version", "type", "field"))


def _malformed(reasons: Counter[str]) -> dict[str, int]:
    return {k: v for k, v in reasons.items() if k in _MALFORMED}


def _sender(address: Any) -> str:
    if isinstance(address, tuple) and len(address) >= 2:
        return f"{address[0]}:{address[1]}"
    return str(address)


def _bump(table: Counter[str], name: str) -> None:
    """Count per sender in a bounded table (the rest under ``"others"``)."""
    if name in table or len(table) < _MAX_SENDERS:
        table[name] += 1
    else:
        table["others"] += 1


def _grow_buffer(sock: socket.socket) -> None:
    """Ask for a 4 MiB receive buffer (the kernel caps it at ``net.core.rmem_max``)."""
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, _RCVBUF_BYTES)
    except (OSError, AttributeError):  # not a real socket, or no such option: keep its own
        pass


def _recv(sock: socket.socket) -> tuple[bytes, Any] | None:
    try:
        return sock.recvfrom(_RECV_BYTES)
    except OSError:  # BlockingIOError (nothing waiting), InterruptedError, ICMP errors
        return None
