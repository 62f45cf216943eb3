"""Alarms as conditions: raised while present, one record when they start and when they clear.

A cycle calls :meth:`AlarmBook.raise_alarm` every cycle its condition holds. The book emits
one *raised* :class:`AlarmRecord` when a condition starts, counts re-occurrences while it is
active (no flood: a limiter that clamps on and off is one alarm with a count), and emits one
*cleared* record once the condition has been absent for ``clear_after_s``. All times are the
cell's one time base, set by the owner with :meth:`AlarmBook.tick`.
"""

from __future__ import annotations

from dataclasses import dataclass

from teleweld.wire import ALARM_SEVERITY, AlarmKind, Severity

__all__ = ["AlarmBook", "AlarmRecord"]


@dataclass(frozen=True, slots=True)
class AlarmRecord:
    """A condition that was raised or cleared.

    Attributes
    ----------
    t : float
        Cell time of this record (s): when it was raised, or when it cleared.
    kind : AlarmKind
        The condition.
    severity : Severity
        Its severity (:data:`teleweld.wire.ALARM_SEVERITY`).
    message : str
        What happened and what the cell does about it (the first occurrence's words).
    active : bool
        True when raised, False when cleared.
    count : int
        Occurrences while active (1 when raised; the total when cleared).
    first_t : float
        When the condition was first raised (s).
    """

    t: float
    kind: AlarmKind
    severity: Severity
    message: str
    active: bool
    count: int
    first_t: float


class _Condition:
    __slots__ = ("count", "first", "last", "message")

    def __init__(self, t: float, message: str) -> None:
        self.first = self.last = t
        self.count = 1
        self.message = message


class AlarmBook:
    """The active alarm conditions of a cell, and what changed this cycle.

    Parameters
    ----------
    cycle_time : float
        The owner's cycle (s): a condition absent for more than one cycle and raised again
        counts as a new occurrence.
    clear_after_s : float
        How long a condition must be absent before it clears (s).
    """

    def __init__(self, cycle_time: float, clear_after_s: float = 0.5) -> None:
        if not (cycle_time > 0 and clear_after_s >= 0):
            raise ValueError(
                f"cycle_time must be > 0 and clear_after_s >= 0, got {cycle_time!r}, "
                f"{clear_after_s!r}"
            )
        self.cycle_time = cycle_time
        self.clear_after_s = clear_after_s
        self.t = 0.0
        self._active: dict[AlarmKind, _Condition] = {}
        self.changes: list[AlarmRecord] = []
        """Records raised or cleared since the last :meth:`tick`."""
        self.raised: dict[AlarmKind, int] = {}
        """How often each kind was raised (rising edges, over the book's life)."""

    def tick(self, t: float) -> None:
        """Start a cycle at cell time ``t``: forget last cycle's changes."""
        self.t = t
        self.changes.clear()

    def raise_alarm(self, kind: AlarmKind, message: str) -> None:
        """The condition ``kind`` holds now (call every cycle it does)."""
        t = self.t
        condition = self._active.get(kind)
        if condition is None:
            self._active[kind] = _Condition(t, message)
            self.raised[kind] = self.raised.get(kind, 0) + 1
            self.changes.append(AlarmRecord(t, kind, ALARM_SEVERITY[kind], message, True, 1, t))
            return
        if t - condition.last > 1.5 * self.cycle_time:
            condition.count += 1
        condition.last = t

    def expire(self) -> None:
        """End a cycle: clear conditions absent for longer than ``clear_after_s``."""
        if not self._active:
            return
        limit = self.t - self.clear_after_s - 1e-9  # "absent longer than", not float noise
        for kind in [k for k, c in self._active.items() if c.last < limit]:
            self.clear_alarm(kind)

    def clear_alarm(self, kind: AlarmKind) -> None:
        """The condition ``kind`` has gone (no-op if it was not active)."""
        condition = self._active.pop(kind, None)
        if condition is not None:
            self.changes.append(
                AlarmRecord(
                    self.t,
                    kind,
                    ALARM_SEVERITY[kind],
                    condition.message,
                    False,
                    condition.count,
                    condition.first,
                )
            )

    def is_active(self, kind: AlarmKind) -> bool:
        """Whether ``kind`` is active."""
        return kind in self._active

    @property
    def active(self) -> tuple[AlarmKind, ...]:
        """The active conditions, in the order they were raised."""
        return tuple(self._active)
