"""Who the robot is and which session it is in: lock, handshake, restarts, cycle, ``Delay``.

Socket- and parser-free bookkeeping behind :class:`~teleweld.service.RsiLink`, on the
caller's monotonic clock (ns):

* **Lock.** The link serves one robot: the configured address (a host, and a port unless
  it is 0), or the first sender whose ``handshake`` consecutive well-formed packets carry an
  IPOC advancing by 1 to 1000 ms each. Anyone else is *foreign*: counted per sender (a
  bounded table; the rest under ``"other"``), never answered.
* **Session.** A locked robot starts a new session only after it was silent for longer
  than ``timeout_s``, which must exceed the robot's own late limit (KUKA: 100 late replies
  × 4 ms): only a robot that silent has stopped RSI and dropped its correction. An IPOC that
  goes back or jumps without such a silence is counted (``out_of_sequence``) and the
  session goes on (answering zero correction to a robot that still holds its last one
  would be a jump); a pose far from the last command is an alarm, not a new session. A
  silent robot that was not configured by address loses its lock, so a restarted
  controller on a new port can lock again; the same address back again is locked at once
  and its packet judged as its session's next (still running, or a new session).
* **Time.** A packet's time is the robot's own (its IPOC: ms, or cycles of the configured
  length when the IPOC counts cycles), **but never ahead of the measured clock**
  (``perf_counter_ns`` at arrival) by more than two cycles: the offset ``arrival − robot
  time`` may fall by at most 1 % of the elapsed time (latency varies from packet to packet;
  a sender whose IPOC runs faster than real time shows as a falling trend, and from then
  on real time rules). An honest robot's packets are thus exactly one cycle apart (the cell
  is deterministic, replayable); a 2.76 ms sender claiming 4 ms gets real time, and the
  cell's controller, which steps at most once per packet and only when its next step is
  due on this time, moves no faster than its limits in mm/s. The robot's cycle is also
  measured on the clock: the time its last 512 IPOC steps took (arrival to arrival, a
  packet whose IPOC advanced by n steps counting n; a silence beyond ``timeout_s`` left
  out), divided by 512; one differing by more than 20 % from the configured one is a
  condition the cell raises as an alarm naming both. The IPOC's own step is learnt in the
  handshake: ``cycle_time`` in ms (KUKA), or 1 (a cycle counter, as FZI's simulator sends).
* **Delay.** The robot's late count is believed only as a monotonic counter that grows by
  at most the robot cycles elapsed since its previous packet; anything else is refused
  and counted (one ``<Delay D="1e18">`` cannot make it look stopped, one ``D="0"`` cannot
  make every genuine value after it look refused): a refused value starts a second track,
  believed once :data:`DELAY_RESYNC` packets in a row follow it.
* **Still running.** A silence beyond ``timeout_s`` after which the robot's IPOC is the
  very next one, or its late count went on rising through the silence, is no restart:
  the robot still holds its correction, and the session goes on (``resumed``).
"""

from __future__ import annotations

import math
from collections import deque

__all__ = ["DELAY_RESYNC", "RobotSession", "SessionStep"]

DELAY_RESYNC = 8
"""Consecutive packets whose ``<Delay>`` follows a refused value that make it the count."""

_MAX_IPOC_STEP_MS = 1000
_MAX_FOREIGN = 64
_CYCLE_TOLERANCE = 0.2
_CYCLE_WINDOW = 512
"""IPOC steps over which the robot's cycle is measured: their total time over their number.

A rate, neither a running mean of the intervals nor their median. A host that held the
service off the CPU for 100 ms reads the robot's queued packets back to back (one long
interval and 25 short ones): a running mean fell to 2.6 ms and raised a false robot-cycle
alarm; the steps' total time is the same as without the stall, and a stall moves it by its
own length over the window's (0.1 s of 2 s, 5 %: a stall must last 0.41 s to reach the 20 %).
The median of the intervals took the typical interval for the rate: a 4 ms robot whose packets
arrive 1 ms and 7 ms apart read 5.9 to 7 ms as soon as the long intervals outnumbered the short
ones (one stall of its sender, one pair read together: false alarm), and a robot sending
every 8 ms on average, four packets 4, 4, 4 and 20 ms apart, read 4 ms (missed alarm).
Judged only once the window is full (2 s at 4 ms, 6 s at 12 ms)."""


