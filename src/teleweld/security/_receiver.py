"""The receiving side of ``docs/security.md`` in one object: size, tag, replay, rate.

A socket loop (the wire module) calls it around its decoder::

    body = receiver.open(datagram, address, now)          # size and tag: nothing parsed yet
    message = decode(body)                                # the wire module's decoder
    receiver.admit(message.source, message.seq, address, now)   # replay, then rate

The replay check comes before the rate limit: replayed datagrams carry a valid tag, and
charged to their sender's bucket a replay flood from the camera's own address would starve
the camera. Duplicates are dropped for the cost of a JSON parse of authenticated bytes;
only new datagrams spend tokens.

Both steps count every refusal by reason (:attr:`AuthenticatedReceiver.counts`), so the
cell can report what it dropped. Pure: no socket, no clock (``now`` is passed in).
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Hashable

from teleweld.security._mac import MAC_BYTES, ROLES, AuthError, unseal
from teleweld.security._ratelimit import RateLimiter
from teleweld.security._replay import ReplayGuard, ReplayVerdict

__all__ = ["MAX_BODY_BYTES", "AuthenticatedReceiver", "SequenceCounter"]

MAX_BODY_BYTES = 2048
"""Largest message body (``docs/wire-formats.md``); a sealed datagram adds the 32-byte tag."""

_SOURCE = re.compile(r"[\x21-\x7e]{1,64}")


class SequenceCounter:
    """A sender's ``seq``: strictly increasing over its lifetime, restarts included.

    Starts at the start time in microseconds since the Unix epoch and adds one per
    datagram; a sender sending fewer than a million datagrams per second never catches up
    with its clock, so after a restart it continues above everything it sent before (as
    long as its clock does not step back).

    Parameters
    ----------
    start_ns : int
        The start time, ns since the Unix epoch (``time.time_ns()``).

    Examples
    --------
    >>> seq = SequenceCounter(1_765_500_000_000_000_000)
    >>> seq.next(), seq.next()
    (1765500000000000, 1765500000000001)
    """

    def __init__(self, start_ns: int) -> None:
        if isinstance(start_ns, bool) or not isinstance(start_ns, int) or start_ns < 0:
            raise ValueError(f"start_ns must be an integer >= 0, got {start_ns!r}")
        self._next = start_ns // 1000

    def next(self) -> int:
        """The next sequence number."""
        value = self._next
        self._next += 1
        return value


class AuthenticatedReceiver:
    """Admission of one port's datagrams (see the module docstring and docs/security.md).

    Parameters
    ----------
    role : {"pose", "footswitch"}
        The port's role (part of the MAC input).
    key : bytes or None
        The cell's key; None: no authentication (loopback only, which the configuration
        enforces) -- size and per-address rate limits still apply, replay is not checked.
    rate, burst : float
        Each sender's token bucket (datagrams/s, capacity); the defaults suit a 50 Hz camera
        with twice its rate.
    max_sources : int
        Senders tracked (rate limiter tables and replay windows).
    window : int
        Replay window per source.
    unauthenticated_rate : float
        What all datagrams with a bad or no tag together may cost per second.
    """

    def __init__(
        self,
        role: str,
        key: bytes | None,
        *,
        rate: float = 100.0,
        burst: float = 20.0,
        max_sources: int = 32,
        window: int = 64,
        unauthenticated_rate: float = 200.0,
    ) -> None:
        if role not in ROLES:
            raise ValueError(f"role must be one of {', '.join(ROLES)}, got {role!r}")
        self.role = role
        self.key = None if key is None else bytes(key)
        self.limiter = RateLimiter(
            rate,
            burst,
            max_sources=max_sources,
            unauthenticated_rate=unauthenticated_rate,
            unauthenticated_burst=max(unauthenticated_rate / 10.0, 1.0),
        )
        self.replay = ReplayGuard(max_sources=max_sources, size=window)
        self.max_bytes = MAX_BODY_BYTES + (MAC_BYTES if key is not None else 0)
        self.counts: Counter[str] = Counter()
        """Refusals by reason (``oversize``, ``short``, ``bad-mac``, ``rate-limited``,
        ``bad-source``, ``bad-seq``, ``duplicate``, ``too-old``, ``table-full``) and
        ``admitted``."""

    def _refuse(self, reason: str, message: str) -> AuthError:
        self.counts[reason] += 1
        return AuthError(reason, message)

    def open(self, datagram: bytes, address: Hashable, now: float) -> bytes:
        """Check size and tag; return the body to decode.

        Without a key the per-address rate limit (and the shared bucket of all
        unauthenticated senders) is applied here, before any parsing.

        Raises
        ------
        AuthError
            ``oversize``, ``short``, ``bad-mac``, or (no key) ``rate-limited``; the message
            names the sender's address.
        """
        if len(datagram) > self.max_bytes:
            raise self._refuse(
                "oversize", f"{len(datagram)} bytes from {address!r} (at most {self.max_bytes})"
            )
        if self.key is None:
            if not self.limiter.allow(address, now, authenticated=False):
                raise self._refuse("rate-limited", f"{self.role} from {address!r}: over its rate")
            return bytes(datagram)
        try:
            return unseal(self.key, self.role, datagram)
        except AuthError as exc:
            raise self._refuse(exc.reason, f"{exc} (from {address!r})") from None

    def admit(self, source: object, seq: object, address: Hashable, now: float) -> None:
        """Check a decoded message's ``source`` and ``seq`` against replay, then its rate.

        Without a key only the source's form is checked (the rate was in :meth:`open`; the
        footswitch keeps its own ``(source, seq)`` de-duplication).

        Raises
        ------
        AuthError
            ``bad-source``, ``bad-seq``, ``duplicate``, ``too-old``, ``table-full`` or
            ``rate-limited``.
        """
        if not (isinstance(source, str) and _SOURCE.fullmatch(source)):
            raise self._refuse(
                "bad-source", f"source must be 1..64 printable ASCII, got {source!r}"
            )
        if self.key is not None:
            verdict = self.replay.check(source, seq)
            if verdict is ReplayVerdict.NEW and not self.limiter.allow(
                source, now, authenticated=True
            ):
                raise self._refuse("rate-limited", f"{self.role} {source!r} from {address!r}")
            verdict = self.replay.accept(source, seq)
            if verdict is not ReplayVerdict.NEW:
                raise self._refuse(verdict.value, f"{self.role} {source!r} seq {seq!r}: {verdict}")
        self.counts["admitted"] += 1
