"""The operator's alarm list: one active row per condition, acknowledge, history apart.

The cell's :class:`teleweld.cell.AlarmBook` sends one *raised* record when a condition
starts and one *cleared* record when it has gone (with the count of occurrences). This
module turns that stream into what an operator expects from an alarm system (ISA-18.2 /
IEC 62682 habits):

- one **active** row per condition, with its severity, count, first and last time and
  whether an operator has acknowledged it (the acknowledgement is kept here, in the GUI
  server, so every page shows the same);
- a condition that clears leaves the active list and goes to the **history** (with whether
  it was acknowledged), so the active list only ever shows what is wrong *now*;
- **routine** conditions (the motion limiter's velocity and acceleration clamps, a late
  robot reply) are counted, not alarmed, unless they persist: such a condition becomes an
  active row only when it is still present ``persist_s`` after it started (the cell
  clears a condition ``clear_after_s`` after it was last seen, so a condition not cleared
  by ``first + persist_s + clear_after_s`` has been present after ``first + persist_s``).

Records are the telemetry's alarm dicts (``t``, ``kind``, ``severity``, ``active``,
``count``, ``message``; docs/wire-formats.md); every field is checked, a malformed one is
ignored.
"""

from __future__ import annotations

import math
from collections import Counter, deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from teleweld.wire import ALARM_SEVERITY, AlarmKind, Severity

__all__ = ["ROUTINE_ALARMS", "AlarmPanel", "AlarmRow"]

ROUTINE_ALARMS = frozenset(
    {AlarmKind.VELOCITY_LIMIT, AlarmKind.ACCELERATION_LIMIT, AlarmKind.LATE_PACKETS}
)
"""Conditions counted, not alarmed, unless they persist (the limiter doing its job)."""

_DERIVED = frozenset({AlarmKind.LATE_PACKETS, AlarmKind.MALFORMED_PACKETS})
"""Conditions the GUI server derives from telemetry counters: raised, never cleared by the
cell, so they clear here when not raised again for ``derived_clear_s``."""

_KINDS = {kind.value: kind for kind in AlarmKind}


@dataclass(slots=True)
class AlarmRow:
    """One condition on the operator's list.

    Attributes
    ----------
    kind : AlarmKind
        The condition.
    severity : Severity
        Its severity.
    message : str
        The cell's words for it (its first occurrence).
    first_t, last_t : float
        Cell time it started and was last known present (s).
    count : int
        Occurrences (the cell's count when it cleared).
    acknowledged : bool
        Whether an operator has acknowledged it.
    cleared_t : float or None
        When it cleared (history rows), None while active.
    """

    kind: AlarmKind
    severity: Severity
    message: str
    first_t: float
    last_t: float
    count: int = 1
    acknowledged: bool = False
    cleared_t: float | None = None
    _shown: bool = field(default=False, repr=False)

    def as_dict(self) -> dict[str, Any]:
        """The row for the page and the report (plain JSON types)."""
        return {
            "kind": self.kind.value,
            "severity": self.severity.value,
            "message": self.message,
            "first_t": round(self.first_t, 3),
            "last_t": round(self.last_t, 3),
            "count": self.count,
            "acknowledged": self.acknowledged,
            "cleared_t": None if self.cleared_t is None else round(self.cleared_t, 3),
        }


