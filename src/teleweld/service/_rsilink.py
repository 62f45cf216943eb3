"""KUKA RSI behind the :class:`~teleweld.cell.RobotLink` protocol: socket, parse, reply, count.

:class:`RsiLink` owns the RSI socket and everything RSI. Each :meth:`RsiLink.receive`
drains the socket (non-blocking, at most 256 datagrams at a time so a flood cannot hold
the loop) and answers **one robot**, the one :class:`RobotSession` locked to (a
configured address, or the first sender that completes a handshake; each handshake
packet is answered with a zero correction and does not reach the cell):

* datagrams from anyone else are *foreign*: counted per sender, logged (at most once a
  second per sender), never parsed, never answered, never superseding the robot's packet;
* of the robot's datagrams, the newest well-formed one wins: it is parsed with
  :func:`teleweld.robot.parse_robot_packet` (size-checked, ``<!`` refused before any XML
  parser sees it); if it is bad, the one before it, and so on; the older ones are counted
  as *superseded* (and late), or by their reason if bad (the four just before the answered
  one are parsed for that; older ones of a burst are counted unparsed).

Bad ``<Rob>`` packets from the robot, per reason code of :data:`teleweld.robot.REASONS`:
``bad-value`` (a readable IPOC but a NaN or non-number value) is answered with a *hold*
(the last correction in absolute mode, zero change in relative mode) when no good packet
of the robot was queued with it; every other reason is dropped (nothing in it, the IPOC
included, can be trusted).

**Sessions and limits.** A new session (:class:`RobotSession`: IPOC reset or jump, robot
silent; here also the robot's reported pose -- RIst, else RSol, its position and its
orientation; AIPos for a joint configuration -- farther than a tolerance from where the last
correction put it) starts
from the robot's pose with zero correction; the packet carries the session number and an
alarm. The per-cycle step limit holds per robot cycle against what the robot may hold:
when its ``<Delay>`` rose (or, without ``<Delay>``, when the last reply went out late) the
next correction stays within one step of every correction since the last confirmed one
(:meth:`CorrectionLimiter.keep_unconfirmed <teleweld.robot.CorrectionLimiter.keep_unconfirmed>`),
so a lost reply never makes the robot take two steps at once. With a ramp (``ramp``, the
service's ``[limits]`` per cycle: :class:`~teleweld.robot.CorrectionRamp`) the offset that
fell behind while replies were lost catches up within the motion limits -- accelerating,
cruising and braking onto the cell's command -- instead of at the full step per axis
(which was a jump from the weld's speed to 250 mm/s per axis in one cycle). A robot whose session's
first packet has counted more than :data:`STALE_DELAY` late replies is still in an RSI
session this service never answered (it was restarted under the robot): zero would be a
jump, so it is not answered at all, handshake included, and a ``robot-restart`` alarm asks
for RSI to be started again. A robot packet never raises out of the link: joints the
kinematics cannot start from leave the session without a corrector (zero AK, retried).

**Forged packets.** A packet from the robot's address and port is the robot's to this link,
but the robot applies only the replies carrying its own IPOCs: in absolute mode every reply
and every held one is also kept within one step per robot cycle, by IPOC, of each recent
reply of the session (:class:`~teleweld.robot.IpocStepGuard`, the responder's last rule; in
joint mode on the AK joints at their rated step, reset with the session; the IPOC's advance
per cycle is the session's measured one, until then the configured cycle in ms), and a
repeated IPOC gets the reply already sent for it. After late replies that rule is keyed to
IPOCs too: the late counts of the packets with each IPOC (the answered one's and the
superseded ones') decide which replies the robot may still hold, never the order in which
a forger's packets came, and while a forger is suspected (an IPOC a genuine robot does not
send) the packet answered is not believed (:class:`~teleweld.robot.IpocStepGuard` says
how). A genuine robot's stream is answered exactly as without it.

**Time.** :attr:`LinkPacket.t <teleweld.cell.LinkPacket.t>` is the robot's IPOC time,
never ahead of the link's measured clock (``perf_counter_ns``) by more than two cycles
(:class:`RobotSession` explains how the two combine); the cell's controller steps at most
once per packet and only when due on this time.

**Joint mode.** When the robot's RECEIVE list has ``AK`` (:func:`teleweld.robot.find_correction`),
the cell's Cartesian correction is limited as above and turned into ``<AK>`` joint
corrections by a :class:`~teleweld.robot.JointCorrector` seeded from the session's first
``AIPos``; the pose the cell sees is the forward kinematics of those joints. Both are the
configured tool's (``[robot.tool]``): the corrections move the torch's TCP, not the flange,
by the cell's Cartesian command.
"""

