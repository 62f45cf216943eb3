"""The service's real-time loop: the robot is the clock, one cycle per ``<Rob>`` packet.

The loop blocks on the RSI socket. For every packet it

1. takes the newest packet if several are queued (the older ones' replies could only be
   late; each is still parsed, and counted as *superseded* and late, or as malformed);
2. parses it with :func:`teleweld.robot.parse_robot_packet` (size-checked, ``<!``
   refused before any XML parser sees it);
3. drains the pose and footswitch sockets without blocking and pushes each frame into the
   :class:`~teleweld.filtering.PoseFilter` at its arrival time on the service's own
   ``perf_counter`` clock (see :class:`FrameClock`);
4. steps the filter and the :class:`~teleweld.control.HandoverController` once;
5. answers with the ``<Sen>`` reply that :class:`~teleweld.robot.RsiResponder` builds from
   ``command − start pose`` (correction limits applied, IPOC echoed unchanged);
6. then, after the reply is out, sends one ``telemetry`` datagram without blocking.

Bad ``<Rob>`` packets, per reason code of :data:`teleweld.robot.REASONS`:

* ``bad-value`` (well-formed, safe XML with a readable IPOC but a NaN or non-number pose,
  axis or delay value): answered with a *hold* -- the last good correction (absolute mode)
  or zero change (relative mode) -- so the robot does not count a late reply for a packet
  it sent itself; the controller does not step (no new information arrived).
* ``oversize``, ``unsafe``, ``encoding``, ``malformed``, ``wrong-root``: dropped. The
  bytes were refused before (or by) the XML parser, so nothing in them -- the IPOC
  included -- can be trusted; echoing a guessed IPOC could acknowledge a packet the robot
  never sent. The robot counts one late reply, which is what it is for.
* ``missing-ipoc``, ``bad-ipoc``: dropped; there is no IPOC to echo.

Every one is counted (``malformed`` in telemetry, per reason in the summary), and the loop
goes on.
"""

from __future__ import annotations

import dataclasses
import gc
import logging
import math
import os
import re
import select
import signal
import socket
import sys
import time
from collections import Counter, OrderedDict, deque
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from teleweld.control import ControllerParams, ControlState, Footswitch, HandoverController
from teleweld.filtering import FilterOutput, FilterStatus, PoseFilter
from teleweld.robot import (
    DEFAULT_START_POSE,
    RobotPacket,
    RsiPacketError,
    RsiResponder,
    parse_robot_packet,
)
from teleweld.service._config import ServiceConfig
from teleweld.service._messages import MessageError, decode_footswitch, decode_pose
from teleweld.service._telemetry import TelemetryEncoder, TelemetrySender

__all__ = ["FrameClock", "LatencyStats", "Service", "ServiceSummary", "run_service"]

_log = logging.getLogger("teleweld.service")

_IPOC = re.compile(rb"<IPOC>\s*(\d{1,20})\s*</IPOC>", re.IGNORECASE)
_MAX_POSE_PER_CYCLE = 64
_MAX_FOOTSWITCH_PER_CYCLE = 16
_MAX_SOURCES = 32
_SEEN_PER_SOURCE = 256
_MAX_KEPT_EVENTS = 2000
_RECV_TIMEOUT_S = 0.1
_RECV_BYTES = 65536
_SWITCH_INTERVAL_S = 0.0002


class FrameClock:
    """Puts pose frames on the service's clock: arrival time, de-jittered by the sender's.

    A frame is read when the loop drains the socket, up to one cycle after it arrived,
    so its read time alone jitters by 4 ms. The sender's capture time ``t`` is exact in
    spacing but on another clock. The frame time is ``t + offset`` with ``offset`` the
    smallest ``read − t`` seen so far, allowed to creep up by ``drift`` per second of
    sender time (clock-rate difference), and reset when the sender's clock goes backwards
    or jumps by more than ``resync_s``. So a frame's time is never later than its read time
    and its spacing is the sender's.

    Parameters
    ----------
    drift : float
        Allowed clock-rate difference (s/s), default 1e-4.
    resync_s : float
        A sender-time gap after which the offset is measured afresh (s).
    """

    def __init__(self, drift: float = 1e-4, resync_s: float = 1.0) -> None:
        self.drift = drift
        self.resync_s = resync_s
        self.offset: float | None = None
        self._last = -math.inf
        self.resyncs = 0

    def map(self, t_sender: float, read: float) -> float:
        """The service time of a frame captured at ``t_sender`` and read at ``read``."""
        gap = t_sender - self._last
        measured = read - t_sender
        if self.offset is None or gap <= 0.0 or gap > self.resync_s:
            if self.offset is not None:
                self.resyncs += 1
            self.offset = measured
        else:
            self.offset = min(self.offset + self.drift * gap, measured)
        self._last = t_sender
        return t_sender + self.offset


