"""KUKA RSI behind the :class:`~teleweld.cell.RobotLink` protocol: socket, parse, reply, count.

:class:`RsiLink` owns the RSI socket and everything RSI: it takes the newest ``<Rob>``
packet if several are queued (each older one is still parsed and counted, as *superseded*
and late, or as malformed), parses it with :func:`teleweld.robot.parse_robot_packet`
(size-checked, ``<!`` refused before any XML parser sees it), keeps the IPOC bookkeeping
(gaps, the robot's clock, the ``<Delay>`` count) and answers with the ``<Sen>`` reply that
:class:`~teleweld.robot.RsiResponder` builds (correction limits applied, IPOC echoed).

Bad ``<Rob>`` packets, per reason code of :data:`teleweld.robot.REASONS`:

* ``bad-value`` (well-formed, safe XML with a readable IPOC but a NaN or non-number pose,
  axis or delay value): answered with a *hold* -- the last good correction (absolute mode)
  or zero change (relative mode) -- so the robot does not count a late reply for a packet it
  sent itself; the cell does not step (no new information arrived).
* ``oversize``, ``unsafe``, ``encoding``, ``malformed``, ``wrong-root``, ``missing-ipoc``,
  ``bad-ipoc``: dropped. Nothing in them -- the IPOC included -- can be trusted; echoing a
  guessed IPOC could acknowledge a packet the robot never sent. The robot counts one late
  reply, which is what it is for.

The robot's clock (:attr:`LinkPacket.t <teleweld.cell.LinkPacket.t>`) is the IPOC in ms,
made monotonic: a step back or of more than a second advances it by one cycle instead.
Each packet keeps its sender's address, so locking the link to one robot is a filter in
:meth:`RsiLink.receive`.
"""

from __future__ import annotations

import logging
import re
import select
import socket
import time
from collections.abc import Sequence

from teleweld.cell import LinkCounters, LinkPacket
from teleweld.robot import RobotPacket, RsiConfig, RsiPacketError, RsiResponder, parse_robot_packet
from teleweld.robot._limits import CorrectionLimits

__all__ = ["RsiLink"]

_log = logging.getLogger("teleweld.service")

_IPOC = re.compile(rb"<IPOC>\s*(\d{1,20})\s*</IPOC>", re.IGNORECASE)
_RECV_BYTES = 65536
_IPOC_STEP_MS = 4
_MAX_IPOC_STEP_MS = 1000