from __future__ import annotations

import logging
import math
import re
import select
import socket
import time
from collections.abc import Sequence
from typing import Any

from teleweld.cell import LinkCounters, LinkPacket
from teleweld.robot import (
    RobotPacket,
    RsiConfig,
    RsiPacketError,
    RsiResponder,
    find_correction,
    kuka_angle_between,
    parse_robot_packet,
)
from teleweld.robot._limits import CorrectionLimiter, CorrectionLimits, CorrectionRamp
from teleweld.service._robotsession import RobotSession
from teleweld.wire import AlarmKind, EventKind

__all__ = ["RsiLink"]

_log = logging.getLogger("teleweld.service")

_IPOC = re.compile(rb"<IPOC>\s*(\d{1,20})\s*</IPOC>", re.IGNORECASE)
_DELAY = re.compile(rb"<Delay\s+D\s*=\s*[\"'](\d{1,18})[\"']", re.IGNORECASE)
_RECV_BYTES = 65536
_MAX_DRAIN = 256
_CLASSIFY_SKIPPED = 4
_LOG_EVERY_NS = 1_000_000_000
_CYCLE_CHECK_EVERY = 64
_JOINT_TOTAL_DEG = 170.0
STALE_DELAY = 25
"""Late replies a robot may have counted at its session's first packet (100 ms at 4 ms)."""


