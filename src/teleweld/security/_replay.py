"""Anti-replay: a sliding window over each source's sequence numbers (RFC 4303 §3.4.3).

Each authenticated source numbers its datagrams with a strictly increasing 64-bit ``seq``.
The receiver keeps the highest ``seq`` accepted and a bitmap of the ``size`` numbers at and
below it: a number above the highest is new (the window slides up to it), one inside the
window is new once, one below the window is refused as too old. As in RFC 4303, the window
is checked before the MAC (cheap), and only updated after the MAC has been verified, so a
forged datagram can never move it.
"""

from __future__ import annotations

from collections.abc import Hashable
from enum import StrEnum

__all__ = ["SEQ_LIMIT", "ReplayGuard", "ReplayVerdict", "ReplayWindow"]

SEQ_LIMIT = 1 << 64
"""Sequence numbers are integers in ``[0, SEQ_LIMIT)``."""


class ReplayVerdict(StrEnum):
    """What the window says about one sequence number."""

    NEW = "new"
    """Not seen and not too old: accept."""
    DUPLICATE = "duplicate"
    """Seen before (a replay, or a repeated footswitch datagram)."""
    TOO_OLD = "too-old"
    """Below the window: cannot be told apart from a replay."""
    BAD_SEQ = "bad-seq"
    """Not an integer in ``[0, 2**64)``."""
    TABLE_FULL = "table-full"
    """(:class:`ReplayGuard` only) a new source while the table of sources is full."""


class ReplayWindow:
    """The sliding window of one source.

    Parameters
    ----------
    size : int
        Numbers tracked at and below the highest accepted one, 1..4096 (RFC 4303: at least
        32, 64 recommended). At 50 Hz, 64 numbers tolerate 1.3 s of reordering.

    Examples
    --------
    >>> w = ReplayWindow(4)
    >>> [str(w.accept(s)) for s in (10, 8, 8, 6, 11)]
    ['new', 'new', 'duplicate', 'too-old', 'new']
    """

    def __init__(self, size: int = 64) -> None:
        if isinstance(size, bool) or not isinstance(size, int) or not 1 <= size <= 4096:
            raise ValueError(f"size must be an integer in 1..4096, got {size!r}")
        self.size = size
        self.highest: int | None = None
        """The highest sequence number accepted (None before the first)."""
        self._bits = 0  # bit i: highest - i was accepted
        self._mask = (1 << size) - 1

    def check(self, seq: object) -> ReplayVerdict:
        """The verdict on ``seq`` without changing the window."""
        if isinstance(seq, bool) or not isinstance(seq, int) or not 0 <= seq < SEQ_LIMIT:
            return ReplayVerdict.BAD_SEQ
        if self.highest is None or seq > self.highest:
            return ReplayVerdict.NEW
        behind = self.highest - seq
        if behind >= self.size:
            return ReplayVerdict.TOO_OLD
        if (self._bits >> behind) & 1:
            return ReplayVerdict.DUPLICATE
        return ReplayVerdict.NEW

    def update(self, seq: int) -> None:
        """Mark ``seq`` accepted; call only after :meth:`check` said NEW and the MAC held."""
        if self.check(seq) is not ReplayVerdict.NEW:
            raise ValueError(f"seq {seq!r} is not new to this window; check it first")
        if self.highest is None:
            self.highest, self._bits = seq, 1
        elif seq > self.highest:
            shift = seq - self.highest
            self._bits = ((self._bits << shift) | 1) & self._mask if shift < self.size else 1
            self.highest = seq
        else:
            self._bits |= 1 << (self.highest - seq)

    def accept(self, seq: object) -> ReplayVerdict:
        """:meth:`check`, then :meth:`update` when the verdict is NEW."""
        verdict = self.check(seq)
        if verdict is ReplayVerdict.NEW:
            self.update(seq)  # type: ignore[arg-type]
        return verdict


class ReplayGuard:
    """One :class:`ReplayWindow` per authenticated source, for a bounded number of sources.

    A source gets its window with its first accepted datagram. Windows are never evicted:
    an evicted window would accept its source's old datagrams again. When ``max_sources``
    sources are known, a new source is refused (``TABLE_FULL``, counted); only holders of
    the key can create sources at all, since :meth:`update` follows the MAC check.

    Parameters
    ----------
    max_sources : int
        Sources tracked, 1..65536.
    size : int
        Window size of each source (see :class:`ReplayWindow`).
    """

    def __init__(self, max_sources: int = 32, size: int = 64) -> None:
        if isinstance(max_sources, bool) or not isinstance(max_sources, int):
            raise ValueError(f"max_sources must be an integer, got {max_sources!r}")
        if not 1 <= max_sources <= 65536:
            raise ValueError(f"max_sources must be in 1..65536, got {max_sources!r}")
        ReplayWindow(size)  # checks size
        self.max_sources = max_sources
        self.size = size
        self.windows: dict[Hashable, ReplayWindow] = {}
        self.counts: dict[str, int] = {v.value: 0 for v in ReplayVerdict}
        """Verdicts of :meth:`accept` so far, by value."""

    def check(self, source: Hashable, seq: object) -> ReplayVerdict:
        """The verdict on ``(source, seq)`` without changing anything."""
        window = self.windows.get(source)
        if window is None:
            probe = ReplayWindow(self.size).check(seq)
            if probe is ReplayVerdict.NEW and len(self.windows) >= self.max_sources:
                return ReplayVerdict.TABLE_FULL
            return probe
        return window.check(seq)

    def update(self, source: Hashable, seq: int) -> None:
        """Mark ``(source, seq)`` accepted (after a NEW verdict and a verified MAC)."""
        window = self.windows.get(source)
        if window is None:
            if len(self.windows) >= self.max_sources:
                raise ValueError(f"no room for source {source!r}: check it first")
            window = self.windows[source] = ReplayWindow(self.size)
        window.update(seq)

    def accept(self, source: Hashable, seq: object) -> ReplayVerdict:
        """:meth:`check`, then :meth:`update` when NEW; the verdict is counted."""
        verdict = self.check(source, seq)
        if verdict is ReplayVerdict.NEW:
            self.update(source, seq)  # type: ignore[arg-type]
        self.counts[verdict.value] += 1
        return verdict
