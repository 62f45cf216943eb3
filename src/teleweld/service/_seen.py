"""Which footswitch messages a keyless channel has taken: each ``(source, seq)`` once."""

from __future__ import annotations

__all__ = ["SeenPresses"]


class SeenPresses:
    """A bounded table of the sequence numbers taken per source, that never evicts a source.

    A press is sent as up to three copies (same ``source`` and ``seq``); without a MAC, the
    table is what takes it once. Sources are never evicted, so a flood of new names cannot
    push a genuine sender out and replay its presses; a source beyond ``max_sources`` is
    refused instead, except a hold, which is taken unrecorded (a HOLD is never cut; a
    repeated one changes nothing).

    Parameters
    ----------
    max_sources : int
        Sources the table keeps.
    per_source : int
        Sequence numbers kept per source (the oldest forgotten first).
    """

    def __init__(self, max_sources: int, per_source: int = 256) -> None:
        self.max_sources = max_sources
        self.per_source = per_source
        self._seen: dict[str, tuple[list[int], set[int]]] = {}

    def first_time(self, source: str, seq: int, hold: bool = False) -> bool | None:
        """True if ``(source, seq)`` is new, False if taken before, None if refused.

        None: a new source the full table has no room for (a hold from it is True).
        """
        entry = self._seen.get(source)
        if entry is None:
            if len(self._seen) >= self.max_sources:
                return True if hold else None
            entry = self._seen[source] = ([], set())
        order, members = entry
        if seq in members:
            return False
        order.append(seq)
        members.add(seq)
        if len(order) > self.per_source:
            members.discard(order.pop(0))
        return True