class RsiLink:
    """A KUKA RSI robot on a bound UDP socket.

    Parameters
    ----------
    sock : socket.socket
        The bound RSI socket (made non-blocking here).
    config : RsiConfig
        The robot's RSI configuration (Cartesian ``RKorr`` or joint ``AK``).
    cycle_time : float
        The robot's configured cycle (s).
    limits : CorrectionLimits, optional
        Correction limits of the reply (Cartesian, also in joint mode).
    ramp : CorrectionRamp, optional
        Speed and change-of-speed limits of the Cartesian correction (the reply's in
        Cartesian mode, the cell's offset before the joint corrector in joint mode); the
        service builds it from its ``[limits]`` (:class:`~teleweld.control.MotionLimits`).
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
    robot : tuple of (str, int), optional
        The robot's address (port 0: any port of that host); None: handshake.
    handshake : int
        Consecutive good packets that lock an unconfigured robot.
    session_timeout_s : float
        Robot silence that starts a new session (s; more than the robot's late limit).
    pose_tolerance_mm : float
        A reported pose this far (mm, translation) from where the last correction put the
        robot raises the ``robot-pose`` alarm.
    pose_tolerance_deg : float
        The same for its orientation: the angle of the rotation between the reported A B C
        and the commanded ones (deg; wrap-around and equivalent angle sets are no distance).
    joint_tolerance_deg : float
        The same in joint mode (deg, any joint).
    tool : sequence of 6 floats
        The TCP from the flange, X Y Z (mm) A B C (deg) like ``$TOOL`` (``[robot.tool]``):
        joint mode's corrections move this point by the cell's Cartesian command, and the
        pose the cell sees is this point's (default: the flange).
    kinematics : RobotKinematics, optional
        The robot's model for joint mode, instead of the KR 6 R900 sixx with ``tool``.
    """

    def __init__(
        self,
        sock: socket.socket,
        config: RsiConfig,
        *,
        cycle_time: float = 0.004,
        limits: CorrectionLimits | None = None,
        ramp: CorrectionRamp | None = None,
        mode: str = "absolute",
        precision: int = 4,
        values: dict[str, object] | None = None,
        max_packet: int = 4096,
        clock=time.perf_counter_ns,
        robot: tuple[str, int] | None = None,
        handshake: int = 3,
        session_timeout_s: float = 0.5,
        pose_tolerance_mm: float = 20.0,
        pose_tolerance_deg: float = 10.0,
        joint_tolerance_deg: float = 10.0,
        tool: Sequence[float] = (0.0,) * 6,
        kinematics: Any = None,
    ) -> None:
        self.sock = sock
        sock.setblocking(False)
        self.correction = find_correction(config)
        self.joint = self.correction.kind == "joint"
        self._kinematics = kinematics
        rsi_limits, rsi_ramp = limits, ramp
        self._cart: CorrectionLimiter | None = None
        if self.joint:
            self._cart = CorrectionLimiter(limits, ramp, precision=precision)
            rsi_limits, rsi_ramp = _joint_limits(cycle_time), None
            if kinematics is None:
                from teleweld.robot import RobotKinematics

                self._kinematics = RobotKinematics(tool=tool)
            elif any(tool):
                raise ValueError("give the tool frame in the kinematics or as tool, not both")
        # the guard's IPOC advance per cycle until the session has measured it: the configured
        # cycle in ms (KUKA's IPOC), the tighter guess (a smaller one learned later only widens)
        default_unit = max(1, round(cycle_time * 1e3))
        self.responder = RsiResponder(
            config,
            limits=rsi_limits,
            ramp=rsi_ramp,
            mode=mode,  # type: ignore[arg-type]
            precision=precision,
            values=values,  # type: ignore[arg-type]
            correction=self.correction,
            ipoc_unit=default_unit,
        )
        self._default_unit = default_unit
        self.session = RobotSession(
            cycle_time=cycle_time, robot=robot, handshake=handshake, timeout_s=session_timeout_s
        )
        self._absolute = mode == "absolute"
        # the robot's configuration promises <Delay>: in absolute mode a session that starts
        # without one cannot be told from one still running an earlier correction
        self._needs_delay = self._absolute and any(e.tag == "DEF_Delay" for e in config.send)
        self._cycle_ns = round(cycle_time * 1e9)
        self._cycle_s = cycle_time
        self._max_packet = max_packet
        self._clock = clock
        self._poll = select.poll()
        self._poll.register(sock, select.POLLIN)
        self._counters = LinkCounters()
        self._pose_tol = pose_tolerance_mm
        self._angle_tol = pose_tolerance_deg
        self._joint_tol = joint_tolerance_deg
        self._origin: tuple[float, ...] | None = None
        self._corrector: Any = None
        self._joint_pose: tuple[float, ...] | None = None
        self._joint_refusal = ""
        self._joint_refused = 0
        self._stale = ""
        self._unanswered = 0
        self._last_late = False
        self._locking = False
        self._accepted_n = 0
        self._logged: dict[str, int] = {}
        self._foreign_seen = 0
        self._foreign_last = ""
        self._cycle_text = ""
        self._zeros = (0.0,) * 6

    def counters(self) -> LinkCounters:
        """The link's counters (one object, updated in place)."""
        return self._counters

    # -- receive ------------------------------------------------------------------------------

    def receive(self, timeout_s: float) -> LinkPacket | None:
        """The locked robot's newest good ``<Rob>`` packet, or None after ``timeout_s``."""
        clock = self._clock
        deadline = clock() + round(timeout_s * 1e9)
        wait_ms = timeout_s * 1e3
        while True:
            if not self._poll.poll(wait_ms):
                if self.session.release_if_silent(clock()):
                    robot = _address(self.session.released)
                    _log.warning("the robot at %s is silent: its lock is released", robot)
                return None
            packet = self._take()
            if packet is not None:
                return packet
            wait_ms = (deadline - clock()) / 1e6
            if wait_ms <= 0:
                return None

    @property
    def robot(self) -> tuple | None:
        """The locked robot's address, or None."""
        return self.session.locked

    def _take(self) -> LinkPacket | None:
        """Drain the socket; the robot's newest good packet as a LinkPacket, if any."""
        sock, counters, clock, session = self.sock, self._counters, self._clock, self.session
        mine: list[tuple[bytes, tuple, int, RobotPacket | None]] = []
        for _ in range(_MAX_DRAIN):
            try:
                data, sender = sock.recvfrom(_RECV_BYTES)
            except BlockingIOError:
                break
            except OSError as exc:  # e.g. ICMP errors surfacing on the socket
                _log.debug("RSI socket: %s", exc)
                break
            t_ns = clock()
            counters.packets += 1
            who = session.classify(sender)
            if who is None:
                parsed = self._offer(data, sender, t_ns)
                if parsed is None:
                    continue
                mine.append((data, sender, t_ns, parsed))
            elif who:
                mine.append((data, sender, t_ns, None))
            else:
                self._foreign(sender, t_ns)
        return self._newest(mine) if mine else None

    def _newest(
        self, mine: list[tuple[bytes, tuple, int, RobotPacket | None]]
    ) -> LinkPacket | None:
        refused: tuple[RsiPacketError, bytes, tuple] | None = None
        for i in range(len(mine) - 1, -1, -1):
            data, sender, t_ns, parsed = mine[i]
            if parsed is None:
                try:
                    parsed = parse_robot_packet(data, max_size=self._max_packet)
                except RsiPacketError as exc:
                    self._refused(exc, sender, t_ns)
                    refused = refused or (exc, data, sender)
                    continue
            self._skipped(mine, i)
            return self._accepted(
                parsed, sender, t_ns, fresh=mine[i][3] is not None, older=mine[:i]
            )
        if refused is not None and refused[0].reason == "bad-value":
            self._hold_bad(refused[1], refused[2])
        return None

    def _skipped(self, mine: list[tuple[bytes, tuple, int, RobotPacket | None]], i: int) -> None:
        """The robot's packets older than the one answered: superseded, or refused.

        The newest few are still parsed so a bad one is counted by its reason; beyond that
        (a burst) they count as superseded unparsed, so a burst costs no parsing. Each
        one's ``<Delay>`` is told to the reply guard (whether the robot applied a reply,
        when a forger's packet with the same IPOC was answered instead; unparsed: read by
        :func:`_report_unparsed`).
        """
        counters, guard = self._counters, self.responder.guard
        for j in range(i):
            data, sender, t_ns, parsed = mine[j]
            if parsed is None and j >= i - _CLASSIFY_SKIPPED:
                try:
                    parsed = parse_robot_packet(data, max_size=self._max_packet)
                except RsiPacketError as exc:
                    self._refused(exc, sender, t_ns)
                    continue
            if guard is not None:  # what it says of late replies
                if parsed is not None:
                    guard.report(parsed.ipoc, parsed.delay)
                else:
                    _report_unparsed(guard, data)
            counters.superseded += 1
            counters.own_late += 1

    def _offer(self, data: bytes, sender: tuple, t_ns: int) -> RobotPacket | None:
        """A would-be robot's packet: the handshake; the packet itself once it locks."""
        try:
            packet = parse_robot_packet(data, max_size=self._max_packet)
        except RsiPacketError as exc:
            self._refused(exc, sender, t_ns)
            return None
        if self.session.offer(sender, packet.ipoc, t_ns):
            _log.info("%s", self.session.lock_text())
            self._locking = True
            return packet
        self._counters.handshake += 1
        if _stale_text(packet.delay, self._needs_delay):  # zero would be a jump: not answered
            self._unanswered += 1
            return None
        self._send(self.responder.builder.build(packet.ipoc_text, self._zeros), sender)
        return None

    def _foreign(self, sender: tuple, t_ns: int) -> None:
        self._counters.foreign += 1
        count = self.session.count_foreign(sender)
        self._foreign_last = f"{sender[0]}:{sender[1]}"
        self._rate_log(
            self._foreign_last,
            t_ns,
            "<Rob> packet from %s refused: not the robot (%s); %d from it so far",
            sender,
            self.robot,
            count,
        )

    def _rate_log(self, key: str, t_ns: int, message: str, *args: object) -> None:
        last = self._logged.get(key)
        if last is not None and t_ns - last < _LOG_EVERY_NS:
            return
        if last is None and len(self._logged) >= 256:
            self._logged.clear()
        self._logged[key] = t_ns
        _log.warning(message, *args)

    def _refused(self, exc: RsiPacketError, sender: tuple, t_ns: int) -> None:
        self._counters.refuse(exc.reason)
        self._rate_log(
            f"{exc.reason}@{sender}", t_ns, "<Rob> packet from %s refused (%s)", sender, exc
        )

    def _hold_bad(self, data: bytes, sender: tuple) -> None:
        found = _IPOC.findall(data)
        if len(found) == 1:
            self._ipoc_unit()
            self._send(self.responder.hold(found[0].decode(), int(found[0])), sender)
            self._counters.held += 1

    # -- one accepted packet ---------------------------------------------------------------------

    def _accepted(
        self,
        packet: RobotPacket,
        sender: tuple,
        t_ns: int,
        *,
        fresh: bool,
        older: Sequence[tuple[bytes, tuple, int, RobotPacket | None]] = (),
    ) -> LinkPacket:
        counters, session = self._counters, self.session
        locking, self._locking = self._locking, False
        step = session.step if fresh else session.advance(packet.ipoc, t_ns, packet.delay)
        if step.gap:
            counters.sequence_gaps += 1
        far = ""
        if locking:  # the lock's packet, or a newer one of the same robot queued with it
            reason = step.new_session = "handshake"
        else:
            reason = step.new_session
            far = "" if reason else self._far(packet)
        alarms: list[tuple[AlarmKind, str]] = []
        events: list[tuple[EventKind, str]] = []
        if far:  # the robot still runs RSI: zeroing its correction would be the jump
            alarms.append(
                (
                    AlarmKind.ROBOT_POSE,
                    f"the robot reports a pose away from its command: {far}; the correction "
                    "goes on within its limits",
                )
            )
        if step.resumed and not reason:
            _log.warning("%s; its correction goes on within its limits", step.resumed)
            events.append((EventKind.ROBOT, f"{step.resumed}; its correction goes on"))
        if reason:
            self._new_session(packet, _first_delay(packet, older, self._max_packet))
            if reason == "handshake":
                events.append((EventKind.ROBOT, session.lock_text()))
            if reason != "handshake" or session.session > 1:  # locked again after silence
                counters.sessions += 1
                message = (
                    f"new robot session: {reason}; starting again from the robot's pose with "
                    "zero correction"
                )
                _log.warning("%s", message)
                alarms.append((AlarmKind.ROBOT_RESTART, message))
        elif self._joint_refusal and packet.aipos is not None:
            # refused joints at the session's start: only holds went out, so the robot
            # still stands at its start and a later packet's AIPos may seed the session
            self._joint_start(packet)
            if self._cart is not None and self._corrector is not None:
                self._cart.reset()  # the cell's offset starts from zero with the corrector
        if self._joint_refusal:
            alarms.append((AlarmKind.ROBOT_POSE, self._joint_refusal))
        if self._stale:
            alarms.append((AlarmKind.ROBOT_RESTART, self._stale))
        self._late(packet, step.cycles, bool(reason), t_ns)
        self._accepted_n += 1
        if self._accepted_n % _CYCLE_CHECK_EVERY == 0:
            self._cycle_text = session.cycle_alarm()
        if self._cycle_text:
            alarms.append((AlarmKind.ROBOT_CYCLE, self._cycle_text))
        if counters.foreign != self._foreign_seen:
            self._foreign_seen = counters.foreign
            alarms.append(
                (
                    AlarmKind.FOREIGN_PACKETS,
                    f"{counters.foreign} <Rob> packets from other senders than the robot "
                    f"(last {self._foreign_last}) refused, none answered",
                )
            )
        pose = self._joint_pose if self.joint else (packet.rist or packet.rsol)
        return LinkPacket(
            step.t,
            t_ns,
            pose,
            counters.robot_late,
            sender,
            packet.ipoc,
            packet,
            session.session,
            tuple(alarms),
            tuple(events),
        )

    def _far(self, packet: RobotPacket) -> str:
        """Why the robot is not where the last correction put it (``""``: it is)."""
        origin = self._origin
        if origin is None:
            return ""
        held = self.responder.limiter.offset
        if self.joint:
            joints = packet.aipos
            if joints is None:
                return ""
            worst = max(abs(joints[i] - origin[i] - held[i]) for i in range(6))
            if worst > self._joint_tol:
                return f"its joints are {worst:.1f} deg from where the last correction put them"
            return ""
        pose = packet.rist or packet.rsol
        if pose is None:
            return ""
        d = math.hypot(
            pose[0] - origin[0] - held[0],
            pose[1] - origin[1] - held[1],
            pose[2] - origin[2] - held[2],
        )
        turn = kuka_angle_between(
            pose[3:6], (origin[3] + held[3], origin[4] + held[4], origin[5] + held[5])
        )
        far = []
        if d > self._pose_tol:
            far.append(f"its pose is {d:.1f} mm from where the last correction put it")
        if turn > self._angle_tol:
            far.append(f"its orientation is {turn:.1f} deg from where the last correction put it")
        return "; ".join(far)

    def _new_session(self, packet: RobotPacket, first_delay: int | None) -> None:
        """Zero correction from the robot's reported pose (joints, in joint mode).

        ``first_delay`` is the ``<Delay>`` of the session's first packet read (see
        :func:`_first_delay`): what the robot had counted before this service could answer.
        """
        self._stale = _stale_text(first_delay, self._needs_delay)
        if self._stale:
            _log.warning("%s", self._stale)
        self.responder.limiter.reset()
        self.responder.reset_sent()
        if self.responder.guard is not None:
            self.responder.guard.reset(self.session.ipoc_step or self._default_unit)
        self.responder.last_wire = self._zeros
        self.responder.last = None
        self._last_late = False
        if self._cart is not None:
            self._cart.reset()
        if self.joint:
            self._joint_start(packet)
            return
        pose = packet.rist or packet.rsol
        self._origin = None if pose is None else tuple(float(v) for v in pose)

    def _joint_start(self, packet: RobotPacket) -> None:
        """Seed the joint corrector from the packet's ``AIPos``, if the cell can drive from it.

        Joints the kinematics refuses to start from (a singularity, beyond a limit switch,
        an absurd angle) leave the session without a corrector: every reply holds (zero
        joint correction from the session's start, where the robot stands), the refusal is
        counted and named in :attr:`_joint_refusal` (the ``robot-pose`` alarm), and a later
        packet tries again. A robot packet never raises out of the link.
        """
        from teleweld.robot import JointCorrector

        self._origin, self._corrector, self._joint_pose = None, None, None
        self._joint_refusal = ""
        joints = packet.aipos
        if joints is None:
            return
        try:
            corrector = JointCorrector(self._kinematics, joints, cycle_time=self._cycle_s)
        except ValueError as exc:
            self._joint_refused += 1
            problem = str(exc).split("]: ", 1)[-1]
            shown = ", ".join(f"A{i + 1} = {v:.1f}" for i, v in enumerate(joints))
            self._joint_refusal = (
                f"the robot reports joints {shown} deg: {problem}; the cell will not command "
                "it (zero joint correction, the robot holds where it is) until it reports "
                "joints clear of singularities and limit switches"
            )
            return
        self._corrector = corrector
        self._joint_pose = tuple(float(v) for v in corrector.start_pose)
        self._origin = tuple(float(v) for v in joints)

    def _late(self, packet: RobotPacket, cycles: int, new: bool, t_ns: int) -> None:
        """The robot's Delay as a bounded counter; what it says about the last reply."""
        counters = self._counters
        increase = self.session.delay(packet.delay, cycles)
        if increase is not None:
            counters.robot_late = (counters.robot_late or 0) + increase
        elif packet.delay is not None:
            counters.delay_refused += 1
            self._rate_log(
                "delay",
                t_ns,
                "the robot's <Delay D=%r> refused: not a count of late replies that can "
                "follow %r in %d cycle(s)",
                packet.delay,
                self.session.last_delay,
                cycles,
            )
        if new:
            return
        unconfirmed = (
            increase is None or increase > 0 if packet.delay is not None else self._last_late
        )
        if unconfirmed:
            self.responder.limiter.keep_unconfirmed()
            if self._cart is not None:
                self._cart.keep_unconfirmed()

    # -- reply ----------------------------------------------------------------------------------

    def reply(self, packet: LinkPacket, correction: Sequence[float]) -> str:
        """Answer with the total correction; returns the limit that capped it, or ``""``."""
        responder = self.responder
        drive = ""
        self._ipoc_unit()
        if self._cart is not None:
            corrector = self._corrector
            if corrector is None:  # no AIPos (or refused joints): nothing to correct from
                self.hold(packet)
                return "joint start unknown"
            guard = responder.guard
            if guard is not None and guard.sent_for(packet.raw.ipoc) is not None:
                # an IPOC answered before: the joints sent for it, the corrector not stepped
                data = responder.respond(packet.raw, self._zeros)
                cart = responder.last
            else:
                offset = self._cart.limit(correction)
                joints = corrector.update(offset.offset)
                if corrector.stop is not None:
                    drive = f"joint drive ({corrector.stop.reason})"
                data = responder.respond(packet.raw, joints)
                cart = offset
        else:
            data = responder.respond(packet.raw, correction)
            cart = responder.last
        self._send(data, packet.sender)
        self._last_late = self._clock() - packet.t_recv_ns > self._cycle_ns
        if self._last_late:
            self._counters.own_late += 1
        if cart is not None and cart.clamped_total:
            return "total"
        if cart is not None and cart.clamped_step:
            return "per-cycle step"
        if cart is not None and cart.ramped:
            return "ramp"
        return drive

    def hold(self, packet: LinkPacket) -> None:
        """Answer without a new correction: the last one (absolute) or zero change."""
        self._ipoc_unit()
        raw = packet.raw
        self._send(self.responder.hold(raw.ipoc_text, raw.ipoc, raw.delay), packet.sender)

    def _ipoc_unit(self) -> None:
        """The reply guard counts robot cycles in the session's measured IPOC advance."""
        guard, step = self.responder.guard, self.session.ipoc_step
        if guard is not None and step is not None and guard.unit != step:
            guard.unit = step

    def _send(self, reply: bytes, sender: tuple) -> None:
        if self._stale:  # a robot in an earlier RSI session: never commanded
            self._unanswered += 1
            return
        try:
            self.sock.sendto(reply, sender)
        except OSError as exc:
            _log.debug("RSI reply not sent: %s", exc)
            return
        self._counters.replies += 1

    def describe(self) -> dict[str, Any]:
        """The robot link's session facts, for the service's summary."""
        s, guard = self.session, self.responder.guard
        return {
            "robot": None if s.locked is None else _address(s.locked),
            "released": None if s.released is None else _address(s.released),
            "correction": f"{self.correction.element} ({self.correction.kind})",
            "tool": None if self._kinematics is None else list(self._kinematics.tool),
            "sessions": s.session,
            "ipoc_step": s.ipoc_step,
            "cycle_ms": None if s.cycle_estimate is None else round(s.cycle_estimate * 1e3, 4),
            "foreign": dict(s.foreign),
            "delay_refused": self._counters.delay_refused,
            "joints_refused": self._joint_refused,
            "resumed": s.resumed,
            "delay_resyncs": s.delay_resyncs,
            "unanswered_stale": self._unanswered,
            # replies the robot-clock step rule changed: forged or repeated IPOCs (a genuine
            # robot's stream: 0), and those without a common point (a changed IPOC advance)
            "ipoc_clamped": 0 if guard is None else guard.clamped,
            "ipoc_conflicts": 0 if guard is None else guard.conflicts,
            # packets with an IPOC a genuine robot does not send (repeated, back, off its
            # grid): a forger suspected, whose packets' <Delay> is then not believed
            "ipoc_suspected": 0 if guard is None else guard.suspected,
            # replies kept for IPOCs forged ahead of the robot, forgotten and answered anew
            "ipoc_renewed": 0 if guard is None else guard.renewed,
        }