class RsiLink:
    """A KUKA RSI robot on a bound UDP socket.

    Parameters
    ----------
    sock : socket.socket
        The bound RSI socket (its timeout is set per :meth:`receive`).
    config : RsiConfig
        The robot's RSI configuration.
    cycle_time : float
        The robot's cycle (s).
    limits : CorrectionLimits, optional
        Correction limits of the reply.
    mode : {"absolute", "relative"}
        Correction mode (see :class:`~teleweld.robot.RsiResponder`).
    precision : int
        Digits after the decimal point on the wire.
    values : mapping, optional
        Fixed values of other RECEIVE tags.
    max_packet : int
        Largest accepted ``<Rob>`` packet (bytes).
    clock : callable
        Monotonic clock in ns (``time.perf_counter_ns``).
    """

    def __init__(
        self,
        sock: socket.socket,
        config: RsiConfig,
        *,
        cycle_time: float = 0.004,
        limits: CorrectionLimits | None = None,
        mode: str = "absolute",
        precision: int = 4,
        values: dict[str, object] | None = None,
        max_packet: int = 4096,
        clock=time.perf_counter_ns,
    ) -> None:
        self.sock = sock
        self.responder = RsiResponder(
            config,
            limits=limits,
            mode=mode,
            precision=precision,
            values=values,  # type: ignore[arg-type]
        )
        self._absolute = mode == "absolute"
        self._cycle_ns = round(cycle_time * 1e9)
        self._cycle_s = cycle_time
        self._max_packet = max_packet
        self._clock = clock
        self._waiting = [sock]
        self._counters = LinkCounters()
        self._last_ipoc: int | None = None
        self._robot_t = 0.0
        self._first_delay: int | None = None
        self._last_delay: int | None = None
        self._warned: set[str] = set()
        self._zeros = (0.0,) * 6

    def counters(self) -> LinkCounters:
        """The link's counters (one object, updated in place)."""
        return self._counters

    def receive(self, timeout_s: float) -> LinkPacket | None:
        """The newest good ``<Rob>`` packet, or None after ``timeout_s`` without one."""
        sock, counters, clock = self.sock, self._counters, self._clock
        sock.settimeout(timeout_s)
        try:
            data, sender = sock.recvfrom(_RECV_BYTES)
        except TimeoutError:
            return None
        except OSError as exc:  # e.g. ICMP errors surfacing on the socket
            _log.debug("RSI socket: %s", exc)
            return None
        t_ns = clock()
        counters.packets += 1
        # A newer packet waiting makes this one's reply pointless (a zero-timeout select:
        # recvfrom on a socket with a timeout would wait that timeout for nothing).
        while select.select(self._waiting, (), (), 0.0)[0]:
            try:
                newer, newer_sender = sock.recvfrom(_RECV_BYTES)
            except OSError:
                break
            counters.packets += 1
            try:  # the skipped packet is still classified: bad ones count as malformed
                parse_robot_packet(data, max_size=self._max_packet)
            except RsiPacketError as exc:
                counters.refuse(exc.reason)
            else:
                counters.superseded += 1
                counters.own_late += 1
            data, sender = newer, newer_sender
            t_ns = clock()
        try:
            packet = parse_robot_packet(data, max_size=self._max_packet)
        except RsiPacketError as exc:
            self._refused(exc, data, sender)
            return None
        return self._accepted(packet, sender, t_ns)

    def _refused(self, exc: RsiPacketError, data: bytes, sender: tuple) -> None:
        reason = exc.reason
        self._counters.refuse(reason)
        level = logging.DEBUG if reason in self._warned else logging.WARNING
        self._warned.add(reason)
        _log.log(level, "<Rob> packet from %s refused (%s)", sender, exc)
        if reason != "bad-value":
            return
        found = _IPOC.findall(data)
        if len(found) == 1:
            hold = self.responder.last_wire if self._absolute else self._zeros
            self._send(self.responder.builder.build(found[0].decode(), hold), sender)
            self._counters.held += 1

    def _accepted(self, packet: RobotPacket, sender: tuple, t_ns: int) -> LinkPacket:
        counters = self._counters
        ipoc, last = packet.ipoc, self._last_ipoc
        if last is None:
            self._robot_t = self._cycle_s
        else:
            step = ipoc - last
            if step != _IPOC_STEP_MS:
                counters.sequence_gaps += 1
            ok = 0 < step <= _MAX_IPOC_STEP_MS
            self._robot_t += step / 1000.0 if ok else self._cycle_s
        self._last_ipoc = ipoc
        delay = packet.delay
        if delay is not None:
            if self._first_delay is None:
                self._first_delay = delay
                counters.robot_late = 0
            if self._last_delay is not None and delay > self._last_delay:
                counters.robot_late = (counters.robot_late or 0) + delay - self._last_delay
            self._last_delay = delay
        pose = packet.rist if packet.rist is not None else packet.rsol
        return LinkPacket(self._robot_t, t_ns, pose, delay, sender, ipoc, packet)

    def reply(self, packet: LinkPacket, correction: Sequence[float]) -> str:
        """Answer with the total correction; returns the RSI limit that capped it, or ``""``."""
        responder = self.responder
        self._send(responder.respond(packet.raw, correction), packet.sender)
        if self._clock() - packet.t_recv_ns > self._cycle_ns:
            self._counters.own_late += 1
        limited = responder.last
        if limited is None:
            return ""
        if limited.clamped_total:
            return "total"
        return "per-cycle step" if limited.clamped_step else ""

    def hold(self, packet: LinkPacket) -> None:
        """Answer without a new correction: the last one (absolute) or zero change."""
        responder = self.responder
        wire = responder.last_wire if self._absolute else self._zeros
        self._send(responder.builder.build(packet.raw.ipoc_text, wire), packet.sender)

    def _send(self, reply: bytes, sender: tuple) -> None:
        try:
            self.sock.sendto(reply, sender)
        except OSError as exc:
            _log.debug("RSI reply not sent: %s", exc)
            return
        self._counters.replies += 1