class AlarmPanel:
    """Active conditions, acknowledgements, history and routine counters.

    Parameters
    ----------
    persist_s : float
        How long a routine condition must last before it is an alarm (s).
    clear_after_s : float
        The cell's :class:`~teleweld.cell.AlarmBook` ``clear_after_s`` (s).
    derived_clear_s : float
        A condition the GUI server derives (late or malformed packets) clears when it was
        not raised again for this long (s).
    max_history : int
        How many cleared rows are kept.
    """

    def __init__(
        self,
        persist_s: float = 0.5,
        clear_after_s: float = 0.5,
        derived_clear_s: float = 2.0,
        max_history: int = 200,
    ) -> None:
        for name, value in (
            ("persist_s", persist_s),
            ("clear_after_s", clear_after_s),
            ("derived_clear_s", derived_clear_s),
        ):
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0 s, got {value!r}")
        if max_history < 1:
            raise ValueError(f"max_history must be >= 1, got {max_history!r}")
        self.persist_s = persist_s
        self.clear_after_s = clear_after_s
        self.derived_clear_s = derived_clear_s
        self._rows: dict[AlarmKind, AlarmRow] = {}
        self.history: deque[AlarmRow] = deque(maxlen=max_history)
        """Cleared conditions, oldest first."""
        self.counters: Counter[str] = Counter()
        """Routine conditions that did not persist, by kind: how often they occurred."""
        self.t = 0.0
        self.version = 0
        """Increases whenever what :meth:`view` returns changes."""

    @property
    def active(self) -> list[AlarmRow]:
        """The active alarms (routine conditions only once they persisted), oldest first."""
        return [row for row in self._rows.values() if row._shown]

    def update(self, t: float, records: Iterable[Mapping[str, Any]]) -> bool:
        """Take one cycle's alarm records at cell time ``t``; True if the view changed."""
        before = self.version
        if math.isfinite(t):
            self.t = max(self.t, float(t))
        for record in records:
            self._take(record)
        self._age()
        return self.version != before

    def acknowledge(self, kind: str | None = None) -> int:
        """Acknowledge the active condition ``kind`` (all when None); how many rows changed."""
        changed = 0
        for row in self.active:
            if (kind is None or row.kind.value == kind) and not row.acknowledged:
                row.acknowledged = True
                changed += 1
        if changed:
            self.version += 1
        return changed

    def view(self) -> dict[str, Any]:
        """What the page shows: active rows (most severe first), history, counters."""
        rank = {Severity.CRITICAL: 0, Severity.WARNING: 1, Severity.ADVISORY: 2}
        active = sorted(self.active, key=lambda r: (r.acknowledged, rank[r.severity], r.first_t))
        return {
            "active": [row.as_dict() for row in active],
            "history": [row.as_dict() for row in reversed(self.history)],
            "counters": dict(self.counters),
            "unacknowledged": sum(not row.acknowledged for row in active),
            "version": self.version,
        }

    # -- internals ----------------------------------------------------------------------------

    def _take(self, record: Mapping[str, Any]) -> None:
        kind = _KINDS.get(record.get("kind")) if isinstance(record.get("kind"), str) else None
        t = record.get("t", self.t)
        if kind is None or not isinstance(t, int | float) or not math.isfinite(t):
            return
        t = float(t)
        message = record.get("message")
        message = message if isinstance(message, str) else kind.value
        count = record.get("count", 1)
        count = count if isinstance(count, int) and count >= 1 else 1
        row = self._rows.get(kind)
        if record.get("active", True) is not False:
            if row is None:
                row = AlarmRow(kind, ALARM_SEVERITY[kind], message, t, t)
                row._shown = kind not in ROUTINE_ALARMS or self.persist_s == 0
                self._rows[kind] = row
                self.version += row._shown
            elif kind in _DERIVED:
                row.count += 1
            row.last_t = max(row.last_t, t)
            return
        if row is not None:
            row.count = max(row.count, count)
            row.last_t = max(row.last_t, t - self.clear_after_s)
            self._clear(row, t)

    def _clear(self, row: AlarmRow, t: float) -> None:
        del self._rows[row.kind]
        if not row._shown:  # a routine condition that did not persist: a count
            self.counters[row.kind.value] += row.count
        else:
            row.cleared_t = t
            self.history.append(row)
        self.version += 1

    def _age(self) -> None:
        t = self.t
        for row in list(self._rows.values()):
            if row.kind in _DERIVED and t - row.last_t > self.derived_clear_s:
                self._clear(row, t)
                continue
            if not row._shown:
                wait = self.persist_s + (0.0 if row.kind in _DERIVED else self.clear_after_s)
                if t - row.first_t >= wait and (row.kind not in _DERIVED or row.count > 1):
                    row._shown = True
                    self.version += 1
            if row.kind not in _DERIVED:  # not cleared yet: seen within clear_after_s
                row.last_t = max(row.last_t, t - self.clear_after_s)