def _report_unparsed(guard: Any, data: bytes) -> None:
    """A burst's older packet, not parsed: its IPOC and ``<Delay>`` if each is there once.

    Only for the reply guard's late counts, where one more count can only withhold a
    confirmation (never make one), so a forged or garbled one costs at most a tighter step.
    """
    ipocs, delays = _IPOC.findall(data), _DELAY.findall(data)
    if len(ipocs) == 1 and len(delays) == 1:
        guard.report(int(ipocs[0]), int(delays[0]))


def _first_delay(
    packet: RobotPacket,
    older: Sequence[tuple[bytes, tuple, int, RobotPacket | None]],
    max_packet: int,
) -> int | None:
    """The robot's late count at the first of its packets queued with ``packet``.

    A session's first packets may be read together (the service busy or descheduled as
    RSI started, a catch-up burst): each one before the newest went unanswered, so the
    newest has counted them all as late, and its ``<Delay>`` says nothing about whether
    the robot had counted late replies *before* this service could answer it. The oldest
    well-formed packet of the robot queued with it does (read only at a session's start;
    without one, or without a ``<Delay>`` in it, the newest's).
    """
    for data, _sender, _t, parsed in older:
        if parsed is None:
            try:
                parsed = parse_robot_packet(data, max_size=max_packet)
            except RsiPacketError:
                continue
        if parsed.delay is not None and packet.delay is not None:
            return min(parsed.delay, packet.delay)
        break
    return packet.delay


