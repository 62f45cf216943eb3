"""Which addresses only reach this machine."""

from __future__ import annotations

import ipaddress

__all__ = ["is_loopback"]


def is_loopback(host: str) -> bool:
    """Whether binding (or trusting) ``host`` only reaches this machine.

    ``localhost``, 127.0.0.0/8 and ``::1`` (with or without brackets) are loopback;
    ``0.0.0.0``, ``::`` and every other name or address count as reachable from outside
    (a name other than ``localhost`` is never resolved: it could point anywhere).

    Examples
    --------
    >>> [is_loopback(h) for h in ("127.0.0.1", "[::1]", "localhost", "0.0.0.0", "cell-pc")]
    [True, True, True, False, False]
    """
    name = host.strip().strip("[]").lower()
    if name == "localhost":
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False
