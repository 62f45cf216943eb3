"""The seam between the cell and a robot: :class:`RobotLink`, any protocol behind it.

A link owns the robot's transport and protocol (sockets, parsing, replies, the
protocol's bookkeeping); the cell sees only :class:`LinkPacket` objects and answers each
with a correction. The service loop is ``receive → CellCycle.update → reply`` over any
object that has these four methods (KUKA RSI: :class:`teleweld.service.RsiLink`; a file
replay: :class:`ScriptedLink`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

__all__ = ["LinkCounters", "LinkPacket", "RobotLink"]


@dataclass(slots=True)
class LinkPacket:
    """One packet from the robot, as the cell needs it.

    Attributes
    ----------
    t : float
        The robot's clock at this packet (s; for RSI, from the IPOC), monotonic.
    t_recv_ns : int
        When the packet was received, on the caller's monotonic clock (ns).
    pose : tuple of 6 floats or None
        The pose the robot reports (actual, else setpoint), if any.
    late : int or None
        The robot's own count of late replies, if it reports one.
    sender : tuple
        The sender's address (host, port): a link locks to one robot by it.
    sequence : int
        The protocol's packet number (RSI: the IPOC).
    raw : object
        Whatever the link needs to reply (RSI: the parsed ``<Rob>``).
    session : int
        The robot session this packet belongs to (1 from the first locked packet on; 0 for
        links without sessions). A change means the robot restarted: the link's correction
        is zero again and the cell starts again from :attr:`pose`.
    alarms : tuple of (AlarmKind, str)
        Conditions the link sees at this packet (a new session, a robot cycle that differs
        from the configured one, foreign senders), for the cell's alarm book.
    events : tuple of (EventKind, str)
        What happened once at this packet (the link locked to a robot).
    """

    t: float
    t_recv_ns: int
    pose: tuple[float, ...] | None
    late: int | None
    sender: tuple[Any, ...]
    sequence: int
    raw: Any = None
    session: int = 0
    alarms: tuple[tuple[Any, str], ...] = ()
    events: tuple[tuple[Any, str], ...] = ()


@dataclass
class LinkCounters:
    """What a link counted (updated in place; read with :meth:`RobotLink.counters`).

    Attributes
    ----------
    packets : int
        Datagrams received (good, bad and superseded).
    replies : int
        Replies sent (including holds).
    held : int
        Bad packets answered with a hold (the last correction again).
    superseded : int
        Good packets skipped because a newer one was waiting.
    own_late : int
        Replies the link knows were late (sent after one cycle, or superseded).
    robot_late : int or None
        The increase of the robot's own late count, if it reports one.
    sequence_gaps : int
        Packets whose sequence did not follow the previous one's.
    malformed : int
        Packets refused.
    malformed_reasons : dict of str to int
        Refused packets by reason.
    foreign : int
        Packets from other senders than the locked robot (never answered).
    handshake : int
        Packets of a would-be robot answered with zero correction before the lock.
    sessions : int
        New robot sessions after the first (restarts).
    delay_refused : int
        ``<Delay>`` values not believed (not a count that can follow the last one).
    """

    packets: int = 0
    replies: int = 0
    held: int = 0
    superseded: int = 0
    own_late: int = 0
    robot_late: int | None = None
    sequence_gaps: int = 0
    malformed: int = 0
    malformed_reasons: dict[str, int] = field(default_factory=dict)
    foreign: int = 0
    handshake: int = 0
    sessions: int = 0
    delay_refused: int = 0

    @property
    def late(self) -> int:
        """The robot's late count if it reports one, else the link's own."""
        return self.robot_late if self.robot_late is not None else self.own_late

    def refuse(self, reason: str) -> None:
        """Count one refused packet."""
        self.malformed += 1
        self.malformed_reasons[reason] = self.malformed_reasons.get(reason, 0) + 1


@runtime_checkable
class RobotLink(Protocol):
    """A robot behind a protocol: receive the robot's newest packet, reply, hold, count."""

    def receive(self, timeout_s: float) -> LinkPacket | None:
        """The newest good packet, or None after ``timeout_s`` without one.

        Only the robot the link serves counts: other senders' packets are counted as foreign
        and never returned or answered. The robot's older queued packets are superseded
        (their replies could only be late); bad packets are counted in :meth:`counters`
        (and answered with a hold where the protocol allows), never returned.
        """
        ...

    def reply(self, packet: LinkPacket, correction: Sequence[float]) -> str:
        """Answer ``packet`` with the total correction from the start pose (6 floats).

        Returns the name of the link's own limit that capped it (``""`` when none).
        """
        ...

    def hold(self, packet: LinkPacket) -> None:
        """Answer ``packet`` without a new correction (the robot keeps where it is)."""
        ...

    def counters(self) -> LinkCounters:
        """The link's counters (the same object, updated in place)."""
        ...
