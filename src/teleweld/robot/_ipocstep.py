"""The per-cycle step keyed to the robot's own clock (IPOC), whoever sent the packets.

RSI has no authentication: a packet is the robot's if it comes from the robot's address
and port. A forger who can send from there gets replies too, and a reply limited against
the *last reply sent* (:class:`~teleweld.robot.CorrectionLimiter`) may be two steps from
the last one the robot itself applied, because the robot ignores the replies to packets
it did not send. The robot applies a reply only if its IPOC is one of the robot's own,
so the rule that holds whatever subset of the replies it applies is one on IPOCs:
:class:`IpocStepGuard` keeps the (IPOC, offset) of the last replies sent and clamps each
new reply to a packet with IPOC ``n``, per axis, into

    |x - v| <= step · ceil(|n - i| / u)     for every kept (i, v) with i != n,

``u`` being the IPOC's advance per robot cycle (4 for KUKA's 4 ms); a repeated IPOC
(``i == n``) gets exactly the value already sent for it. Two replies the robot applies
one cycle apart then differ by at most one step, ``k`` cycles apart by at most ``k``.

``d(n, i) = ceil(|n - i| / u)`` is a metric on the integers (``ceil(a + b) <= ceil(a) +
ceil(b)``), and every kept value obeyed the rule against the ones kept before it, so the
kept values are ``step``-Lipschitz in ``d`` and the intersection of the intervals is never
empty (McShane: ``min_i (v_i + step · d(n, i))`` lies in every interval). A genuine robot's
stream (IPOC ``+u`` per packet, one reply each, each within one step of the one before:
the limiter's own rule) satisfies the rule by the triangle inequality, so it is never
clamped: it is answered exactly as without the guard. Only a change of ``u`` within a
session (unknown at the first packet, then learned) can leave the intervals without a
common point; then the reply holds the value sent for the nearest IPOC below ``n`` (or,
with none, the last one sent), counted in :attr:`IpocStepGuard.conflicts`.

Everything is in integer units of the wire's grid (as the limiter's ``steps``). A reply to
an IPOC at least one cycle above every kept one and within one step of the highest one's
value obeys every kept rule (``d(n, i) >= d(top, i) + 1``): that is a genuine robot's
every reply, checked in 6 comparisons; any other costs one pass over the kept entries
(64 × 6 integer comparisons at most).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

__all__ = ["IPOC_WINDOW", "IpocStepGuard"]

IPOC_WINDOW = 64
"""Replies kept by :class:`IpocStepGuard` (0.26 s of a 4 ms robot's replies)."""


class IpocStepGuard:
    """Keep every reply within one step per robot cycle of each recent reply, by IPOC.

    Parameters
    ----------
    step : sequence of 6 ints
        The per-cycle step limit per axis, in grid units (``CorrectionLimiter.step_units``).
    unit : int
        The robot's IPOC advance per cycle (>= 1; 4 for KUKA's 4 ms IPOC).
    window : int
        How many replies to keep (>= 1).

    Examples
    --------
    >>> guard = IpocStepGuard((10,) * 6, unit=4)
    >>> guard.clamp(100, (0,) * 6)
    ((0, 0, 0, 0, 0, 0), False)
    >>> guard.clamp(103, (10,) * 6)  # forged: one cycle after 100
    ((10, 10, 10, 10, 10, 10), False)
    >>> guard.clamp(104, (20,) * 6)  # the robot's next: one cycle after 100 as well
    ((10, 10, 10, 10, 10, 10), True)
    >>> guard.clamp(103, (0,) * 6)  # a repeated IPOC: what was sent for it
    ((10, 10, 10, 10, 10, 10), True)
    """

    def __init__(self, step: Sequence[int], *, unit: int = 4, window: int = IPOC_WINDOW) -> None:
        steps = tuple(step)
        if len(steps) != 6 or not all(isinstance(s, int) and s >= 1 for s in steps):
            raise ValueError(f"step must be 6 integers >= 1 (grid units), got {step!r}")
        if not (isinstance(window, int) and window >= 1):
            raise ValueError(f"window must be an integer >= 1, got {window!r}")
        self.step = steps
        self._unit = _unit(unit)
        self._kept: deque[tuple[int, tuple[int, ...]]] = deque()
        self._by_ipoc: dict[int, tuple[int, ...]] = {}
        self._window = window
        self._top: tuple[int, tuple[int, ...]] | None = None  # the highest IPOC kept
        self._unproven = 0  # kept entries that may break the rule (kept under a smaller unit)
        self.clamped = 0
        """Replies the guard changed (a forged or repeated IPOC; never a genuine stream's)."""
        self.conflicts = 0
        """Replies whose intervals had no common point (only after a change of ``unit``)."""

    def reset(self, unit: int | None = None) -> None:
        """Forget the replies kept (a new robot session), optionally with a new ``unit``."""
        self._kept.clear()
        self._by_ipoc.clear()
        self._top, self._unproven = None, 0
        if unit is not None:
            self._unit = _unit(unit)

    @property
    def unit(self) -> int:
        """The robot's IPOC advance per cycle (settable: learned during a session)."""
        return self._unit

    @unit.setter
    def unit(self, unit: int) -> None:
        unit = _unit(unit)
        if unit > self._unit:  # fewer cycles between the kept IPOCs: they may break the rule
            self._unproven = len(self._kept)
        self._unit = unit

    def sent_for(self, ipoc: int) -> tuple[int, ...] | None:
        """The value kept for IPOC ``ipoc`` (a repeated IPOC gets exactly it), or None."""
        return self._by_ipoc.get(ipoc)

    def clamp(self, ipoc: int, steps: Sequence[int]) -> tuple[tuple[int, ...], bool]:
        """The value to send for IPOC ``ipoc`` instead of ``steps``, and whether it differs.

        The result is kept as sent (call this only for a reply that goes out). A repeated
        IPOC gets the value kept for it (and nothing new is kept).

        Parameters
        ----------
        ipoc : int
            The IPOC of the packet answered.
        steps : sequence of 6 ints
            The offset the limiter let through (grid units).

        Returns
        -------
        tuple of (tuple of 6 ints, bool)
            The offset to send, and True if it is not ``steps``.
        """
        want = tuple(steps)
        kept, unit, top = self._kept, self._unit, self._top
        if top is not None and ipoc - top[0] >= unit and not self._unproven:
            # the robot's next packet: at least a cycle above every kept IPOC i, so
            # d(n, i) >= d(top, i) + 1, and within one step of the top's value, x obeys
            # every kept rule by the triangle inequality (the kept values obey it)
            v = top[1]
            s = self.step
            if (
                -s[0] <= want[0] - v[0] <= s[0]
                and -s[1] <= want[1] - v[1] <= s[1]
                and -s[2] <= want[2] - v[2] <= s[2]
                and -s[3] <= want[3] - v[3] <= s[3]
                and -s[4] <= want[4] - v[4] <= s[4]
                and -s[5] <= want[5] - v[5] <= s[5]
            ):
                self._keep(ipoc, want)
                return want, False
        s0, s1, s2, s3, s4, s5 = self.step
        big = 1 << 62
        lo0 = lo1 = lo2 = lo3 = lo4 = lo5 = -big
        hi0 = hi1 = hi2 = hi3 = hi4 = hi5 = big
        below, below_ipoc = None, None
        for i, v in kept:
            d = ipoc - i
            if d == 0:
                self.clamped += v != want
                return v, v != want
            if d > 0:
                if below_ipoc is None or i > below_ipoc:
                    below, below_ipoc = v, i
            else:
                d = -d
            c = -(-d // unit)
            a = v[0]
            if a - s0 * c > lo0:
                lo0 = a - s0 * c
            if a + s0 * c < hi0:
                hi0 = a + s0 * c
            a = v[1]
            if a - s1 * c > lo1:
                lo1 = a - s1 * c
            if a + s1 * c < hi1:
                hi1 = a + s1 * c
            a = v[2]
            if a - s2 * c > lo2:
                lo2 = a - s2 * c
            if a + s2 * c < hi2:
                hi2 = a + s2 * c
            a = v[3]
            if a - s3 * c > lo3:
                lo3 = a - s3 * c
            if a + s3 * c < hi3:
                hi3 = a + s3 * c
            a = v[4]
            if a - s4 * c > lo4:
                lo4 = a - s4 * c
            if a + s4 * c < hi4:
                hi4 = a + s4 * c
            a = v[5]
            if a - s5 * c > lo5:
                lo5 = a - s5 * c
            if a + s5 * c < hi5:
                hi5 = a + s5 * c
        lows = (lo0, lo1, lo2, lo3, lo4, lo5)
        highs = (hi0, hi1, hi2, hi3, hi4, hi5)
        if any(lo > hi for lo, hi in zip(lows, highs, strict=True)):
            self.conflicts += 1
            sent = below if below is not None else kept[-1][1]
        else:
            sent = tuple(
                lo if x < lo else hi if x > hi else x
                for x, lo, hi in zip(want, lows, highs, strict=True)
            )
        changed = sent != want
        self.clamped += changed
        self._keep(ipoc, sent)
        return sent, changed

    def _keep(self, ipoc: int, sent: tuple[int, ...]) -> None:
        kept, top = self._kept, self._top
        if len(kept) >= self._window:
            old = kept.popleft()
            del self._by_ipoc[old[0]]
            if top is not None and old[0] == top[0]:  # the highest went: find the next
                top = max(kept, key=lambda entry: entry[0]) if kept else None
        kept.append((ipoc, sent))
        self._by_ipoc[ipoc] = sent
        if top is None or ipoc > top[0]:
            top = (ipoc, sent)
        self._top = top
        if self._unproven:
            self._unproven -= 1


def _unit(unit: int) -> int:
    if not (isinstance(unit, int) and unit >= 1):
        raise ValueError(
            f"unit (the IPOC's advance per cycle) must be an integer >= 1, got {unit!r}"
        )
    return unit
