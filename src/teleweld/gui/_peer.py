"""Which user a loopback TCP client of the GUI server runs as (Linux, from ``/proc/net``).

A keyless page hands its page token to anyone who asks (``GET /``), so the token does not
tell the operator's browser from another local process. The kernel does: the client end
of a loopback connection is a socket of this machine, listed in ``/proc/net/tcp`` (or
``tcp6``) with its owner's user id. The GUI server sends a request's presses over the
service's page channel only when that user is its own (or when an access token, which a
stranger does not have, admitted the request); anything else goes to the footswitch port
like any other plain sender's.
"""

from __future__ import annotations

import ipaddress
import os
import struct

__all__ = ["peer_uid", "same_user"]

_TABLES = ("/proc/net/tcp", "/proc/net/tcp6")
_ESTABLISHED = "01"


def _proc_hex(host: str) -> tuple[str, ...]:
    """How ``/proc/net/tcp{,6}`` spells ``host`` (each 32-bit word in host byte order)."""
    address = ipaddress.ip_address(host.strip("[]"))
    packed = address.packed
    words = struct.unpack(f"={len(packed) // 4}I", packed)
    spelled = ["".join(f"{w:08X}" for w in words)]
    if address.version == 4:  # the same socket in the tcp6 table, as ::ffff:a.b.c.d
        mapped = ipaddress.IPv6Address(f"::ffff:{host}").packed
        spelled.append("".join(f"{w:08X}" for w in struct.unpack("=4I", mapped)))
    return tuple(spelled)


def peer_uid(client: tuple[str, int] | None, tables: tuple[str, ...] = _TABLES) -> int | None:
    """The user id owning the local TCP socket at ``client`` (host, port), or None.

    None: no client, an address that is not loopback (another machine's socket is not in
    this machine's tables), no ``/proc`` (not Linux), or no established socket there.

    Examples
    --------
    >>> peer_uid(("192.0.2.1", 5000)) is None
    True
    """
    if client is None:
        return None
    host, port = client[0], client[1]
    try:
        if not ipaddress.ip_address(host.strip("[]")).is_loopback:
            return None
        spelled = _proc_hex(host)
    except ValueError:
        return None
    wanted = {f"{h}:{port:04X}" for h in spelled}
    for table in tables:
        try:
            with open(table, encoding="ascii") as f:
                next(f, None)  # the header
                for line in f:
                    fields = line.split()
                    if len(fields) > 7 and fields[1] in wanted and fields[3] == _ESTABLISHED:
                        return int(fields[7])
        except (OSError, ValueError):
            continue
    return None


def same_user(client: tuple[str, int] | None) -> bool:
    """Whether the loopback TCP client ``client`` runs as this process's user."""
    return peer_uid(client) == os.geteuid()