class SessionStep:
    """What one locked robot packet means (one object, overwritten per packet).

    Attributes
    ----------
    t : float
        The packet's time on the link's clock (s): measured, bounded, monotonic.
    new_session : str
        Why this packet starts a new session (``""`` when it does not).
    resumed : str
        Why a silence beyond the timeout did not start one: the robot is evidently still
        in its RSI session, holding its correction (``""``: no such silence).
    cycles : int
        Robot cycles since its previous packet (IPOC steps; >= 1).
    gap : bool
        The IPOC did not follow the previous one by one step.
    """

    __slots__ = ("cycles", "gap", "new_session", "resumed", "t")

    def __init__(self) -> None:
        self.t = 0.0
        self.new_session = ""
        self.resumed = ""
        self.cycles = 1
        self.gap = False


class RobotSession:
    """Lock to one robot and follow its sessions (see the module's notes).

    Parameters
    ----------
    cycle_time : float
        The configured robot cycle (s).
    robot : tuple of (str, int), optional
        The robot's address; port 0 accepts any port of that host. None: the first
        sender that completes the handshake.
    handshake : int
        Consecutive good packets that lock an unconfigured robot (>= 1).
    timeout_s : float
        Silence (or an IPOC jump) that starts a new session (s).
    """

    def __init__(
        self,
        *,
        cycle_time: float = 0.004,
        robot: tuple[str, int] | None = None,
        handshake: int = 3,
        timeout_s: float = 0.5,
    ) -> None:
        if not (isinstance(handshake, int) and handshake >= 1):
            raise ValueError(f"handshake must be an integer >= 1, got {handshake!r}")
        if not (math.isfinite(timeout_s) and timeout_s > 0):
            raise ValueError(f"timeout_s must be finite and > 0, got {timeout_s!r}")
        self.cycle_time = cycle_time
        self.configured = robot
        self.handshake = 1 if robot is not None else handshake
        self.timeout_ns = round(timeout_s * 1e9)
        self.out_of_sequence = 0
        """Packets of the locked robot whose IPOC went back or jumped without a silence."""
        self.resumed = 0
        """Silences beyond the timeout after which the robot was still in its session."""
        self.locked: tuple | None = None
        self.session = 0
        self.ipoc_step: int | None = None
        self.foreign: dict[str, int] = {}
        self._intervals: deque[tuple[int, int]] = deque()
        """(ns, IPOC steps) from each packet's arrival to the next one's, the last
        :data:`_CYCLE_WINDOW` steps."""
        self._window_ns = 0
        self._window_steps = 0
        self.step = SessionStep()
        self._cycle_ns = cycle_time * 1e9
        self._candidates: dict[tuple, tuple[int, int, list[int]]] = {}
        self._last_ipoc = 0
        self._last_ns = 0
        self._t = 0.0
        self._last_delay: int | None = None
        self._track: tuple[int, int] | None = None
        self._released: tuple | None = None
        self.delay_resyncs = 0
        """Times the believed late count moved to a consistent second track."""
        self._ipoc_ns = self._robot_ns = 0
        self._floor = 0
        self._slack_ns = round(2 * self._cycle_ns)

    # -- who --------------------------------------------------------------------------------

    def classify(self, sender: tuple) -> bool | None:
        """True: the locked robot; False: foreign; None: may take part in the handshake."""
        if self.locked is not None:
            return sender == self.locked
        if sender == self._released:  # back after a silence: its session decides, no handshake
            self.locked, self._released = sender, None
            return True
        robot = self.configured
        if robot is None:
            return None
        host = sender[0]
        if host.startswith("::ffff:") and "." in host:  # IPv4 behind a dual-stack socket
            host = host[7:]
        if host == robot[0] and robot[1] in (0, sender[1]):
            return None
        return False

    def count_foreign(self, sender: tuple) -> int:
        """Count one foreign packet; returns that sender's count so far."""
        key = f"{sender[0]}:{sender[1]}"
        table = self.foreign
        if key not in table and len(table) >= _MAX_FOREIGN:
            key = "other"
        count = table.get(key, 0) + 1
        table[key] = count
        return count

    @property
    def foreign_packets(self) -> int:
        """Foreign packets counted so far."""
        return sum(self.foreign.values())

    def offer(self, sender: tuple, ipoc: int, t_ns: int) -> bool:
        """One good packet from a would-be robot; True when it completes the handshake."""
        count, last, steps = self._candidates.get(sender, (0, -1, []))
        step = ipoc - last
        if count and 0 < step <= _MAX_IPOC_STEP_MS:
            count, steps = count + 1, [*steps, step]
        else:
            count, steps = 1, []
        if count < self.handshake:
            if sender not in self._candidates and len(self._candidates) >= _MAX_FOREIGN:
                self._candidates.clear()
            self._candidates[sender] = (count, ipoc, steps)
            return False
        self._candidates.clear()
        self.locked, self._released = sender, None
        self.ipoc_step = min(steps) if steps else None
        self._start(ipoc, t_ns)
        self.step.new_session = "handshake"
        return True

    def lock_text(self) -> str:
        """The lock event's words: who, and what its IPOC counts."""
        host, port = self.locked[0], self.locked[1]  # type: ignore[index]
        how = (
            "configured address"
            if self.configured is not None
            else (f"handshake of {self.handshake} packets")
        )
        step = self.ipoc_step
        if step is None:
            ipoc = "IPOC step not yet known"
        elif step == 1:
            ipoc = "IPOC +1 per packet (a cycle counter, as FZI's kuka_rsi_driver simulator sends)"
        else:
            ipoc = f"IPOC +{step} per packet"
        return f"robot locked at {host}:{port} ({how}); {ipoc}"

    # -- a locked packet ----------------------------------------------------------------------

    def _start(self, ipoc: int, t_ns: int) -> None:
        self.session += 1
        self._last_ipoc, self._last_ns = ipoc, t_ns
        self._last_delay, self._track = None, None
        self._ipoc_ns = self._robot_ns = 0
        self._floor = t_ns
        step = self.step
        step.t = self._t = self._t + self.cycle_time
        step.cycles, step.gap = 1, False

    def advance(self, ipoc: int, t_ns: int, delay: int | None = None) -> SessionStep:
        """The time and session meaning of the locked robot's next good packet.

        ``delay`` is the packet's ``<Delay>`` (None: absent); after a silence it tells a
        robot still in its RSI session (late count risen by at most the cycles its IPOC
        advanced) from one that started again.
        """
        step = self.step
        step.new_session = step.resumed = ""
        silent_ns = t_ns - self._last_ns
        delta = ipoc - self._last_ipoc
        known = self.ipoc_step
        if known is None and 0 < delta <= _MAX_IPOC_STEP_MS:
            known = self.ipoc_step = delta
        unit = known or 1
        # IPOC in ms (KUKA), or a cycle counter (step 1): the timeout in the IPOC's units
        jump_limit = self.timeout_ns / 1e6 if unit > 1 else self.timeout_ns / self._cycle_ns
        resumed = ""
        if silent_ns > self.timeout_ns:
            resumed = self._still_running(delta, unit, delay)
        if resumed:
            # silent, but evidently still in its RSI session with its correction: zeroing
            # that would be the jump, so the session goes on (the reply within one step)
            self.resumed += 1
            step.resumed = f"the robot was silent for {silent_ns / 1e6:.0f} ms but {resumed}"
        elif silent_ns > self.timeout_ns:
            # Only a robot that was silent for longer than its own late limit has stopped
            # RSI (and so dropped its correction): then, and only then, a new session.
            if delta <= 0:
                how = f"; its IPOC went from {self._last_ipoc} to {ipoc}"
            elif delta > max(jump_limit, unit):
                how = f"; its IPOC jumped by {delta}"
            else:
                how = ""
            self._start(ipoc, t_ns)
            step.new_session = f"the robot was silent for {silent_ns / 1e6:.0f} ms{how}"
            return step
        if not resumed and (delta <= 0 or delta > max(jump_limit, unit)):
            # An IPOC out of sequence without the silence of a restart (a glitch, a duplicate,
            # a packet forged with the robot's address): the robot still holds its correction,
            # so the session goes on, one cycle on, and the reply stays within one step.
            self.out_of_sequence += 1
            delta = unit
        cycles = max(1, round(delta / unit))
        step.cycles, step.gap = cycles, delta != unit
        # the robot's time from its IPOC (ms, or cycles of the configured length) ...
        if unit > 1:
            self._ipoc_ns += delta * 1_000_000
        else:
            self._ipoc_ns += round(delta * self._cycle_ns)
        # ... never ahead of the measured clock: e = arrival - robot time falls by at most
        # 1 % of the elapsed time (latency varies; a clock running fast shows as a trend)
        e = t_ns - self._ipoc_ns
        floor = self._floor
        floor = max(min(floor, e), floor - silent_ns // 100)
        self._floor = floor
        allowed = t_ns - floor + self._slack_ns
        robot_ns = min(self._ipoc_ns, allowed)
        t = self._t + max(0, robot_ns - self._robot_ns) / 1e9
        self._robot_ns = max(self._robot_ns, robot_ns)
        step.t = self._t = t
        if not resumed:
            self._measure(silent_ns, cycles)
        self._last_ipoc, self._last_ns = ipoc, t_ns
        return step

    def _measure(self, elapsed_ns: int, steps: int) -> None:
        """Add one interval to the cycle's window, dropping what falls out of its steps."""
        window = self._intervals
        window.append((elapsed_ns, steps))
        self._window_ns += elapsed_ns
        self._window_steps += steps
        while self._window_steps - window[0][1] >= _CYCLE_WINDOW:
            old_ns, old_steps = window.popleft()
            self._window_ns -= old_ns
            self._window_steps -= old_steps

    def _still_running(self, delta: int, unit: int, delay: int | None) -> str:
        """Why a robot silent beyond the timeout is still in its RSI session (``""``: not).

        Two signs, either enough: its IPOC is the very next one (the sender's clock stood
        still: a stalled controller or simulator, not a restart, which a KUKA's IPOC clock
        shows as a jump and a simulator as a reset), or its late count went on rising
        through the silence, by at most the cycles the IPOC advanced (RSI kept running and
        counted the replies it missed; a restart starts the count again).
        """
        if delta == unit:
            return f"its IPOC went on by one step ({self._last_ipoc} to {self._last_ipoc + delta})"
        last = self._last_delay
        if delay is not None and last is not None and delta > 0 and last < delay:
            if delay - last <= max(1, round(delta / unit)):
                return f"its late count went on from {last} to {delay}"
        return ""

    def renew(self, reason: str) -> None:
        """Start a new session at the packet just advanced (a reason the link found)."""
        self.session += 1
        self._last_delay, self._track = None, None
        self.step.new_session = reason

    @property
    def last_delay(self) -> int | None:
        """The robot's last believed ``<Delay>`` value."""
        return self._last_delay

    @property
    def released(self) -> tuple | None:
        """The robot whose lock its silence released (until it or another locks), or None."""
        return self._released

    def release_if_silent(self, now_ns: int) -> bool:
        """Unlock a robot that was not configured by address after ``timeout_s`` of silence."""
        if self.locked is None or self.configured is not None:
            return False
        if now_ns - self._last_ns <= self.timeout_ns:
            return False
        self._released, self.locked = self.locked, None
        return True

    def delay(self, value: int | None, cycles: int) -> int | None:
        """The robot's late count's increase at this packet, or None (absent or refused).

        A value is believed when it follows the believed count (grows by at most the
        ``cycles`` since the previous packet). One that does not (lower, or too far on) is
        refused, and starts a second track; when :data:`DELAY_RESYNC` packets in a row
        follow that track, the count evidently started again there (or was misread
        before), and it becomes the believed one. So neither one odd value (a glitch, a
        forged ``D="0"`` or ``D="1e18"``) nor a genuine restart of the count can freeze it.
        """
        if value is None:
            return None
        last = self._last_delay
        if last is None:  # the session's first
            self._last_delay, self._track = value, None
            return 0
        if 0 <= value - last <= cycles:
            self._last_delay, self._track = value, None
            return value - last
        track = self._track
        if track is not None and 0 <= value - track[0] <= cycles:
            if track[1] + 1 >= DELAY_RESYNC:
                self._last_delay, self._track = value, None
                self.delay_resyncs += 1
                return value - track[0]
            self._track = (value, track[1] + 1)
        else:
            self._track = (value, 1)
        return None

    @property
    def cycle_estimate(self) -> float | None:
        """The robot's measured cycle (s): its last IPOC steps' time over their number."""
        if not self._window_steps:
            return None
        return self._window_ns / self._window_steps / 1e9

    def cycle_alarm(self) -> str:
        """Why the robot's cycle differs from the configured one (``""`` when it does not)."""
        c_ms = self.cycle_time * 1e3
        step = self.ipoc_step
        if step is not None and step > 1 and abs(step - c_ms) > _CYCLE_TOLERANCE * c_ms:
            return (
                f"the robot's IPOC advances {step} ms per packet, the configured cycle is "
                f"{c_ms:g} ms (KUKA: IPO_FAST 4 ms, IPO 12 ms)"
            )
        est = self.cycle_estimate
        if est is None or self._window_steps < _CYCLE_WINDOW:
            return ""
        if abs(est - self.cycle_time) <= _CYCLE_TOLERANCE * self.cycle_time:
            return ""
        return (
            f"the robot sends every {est * 1e3:.2f} ms, the configured cycle is {c_ms:g} ms "
            "(KUKA: IPO_FAST 4 ms, IPO 12 ms): motion runs on the measured clock"
        )
