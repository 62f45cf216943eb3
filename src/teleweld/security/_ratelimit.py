r"""Token buckets per source, so that no flood starves the authenticated camera.

A bucket holds at most ``burst`` tokens and gains ``rate`` tokens per second; a datagram
costs one token and is dropped when the bucket has less. Between two datagrams at times
:math:`t_0 < t_1` the tokens are :math:`\min(b, n_0 + r\,(t_1 - t_0))`, so an emptied
bucket holds :math:`\min(b, r\tau)` after :math:`\tau` seconds, and a sender that is always
ready gets :math:`\lfloor b + r T\rfloor` datagrams through in :math:`T` seconds from a full
bucket. Time is passed in (any monotonic clock, in seconds): the module has no clock.

Sources are the datagrams' network addresses, which can be forged. The caller checks the
MAC first (HMAC-SHA256 of a pose datagram costs about what ``json.loads`` of it costs,
2.5 µs here, ``benchmarks/bench_security.py``)
and tells :meth:`RateLimiter.allow` whether the datagram was authenticated:

* authenticated datagrams draw from their source's bucket in a table of its own, which
  unauthenticated datagrams never touch: a flood -- from forged addresses, or with the
  camera's own address and a bad MAC -- can neither drain the camera's tokens nor evict it;
  when that table is full, the least recently seen authenticated source makes room (only a
  key holder can cause that);
* unauthenticated datagrams (no key configured, or a bad MAC that the caller counts and
  drops) draw from their source's bucket in a second bounded table, evicting its least
  recently seen entry when full, and from one bucket shared by all of them, so forged
  addresses together get no more than ``unauthenticated_rate``.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Hashable
from dataclasses import dataclass

__all__ = ["RateLimiter", "RateLimiterCounts", "TokenBucket"]


def _positive(name: str, value: float) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not (math.isfinite(value) and value > 0)
    ):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


class TokenBucket:
    """One token bucket, full at creation.

    Parameters
    ----------
    rate : float
        Tokens gained per second, > 0.
    burst : float
        Capacity, >= 1 (a datagram costs 1).
    now : float
        The creation time, s.
    """

    __slots__ = ("burst", "last", "rate", "tokens")

    def __init__(self, rate: float, burst: float, now: float) -> None:
        self.rate = _positive("rate", rate)
        self.burst = _positive("burst", burst)
        if self.burst < 1.0:
            raise ValueError(f"burst must be >= 1 (one datagram), got {burst!r}")
        self.tokens = self.burst
        self.last = float(now)

    def tokens_at(self, now: float) -> float:
        """The tokens the bucket holds at ``now`` (no change; a time before the last is it)."""
        elapsed = max(0.0, float(now) - self.last) if math.isfinite(now) else 0.0
        return min(self.burst, self.tokens + self.rate * elapsed)

    def take(self, now: float, cost: float = 1.0) -> bool:
        """Refill to ``now`` and take ``cost`` tokens if there are enough."""
        self.tokens = self.tokens_at(now)
        if math.isfinite(now) and now > self.last:
            self.last = float(now)
        if self.tokens >= cost:
            self.tokens -= cost
            return True
        return False


@dataclass
class RateLimiterCounts:
    """What a :class:`RateLimiter` did.

    Attributes
    ----------
    allowed : int
        Datagrams let through.
    limited : int
        Dropped because the source's own bucket was empty.
    limited_unauthenticated : int
        Dropped because the bucket shared by unauthenticated sources was empty.
    evicted : int
        Sources pushed out of a full table (each table by its own kind only).
    """

    allowed: int = 0
    limited: int = 0
    limited_unauthenticated: int = 0
    evicted: int = 0


class RateLimiter:
    """Per-source token buckets in two bounded tables (see the module docstring).

    Parameters
    ----------
    rate, burst : float
        Each source's bucket: datagrams per second and capacity (e.g. 100/s, burst 20 for a
        50 Hz camera: twice its rate).
    max_sources : int
        Sources tracked in each table, 1..65536.
    unauthenticated_rate, unauthenticated_burst : float
        The bucket shared by every unauthenticated datagram.

    Examples
    --------
    >>> limiter = RateLimiter(rate=10.0, burst=2.0)
    >>> [limiter.allow("camera", 0.0, authenticated=True) for _ in range(3)]
    [True, True, False]
    >>> limiter.allow("camera", 0.1, authenticated=True)  # 10/s: one token after 0.1 s
    True
    """

    def __init__(
        self,
        rate: float,
        burst: float,
        *,
        max_sources: int = 64,
        unauthenticated_rate: float = 50.0,
        unauthenticated_burst: float = 50.0,
    ) -> None:
        TokenBucket(rate, burst, 0.0)  # checks both
        TokenBucket(unauthenticated_rate, unauthenticated_burst, 0.0)
        if isinstance(max_sources, bool) or not isinstance(max_sources, int):
            raise ValueError(f"max_sources must be an integer, got {max_sources!r}")
        if not 1 <= max_sources <= 65536:
            raise ValueError(f"max_sources must be in 1..65536, got {max_sources!r}")
        self.rate, self.burst = float(rate), float(burst)
        self.max_sources = max_sources
        self._shared_params = (float(unauthenticated_rate), float(unauthenticated_burst))
        self._shared: TokenBucket | None = None
        self._tables: dict[bool, OrderedDict[Hashable, TokenBucket]] = {
            True: OrderedDict(),
            False: OrderedDict(),
        }  # least recently seen first
        self.counts = RateLimiterCounts()

    def sources(self, *, authenticated: bool) -> list[Hashable]:
        """The sources in one table, least recently seen first."""
        return list(self._tables[bool(authenticated)])

    def _bucket(self, source: Hashable, now: float, authenticated: bool) -> TokenBucket:
        table = self._tables[authenticated]
        bucket = table.get(source)
        if bucket is not None:
            table.move_to_end(source)
            return bucket
        if len(table) >= self.max_sources:
            table.popitem(last=False)
            self.counts.evicted += 1
        bucket = table[source] = TokenBucket(self.rate, self.burst, now)
        return bucket

    def allow(self, source: Hashable, now: float, *, authenticated: bool = False) -> bool:
        """Whether a datagram from ``source`` arriving at ``now`` may be processed.

        Parameters
        ----------
        source : hashable
            Its network address (e.g. ``(host, port)``) -- or, for authenticated datagrams,
            the ``source`` named in the authenticated body.
        now : float
            Monotonic time, s.
        authenticated : bool
            Its MAC was verified.
        """
        authenticated = bool(authenticated)
        if not self._bucket(source, now, authenticated).take(now):
            self.counts.limited += 1
            return False
        if not authenticated:
            if self._shared is None:
                self._shared = TokenBucket(*self._shared_params, now)
            if not self._shared.take(now):
                self.counts.limited_unauthenticated += 1
                return False
        self.counts.allowed += 1
        return True
