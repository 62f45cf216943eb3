"""Authentication primitives for the cell's datagrams: pure, no sockets, no clock.

* :mod:`~teleweld.security._mac`: HMAC-SHA256 (RFC 2104/4231) over a datagram, sealed as the
  body followed by a 32-byte tag over ``teleweld-mac-v1 | role | body``; keys from the
  configuration or ``$TELEWELD_KEY`` (hex or base64, 32..64 bytes).
* :mod:`~teleweld.security._replay`: a sliding window per source over its sequence numbers
  against replay (RFC 4303 §3.4.3), bounded, never evicting.
* :mod:`~teleweld.security._ratelimit`: token buckets per source, bounded, so that a flood
  from forged addresses can neither pass nor evict the authenticated camera.

* :mod:`~teleweld.security._receiver`: the receiving order of docs/security.md in one
  object (:class:`AuthenticatedReceiver`: size, tag, rate, then after decoding, replay) and
  the sender's restart-safe :class:`SequenceCounter`.
* :mod:`~teleweld.security._address`: which addresses only reach this machine.

The framing on the wire is specified in ``docs/security.md``.
"""

from teleweld.security._address import is_loopback
from teleweld.security._mac import (
    KEY_ENV,
    MAC_BYTES,
    MAX_KEY_BYTES,
    MIN_KEY_BYTES,
    ROLES,
    AuthError,
    KeyFormatError,
    hmac_sha256,
    key_from_environment,
    mac_input,
    parse_key,
    seal,
    unseal,
)
from teleweld.security._ratelimit import RateLimiter, RateLimiterCounts, TokenBucket
from teleweld.security._receiver import MAX_BODY_BYTES, AuthenticatedReceiver, SequenceCounter
from teleweld.security._replay import SEQ_LIMIT, ReplayGuard, ReplayVerdict, ReplayWindow

__all__ = [
    "KEY_ENV",
    "MAC_BYTES",
    "MAX_BODY_BYTES",
    "MAX_KEY_BYTES",
    "MIN_KEY_BYTES",
    "ROLES",
    "SEQ_LIMIT",
    "AuthError",
    "AuthenticatedReceiver",
    "KeyFormatError",
    "RateLimiter",
    "RateLimiterCounts",
    "ReplayGuard",
    "ReplayVerdict",
    "ReplayWindow",
    "SequenceCounter",
    "TokenBucket",
    "hmac_sha256",
    "is_loopback",
    "key_from_environment",
    "mac_input",
    "parse_key",
    "seal",
    "unseal",
]