def _stale_text(delay: int | None, needed: bool = False) -> str:
    """Why a robot starting a session with this ``<Delay>`` is in an earlier one (or ``""``).

    A fresh RSI start has counted no late replies; a robot that has counted more than
    :data:`STALE_DELAY` before this service's first answer kept running RSI without one
    (the service restarted under it, or the robot's late limit exceeds the silence), with
    a correction this service does not know: zero (absolute) would be a jump. With
    ``needed`` (absolute mode, a configuration whose SEND has ``DEF_Delay``) a session's
    first packet without ``<Delay>`` cannot be judged, and is treated alike.
    """
    if delay is None and needed:
        return (
            "the robot's packets carry no <Delay> although its RSI configuration sends "
            "DEF_Delay: this service cannot tell whether it is still in an earlier RSI session "
            "with a correction this service does not know, so it is not answered; make the "
            "[rsi] config the robot's own RSI_EthernetConfig.xml"
        )
    if delay is None or delay <= STALE_DELAY:
        return ""
    return (
        f"the robot is still in an earlier RSI session (it has counted {delay} late replies "
        "already) with a correction this service does not know: it is not answered; stop "
        "RSI on the robot and start it again"
    )


def _joint_limits(cycle_time: float) -> CorrectionLimits:
    """AK limits: each joint at most its rated speed per cycle, ±170 deg in total."""
    from teleweld.robot import KR6_R900_SPEED_DEG_S

    return CorrectionLimits(
        total=_JOINT_TOTAL_DEG, step=tuple(v * cycle_time for v in KR6_R900_SPEED_DEG_S)
    )


def _address(sender: tuple | None) -> str:
    """A robot's UDP address as ``host:port`` (``[host]:port`` for IPv6)."""
    if sender is None:
        return "none"
    host, port = sender[0], sender[1]
    return f"[{host}]:{port}" if ":" in str(host) else f"{host}:{port}"