@dataclass(frozen=True)
class LatencyStats:
    """Median, 99th percentile and maximum of a duration, in microseconds."""

    count: int
    p50_us: float
    p99_us: float
    max_us: float

    @classmethod
    def from_ns(cls, values: np.ndarray) -> LatencyStats:
        """Statistics of durations given in nanoseconds."""
        if values.size == 0:
            return cls(0, math.nan, math.nan, math.nan)
        p50, p99 = np.percentile(values, [50, 99]) / 1e3
        return cls(int(values.size), float(p50), float(p99), float(values.max() / 1e3))

    def text(self) -> str:
        """``p50 … µs, p99 … µs, max … µs``."""
        return f"p50 {self.p50_us:.0f} µs, p99 {self.p99_us:.0f} µs, max {self.max_us:.0f} µs"


@dataclass(frozen=True)
class ServiceSummary:
    """What a service run did.

    Attributes
    ----------
    stop_reason : str
        ``"duration"``, ``"signal"`` (SIGINT/SIGTERM) or ``"stopped"`` (:meth:`Service.stop`).
    run_s : float
        Seconds the loop ran.
    packets : int
        ``<Rob>`` datagrams received (every one: good, bad and superseded).
    cycles : int
        Packets answered by a controller step (the ``cycle`` of telemetry).
    replies : int
        ``<Sen>`` replies sent (cycles, holds and replies before the start pose was known).
    held : int
        Hold replies to ``bad-value`` packets.
    late : int
        What telemetry reports as ``late``: ``robot_late`` if the robot sends ``<Delay>``,
        else ``own_late``.
    robot_late : int or None
        The increase of the robot's own late count (``<Delay D>``) over the run.
    own_late : int
        Replies the service itself knows were late: sent more than one cycle after their
        packet arrived, or never sent because a newer packet was already queued
        (``superseded``).
    superseded : int
        Good packets skipped because a newer one was waiting (bad skipped ones count as
        malformed).
    ipoc_gaps : int
        Packets whose IPOC did not follow the previous one's by 4 (lost or reordered).
    malformed : int
        ``<Rob>`` packets refused.
    malformed_reasons : dict of str to int
        Refused packets by reason code.
    missing_pose : int
        Packets without RIst/RSol before the start pose was known (answered with zero).
    pose, footswitch, telemetry : dict
        Counters of the other sockets.
    watchdog_alarms : int
        Times the pose watchdog went off.
    watchdog : bool
        The watchdog state at the end.
    state : str
        The controller's state at the end.
    events, alarms : tuple of dict
        Controller events and alarms (and the service's own alarms), in order.
    start_pose : tuple of float or None
        The robot's pose with zero correction.
    reply_latency : LatencyStats
        From a packet's arrival (recv returned) to its reply sent (sendto returned).
    compute : LatencyStats
        From a packet's arrival to its reply ready: draining, filter, controller, reply.
    telemetry_cost : LatencyStats
        Formatting and sending one telemetry datagram (after the reply).
    addresses : dict of str to tuple
        The bound addresses (``rsi``, ``pose``, ``footswitch``).
    """

    stop_reason: str
    run_s: float
    packets: int
    cycles: int
    replies: int
    held: int
    late: int
    robot_late: int | None
    own_late: int
    superseded: int
    ipoc_gaps: int
    malformed: int
    malformed_reasons: dict[str, int]
    missing_pose: int
    pose: dict[str, Any]
    footswitch: dict[str, Any]
    telemetry: dict[str, Any]
    watchdog_alarms: int
    watchdog: bool
    state: str
    events: tuple[dict[str, Any], ...]
    alarms: tuple[dict[str, Any], ...]
    start_pose: tuple[float, ...] | None
    reply_latency: LatencyStats
    compute: LatencyStats
    telemetry_cost: LatencyStats
    addresses: dict[str, tuple[str, int]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The summary as plain, JSON-ready values."""
        return asdict(self)

    def lines(self) -> list[str]:
        """A human-readable summary, one fact per line."""
        robot = "not reported" if self.robot_late is None else str(self.robot_late)
        reasons = ", ".join(f"{k} {v}" for k, v in sorted(self.malformed_reasons.items()))
        return [
            f"stopped: {self.stop_reason} after {self.run_s:.1f} s; final state {self.state}",
            f"packets {self.packets}, cycles {self.cycles}, replies {self.replies} "
            f"(holds {self.held}), late {self.late} (robot's Delay: {robot}; own: "
            f"{self.own_late}, superseded {self.superseded}), IPOC gaps {self.ipoc_gaps}",
            f"malformed {self.malformed}" + (f" ({reasons})" if reasons else ""),
            f"pose datagrams {self.pose['received']} (used {self.pose['accepted']}, malformed "
            f"{self.pose['malformed']}, refused by the filter {self.pose['rejected']}); "
            f"watchdog alarms {self.watchdog_alarms}",
            f"footswitch datagrams {self.footswitch['received']} (presses "
            f"{self.footswitch['presses']}, repeats {self.footswitch['duplicates']}, malformed "
            f"{self.footswitch['malformed']})",
            f"telemetry sent {self.telemetry['sent']}, dropped {self.telemetry['dropped']}",
            f"reply latency {self.reply_latency.text()}",
            f"per-cycle compute {self.compute.text()}",
            f"telemetry cost {self.telemetry_cost.text()}",
        ]


def _warm_up(config: ServiceConfig) -> None:
    """Run every code path of a cycle once (imports, caches, a fit) before the loop."""
    params: ControllerParams = config.controller
    if hasattr(params, "fit_worker"):  # fit in this process: warm the fit's code too
        params = dataclasses.replace(params, fit_worker="inline")
    dt = config.cycle_time
    controller = HandoverController(np.asarray(DEFAULT_START_POSE), params)
    pose_filter = PoseFilter(config.filter)
    out = FilterOutput()
    n = params.extrapolation.fit_window_samples + 50
    period = 1.2
    for k in range(n):
        t = (k + 1) * dt
        if k % 5 == 0:
            y = 5.0 * math.sin(2 * math.pi * t / period) + 2.0 * t
            pose_filter.push_frame(t, np.array([150.0, y, 0.5 * t, 0.0, 15.0, 0.0]))
        pose_filter.step(t, out)
        hand = out.position.copy() if out.status in (FilterStatus.OK, "bridging") else None
        controller.step(hand, [Footswitch(t, "warm-up")] if k == n - 20 else ())
    for _ in range(getattr(params, "fit_delay_cycles", 0) + 5):
        controller.step(None)
    _close_controller(controller)
    encoder = TelemetryEncoder(config.box)
    encoder.add_event(0.0, "state", "warm-up", {"x": 1.0})
    encoder.encode(1, 0.0, "tracking", [0.0] * 6, [0.0] * 6, 1.0, False, 0, 0, 0, False)


def _close_controller(controller: HandoverController | None) -> None:
    """Stop the controller's fit worker and make sure no worker process outlives us.

    ``HandoverController.close`` shuts its executor down without waiting. A
    ``ProcessPoolExecutor`` shut down that way sometimes leaves its worker running (seen
    under load: the service process then hangs at exit joining it, and the worker is
    orphaned when the service is killed), so the service joins the worker itself and
    terminates it if it has not ended within 2 s.
    """
    executor = getattr(controller, "_executor", None)
    workers = list((getattr(executor, "_processes", None) or {}).values())
    close = getattr(controller, "close", None)
    if close is not None:
        close()
    for worker in workers:
        worker.join(2.0)
        if worker.is_alive():
            _log.warning("fit worker %s did not stop by itself: terminating it", worker.pid)
            worker.terminate()
            worker.join(2.0)


def _bind(host: str, port: int, *, blocking: bool) -> socket.socket:
    infos = socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)
    family, _, _, _, address = infos[0]
    sock = socket.socket(family, socket.SOCK_DGRAM)
    try:
        sock.bind(address)
    except OSError:
        sock.close()
        raise
    if blocking:
        sock.settimeout(_RECV_TIMEOUT_S)
    else:
        sock.setblocking(False)
    return sock


class Service:
    """The cell's real-time service: sockets bound, everything allocated, ready to run.

    Parameters
    ----------
    config : ServiceConfig
        The configuration.
    capacity : int
        Cycles of timing kept for the summary's percentiles (a ring; the maximum is exact).

    Raises
    ------
    OSError
        If a port cannot be bound.
    """

    def __init__(self, config: ServiceConfig, *, capacity: int = 1 << 20) -> None:
        if not (isinstance(capacity, int) and capacity >= 16):
            raise ValueError(f"capacity must be an integer >= 16, got {capacity!r}")
        self.config = config
        link = config.link
        self.rsi_config = config.rsi.load()
        self._sockets: list[socket.socket] = []
        try:
            self.rsi = _bind(link.rsi_host, link.rsi_port, blocking=True)
            self._sockets.append(self.rsi)
            self.pose_sock = _bind(link.pose_host, link.pose_port, blocking=False)
            self._sockets.append(self.pose_sock)
            self.foot_sock = _bind(link.footswitch_host, link.footswitch_port, blocking=False)
            self._sockets.append(self.foot_sock)
        except OSError:
            self.close()
            raise
        self.telemetry: TelemetrySender | None = (
            TelemetrySender(link.telemetry_host, link.telemetry_port) if link.telemetry else None
        )
        self._capacity = capacity
        self._stop_reason: str | None = None

    @property
    def addresses(self) -> dict[str, tuple[str, int]]:
        """The bound ``rsi``, ``pose`` and ``footswitch`` addresses (host, port)."""
        return {
            "rsi": tuple(self.rsi.getsockname()[:2]),  # type: ignore[dict-item]
            "pose": tuple(self.pose_sock.getsockname()[:2]),  # type: ignore[dict-item]
            "footswitch": tuple(self.foot_sock.getsockname()[:2]),  # type: ignore[dict-item]
        }

    def stop(self, reason: str = "stopped") -> None:
        """Ask the loop to end (safe from a signal handler); it ends within 0.1 s."""
        self._stop_reason = reason

    def close(self) -> None:
        """Release the sockets."""
        for sock in self._sockets:
            sock.close()
        self._sockets = []
        if getattr(self, "telemetry", None) is not None:
            self.telemetry.close()  # type: ignore[union-attr]

    def __enter__(self) -> Service:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _apply_process_settings(self) -> None:
        proc = self.config.process
        if proc.cpu_affinity:
            try:
                os.sched_setaffinity(0, set(proc.cpu_affinity))
            except (OSError, AttributeError) as exc:
                _log.warning("cannot pin the service to CPUs %s: %s", proc.cpu_affinity, exc)
        if proc.realtime_priority:
            try:
                os.sched_setscheduler(  # type: ignore[attr-defined]
                    0,
                    os.SCHED_FIFO,
                    os.sched_param(proc.realtime_priority),  # type: ignore[attr-defined]
                )
            except (OSError, AttributeError) as exc:
                _log.warning(
                    "cannot run with SCHED_FIFO priority %d (%s); running at normal priority",
                    proc.realtime_priority,
                    exc,
                )

    def run(
        self,
        duration: float | None = None,
        *,
        on_ready: Callable[[dict[str, tuple[str, int]]], None] | None = None,
    ) -> ServiceSummary:
        """Serve the robot until :meth:`stop` or ``duration`` seconds.

        Parameters
        ----------
        duration : float, optional
            Seconds to run (> 0); without it, until :meth:`stop` (or a signal, with
            :func:`run_service`).
        on_ready : callable, optional
            Called with :attr:`addresses` after the warm-up, right before the loop starts.

        Returns
        -------
        ServiceSummary
            Counters and timing of the run.
        """
        if duration is not None and not (math.isfinite(duration) and duration > 0):
            raise ValueError(f"duration must be finite and > 0 seconds, got {duration!r}")
        self._apply_process_settings()
        _warm_up(self.config)
        # Built before the loop (its fit worker, if any, starts with it); placed at the robot's
        # start pose when the first packet says where that is -- before its first step, which
        # is what the constructor's own ``limiter.reset(initial_pose)`` does.
        controller = HandoverController(np.asarray(DEFAULT_START_POSE), self.config.controller)
        previous_interval = sys.getswitchinterval()
        sys.setswitchinterval(_SWITCH_INTERVAL_S)  # a fit thread must not hold the GIL 5 ms
        gc.collect()
        gc.freeze()
        gc_was_enabled = gc.isenabled()
        if self.config.process.gc_disable:
            gc.disable()
        try:
            if on_ready is not None:
                on_ready(self.addresses)
            return self._loop(duration, controller)
        finally:
            _close_controller(controller)
            sys.setswitchinterval(previous_interval)
            if gc_was_enabled:
                gc.enable()
            gc.unfreeze()

    # The loop is one long function on purpose: locals are the fastest names in CPython.
    def _loop(self, duration: float | None, controller: HandoverController) -> ServiceSummary:
        config = self.config
        link = config.link
        dt = config.cycle_time
        cycle_ns = round(dt * 1e9)
        watchdog_ns = round(link.watchdog_timeout_s * 1e9)
        max_packet = link.max_packet_bytes
        relative_angles = config.mapping.angles == "relative"
        absolute_mode = config.rsi.mode == "absolute"
        gc_interval_ns = (
            round(config.process.gc_collect_interval_s * 1e9)
            if config.process.gc_disable and config.process.gc_collect_interval_s > 0
            else 0
        )
        responder = RsiResponder(
            self.rsi_config,
            limits=config.rsi.limits,
            mode=config.rsi.mode,  # type: ignore[arg-type]
            precision=config.rsi.precision,
            values=dict(config.rsi.values),
        )
        builder = responder.builder
        pose_filter = PoseFilter(config.filter)
        out = FilterOutput()
        frame_clock = FrameClock()
        encoder = TelemetryEncoder(config.box)
        sender = self.telemetry
        box_low = [float(v) for v in config.box.low]
        box_high = [float(v) for v in config.box.high]
        warning_margin = float(config.box.warning_margin_mm)
        usable_status = (FilterStatus.OK, FilterStatus.BRIDGING)
        stale_status = FilterStatus.STALE

        rsi, pose_sock, foot_sock = self.rsi, self.pose_sock, self.foot_sock
        waiting = [rsi]
        perf = time.perf_counter_ns
        zeros6 = [0.0] * 6

        capacity = self._capacity
        reply_ns = np.zeros(capacity, dtype=np.int64)
        compute_ns = np.zeros(capacity, dtype=np.int64)
        tele_ns = np.zeros(capacity, dtype=np.int64)
        n_timed = 0
        n_tele = 0

        started = False
        start_pose: np.ndarray | None = None
        angle_ref: np.ndarray | None = None
        start_angles = np.zeros(3)
        configured_start = (
            None if isinstance(config.rsi.start_pose, str) else np.asarray(config.rsi.start_pose)
        )

        packets = replies = held = superseded = own_late = ipoc_gaps = 0
        correction_clamped = False
        missing_pose = 0
        malformed = 0
        reasons: Counter[str] = Counter()
        robot_late = 0
        last_delay: int | None = None
        late_limit_reported = False
        last_ipoc: int | None = None
        pose_counts: Counter[str] = Counter()
        pose_reasons: Counter[str] = Counter()
        foot_counts: Counter[str] = Counter()
        foot_reasons: Counter[str] = Counter()
        seen: OrderedDict[str, tuple[deque[int], set[int]]] = OrderedDict()
        watchdog = False
        watchdog_alarms = 0
        last_frame_ns: int | None = None
        events: list[dict[str, Any]] = []
        alarms: list[dict[str, Any]] = []
        warned_reasons: set[str] = set()
        state = ControlState.TRACKING.value

        epoch = perf()
        end_ns = None if duration is None else epoch + round(duration * 1e9)
        last_gc = epoch
        robot_silent_logged = False
        _log.info(
            "serving: RSI on %s, pose on %s, footswitch on %s, telemetry %s",
            self.addresses["rsi"],
            self.addresses["pose"],
            self.addresses["footswitch"],
            f"to {link.telemetry_host}:{link.telemetry_port}" if sender else "off",
        )

        def keep(store: list[dict[str, Any]], item: dict[str, Any]) -> None:
            if len(store) < _MAX_KEPT_EVENTS:
                store.append(item)

        while self._stop_reason is None:
            try:
                data, address = rsi.recvfrom(_RECV_BYTES)
            except TimeoutError:
                now = perf()
                if end_ns is not None and now >= end_ns:
                    self._stop_reason = "duration"
                elif packets and not robot_silent_logged:
                    _log.warning("no <Rob> packet for %.0f ms: the robot is silent", 100.0)
                    robot_silent_logged = True
                continue
            except OSError as exc:  # e.g. ICMP errors surfacing on the socket
                _log.debug("RSI socket: %s", exc)
                continue
            t_ns = perf()
            packets += 1
            robot_silent_logged = False
            # A newer packet waiting makes this one's reply pointless (a zero-timeout select:
            # recvfrom on a socket with a timeout would wait that timeout for nothing).
            while select.select(waiting, (), (), 0.0)[0]:
                try:
                    newer, newer_address = rsi.recvfrom(_RECV_BYTES)
                except OSError:
                    break
                packets += 1
                try:  # the skipped packet is still classified: bad ones count as malformed
                    parse_robot_packet(data, max_size=max_packet)
                except RsiPacketError as exc:
                    malformed += 1
                    reasons[exc.reason] += 1
                else:
                    superseded += 1
                    own_late += 1
                data, address = newer, newer_address
                t_ns = perf()
            if end_ns is not None and t_ns >= end_ns:
                self._stop_reason = "duration"

            try:
                packet: RobotPacket = parse_robot_packet(data, max_size=max_packet)
            except RsiPacketError as exc:
                malformed += 1
                reason = exc.reason
                reasons[reason] += 1
                level = logging.DEBUG if reason in warned_reasons else logging.WARNING
                warned_reasons.add(reason)
                _log.log(level, "<Rob> packet refused (%s)", exc)
                if reason == "bad-value":
                    found = _IPOC.findall(data)
                    if len(found) == 1:
                        hold = responder.last_wire if absolute_mode else zeros6
                        reply = builder.build(found[0].decode(), hold)
                        try:
                            rsi.sendto(reply, address)
                            replies += 1
                            held += 1
                        except OSError as send_error:
                            _log.debug("RSI reply not sent: %s", send_error)
                continue

            ipoc = packet.ipoc
            if last_ipoc is not None and ipoc != last_ipoc + 4:
                ipoc_gaps += 1
            last_ipoc = ipoc
            delay = packet.delay
            if delay is not None:
                if last_delay is not None and delay > last_delay:
                    robot_late += delay - last_delay
                last_delay = delay
                if delay >= link.max_late and not late_limit_reported:
                    late_limit_reported = True
                    message = (
                        f"the robot reports {delay} late replies, its limit is "
                        f"{link.max_late}: it has stopped"
                    )
                    _log.error(message)
                    t_now = controller.t
                    encoder.add_alarm(t_now, "late-limit", message)
                    keep(alarms, {"t": t_now, "kind": "late-limit", "message": message})

            if not started:
                seen_pose = packet.rist if packet.rist is not None else packet.rsol
                if configured_start is not None:
                    start_pose = configured_start.astype(float)
                elif seen_pose is not None:
                    start_pose = np.asarray(seen_pose, dtype=float)
                else:
                    missing_pose += 1
                    reply = responder.respond(packet, zeros6)
                    try:
                        rsi.sendto(reply, address)
                        replies += 1
                    except OSError:
                        pass
                    continue
                controller.limiter.reset(start_pose)
                started = True
                start_angles = start_pose[3:].copy()
                _log.info(
                    "robot start pose %s (IPOC %d)",
                    ", ".join(f"{v:g}" for v in start_pose),
                    ipoc,
                )

            # -- pose frames and footswitch presses since the last cycle --------------------
            for _ in range(_MAX_POSE_PER_CYCLE):
                try:
                    datagram = pose_sock.recv(_RECV_BYTES)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    break
                read_ns = perf()
                pose_counts["received"] += 1
                try:
                    _seq, t_sender, values = decode_pose(datagram)
                except MessageError as exc:
                    pose_counts["malformed"] += 1
                    pose_reasons[exc.reason] += 1
                    _log.debug("pose datagram dropped (%s)", exc)
                    continue
                t_frame = frame_clock.map(t_sender, (read_ns - epoch) / 1e9)
                if pose_filter.push_frame(t_frame, np.asarray(values)):
                    pose_counts["accepted"] += 1
                    last_frame_ns = read_ns
                else:
                    pose_counts["rejected"] += 1
            presses: list[Footswitch] = []
            for _ in range(_MAX_FOOTSWITCH_PER_CYCLE):
                try:
                    datagram = foot_sock.recv(_RECV_BYTES)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    break
                foot_counts["received"] += 1
                try:
                    source, seq = decode_footswitch(datagram)
                except MessageError as exc:
                    foot_counts["malformed"] += 1
                    foot_reasons[exc.reason] += 1
                    continue
                entry = seen.get(source)
                if entry is None:
                    if len(seen) >= _MAX_SOURCES:
                        seen.popitem(last=False)
                    entry = (deque(), set())
                    seen[source] = entry
                order, members = entry
                if seq in members:
                    foot_counts["duplicates"] += 1
                    continue
                order.append(seq)
                members.add(seq)
                if len(order) > _SEEN_PER_SOURCE:
                    members.discard(order.popleft())
                foot_counts["presses"] += 1
                presses.append(Footswitch((controller.cycle + 1) * dt, source))
                _log.info("footswitch press %d from %s", seq, source)

            # -- filter, watchdog, controller ------------------------------------------------
            t = (t_ns - epoch) / 1e9
            pose_filter.step(t, out)
            status = out.status
            silent = last_frame_ns is None or t_ns - last_frame_ns > watchdog_ns
            now_watchdog = silent or status == stale_status
            if now_watchdog != watchdog:
                watchdog = now_watchdog
                t_ctrl = (controller.cycle + 1) * dt
                if watchdog:
                    watchdog_alarms += 1
                    if last_frame_ns is None:
                        message = "no pose frame received yet: the robot holds"
                    else:
                        age = (t_ns - last_frame_ns) / 1e6
                        message = f"pose source silent for {age:.0f} ms: the robot holds"
                    _log.warning("watchdog: %s", message)
                    encoder.add_alarm(t_ctrl, "watchdog", message)
                    keep(alarms, {"t": t_ctrl, "kind": "watchdog", "message": message})
                else:
                    _log.info("watchdog cleared: pose frames arrive again")
            hand_device = out.position if (status in usable_status and not watchdog) else None
            hand: np.ndarray | None = None
            if hand_device is not None:
                hand = hand_device.copy()
                if relative_angles:
                    if angle_ref is None:
                        angle_ref = hand_device[3:].copy()
                    hand[3:] = start_angles + (hand_device[3:] - angle_ref)
            command = controller.step(hand, presses)
            correction = (command.pose - start_pose).tolist()  # type: ignore[operator]
            reply = responder.respond(packet, correction)
            t1 = perf()
            try:
                rsi.sendto(reply, address)
                replies += 1
            except OSError as exc:
                _log.debug("RSI reply not sent: %s", exc)
            t2 = perf()
            if t2 - t_ns > cycle_ns:
                own_late += 1
            slot = n_timed % capacity
            reply_ns[slot] = t2 - t_ns
            compute_ns[slot] = t1 - t_ns
            n_timed += 1

            # -- after the reply: events, telemetry, housekeeping ------------------------------
            state = command.state.value
            for event in command.events:
                kind = event.kind.value
                encoder.add_event(event.t, kind, event.message, event.details)
                keep(events, {"t": event.t, "kind": kind, "message": event.message})
                _log.info("t=%.3f s %s: %s", event.t, kind, event.message)
            for alarm in command.alarms:
                kind = alarm.kind.value
                encoder.add_alarm(alarm.t, kind, alarm.message)
                keep(alarms, {"t": alarm.t, "kind": kind, "message": alarm.message})
                _log.warning("t=%.3f s alarm %s: %s", alarm.t, kind, alarm.message)
            # The RSI correction limits cap what the robot is sent; when they act, the
            # command and the robot part ways, so say so (once per occurrence).
            limited_rsi = responder.last
            clamping = limited_rsi is not None and (
                limited_rsi.clamped_total or limited_rsi.clamped_step
            )
            if clamping and not correction_clamped:
                which = "total" if limited_rsi.clamped_total else "per-cycle step"  # type: ignore[union-attr]
                message = (
                    f"the RSI correction {which} limit capped the command; the robot no "
                    f"longer follows it exactly"
                )
                encoder.add_alarm(command.t, "correction-limit", message)
                keep(alarms, {"t": command.t, "kind": "correction-limit", "message": message})
                _log.warning("t=%.3f s alarm correction-limit: %s", command.t, message)
            correction_clamped = bool(clamping)
            if sender is not None:
                if hand_device is not None:
                    x, y, z = hand_device[0], hand_device[1], hand_device[2]
                    margin = min(
                        x - box_low[0],
                        y - box_low[1],
                        z - box_low[2],
                        box_high[0] - x,
                        box_high[1] - y,
                        box_high[2] - z,
                    )
                    hand_list = hand_device.tolist()
                else:
                    margin = None
                    hand_list = None
                datagram = encoder.encode(
                    controller.cycle,
                    command.t,
                    state,
                    hand_list,
                    command.pose.tolist(),
                    margin,
                    margin is not None and margin <= warning_margin,
                    packets,
                    robot_late if last_delay is not None else own_late,
                    malformed,
                    watchdog,
                )
                sender.send(datagram)
                t3 = perf()
                tele_ns[n_tele % capacity] = t3 - t2
                n_tele += 1
            if gc_interval_ns and t2 - last_gc > gc_interval_ns:
                gc.collect(0)
                last_gc = perf()

        run_s = (perf() - epoch) / 1e9
        kept = min(n_timed, capacity)
        kept_tele = min(n_tele, capacity)
        reply_stats = LatencyStats.from_ns(reply_ns[:kept])
        compute_stats = LatencyStats.from_ns(compute_ns[:kept])
        tele_stats = LatencyStats.from_ns(tele_ns[:kept_tele])
        summary = ServiceSummary(
            stop_reason=self._stop_reason or "stopped",
            run_s=run_s,
            packets=packets,
            cycles=controller.cycle,
            replies=replies,
            held=held,
            late=robot_late if last_delay is not None else own_late,
            robot_late=robot_late if last_delay is not None else None,
            own_late=own_late,
            superseded=superseded,
            ipoc_gaps=ipoc_gaps,
            malformed=malformed,
            malformed_reasons=dict(reasons),
            missing_pose=missing_pose,
            pose={
                "received": pose_counts["received"],
                "accepted": pose_counts["accepted"],
                "malformed": pose_counts["malformed"],
                "rejected": pose_counts["rejected"],
                "malformed_reasons": dict(pose_reasons),
                "clock_resyncs": frame_clock.resyncs,
            },
            footswitch={
                "received": foot_counts["received"],
                "presses": foot_counts["presses"],
                "duplicates": foot_counts["duplicates"],
                "malformed": foot_counts["malformed"],
                "malformed_reasons": dict(foot_reasons),
            },
            telemetry={
                "sent": sender.sent if sender else 0,
                "dropped": sender.dropped if sender else 0,
                "truncated": encoder.truncated,
                "pending": encoder.pending,
            },
            watchdog_alarms=watchdog_alarms,
            watchdog=watchdog,
            state=state,
            events=tuple(events),
            alarms=tuple(alarms),
            start_pose=None if start_pose is None else tuple(float(v) for v in start_pose),
            reply_latency=reply_stats,
            compute=compute_stats,
            telemetry_cost=tele_stats,
            addresses=self.addresses,
        )
        _log.info("service stopped (%s) after %.1f s", summary.stop_reason, run_s)
        return summary


def run_service(
    config: ServiceConfig,
    duration: float | None = None,
    *,
    on_ready: Callable[[dict[str, tuple[str, int]]], None] | None = None,
    handle_signals: bool = True,
) -> ServiceSummary:
    """Bind, warm up and serve until SIGINT/SIGTERM or ``duration``; return the summary.

    Parameters
    ----------
    config : ServiceConfig
        The configuration.
    duration : float, optional
        Seconds to serve (> 0); without it, until a signal.
    on_ready : callable, optional
        Called with the bound addresses once the service is warmed up and about to serve.
    handle_signals : bool
        Install SIGINT/SIGTERM handlers that end the loop cleanly (main thread only).

    Returns
    -------
    ServiceSummary
        Counters and timing of the run.
    """
    with Service(config) as service:
        previous: dict[int, Any] = {}
        if handle_signals:

            def _on_signal(signum: int, _frame: object) -> None:
                service.stop("signal")

            for signum in (signal.SIGINT, signal.SIGTERM):
                previous[signum] = signal.signal(signum, _on_signal)
        try:
            return service.run(duration, on_ready=on_ready)
        finally:
            for signum, handler in previous.items():
                signal.signal(signum, handler)
