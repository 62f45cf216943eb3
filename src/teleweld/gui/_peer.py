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
    """How ``/proc/net/tcp{,6}`` spells ``host`` (each 32-bit word in host byte order).

    An IPv4 address is also spelled as the tcp6 table lists it (``::ffff:a.b.c.d``), and
    an IPv4-mapped IPv6 address also as the tcp table does.
    """
    address = ipaddress.ip_address(host.strip("[]"))
    if isinstance(address, ipaddress.IPv6Address) and address.ipv4_mapped is not None:
        address = address.ipv4_mapped
    spelled = [_words(address.packed)]
    if address.version == 4:
        spelled.append(_words(ipaddress.IPv6Address(f"::ffff:{address}").packed))
    return tuple(spelled)


def _words(packed: bytes) -> str:
    return "".join(f"{w:08X}" for w in struct.unpack(f"={len(packed) // 4}I", packed))


def _spelled(address: tuple[str, int]) -> set[str]:
    return {f"{h}:{address[1]:04X}" for h in _proc_hex(address[0])}


def peer_uid(
    client: tuple[str, int] | None,
    tables: tuple[str, ...] = _TABLES,
    *,
    server: tuple[str, int] | None = None,
) -> int | None:
    """The user id owning the local TCP socket at ``client`` (host, port), or None.

    None: no client, an address that is not loopback (another machine's socket is not in
    this machine's tables), no ``/proc`` (not Linux), or no established socket there --
    with ``server`` given (the server's end of the connection, host and port), none
    connected to it: a socket of another user's connection elsewhere that shares the
    client's local address is not this client.

    Examples
    --------
    >>> peer_uid(("192.0.2.1", 5000)) is None
    True
    """
    if client is None:
        return None
    try:
        if not ipaddress.ip_address(client[0].strip("[]")).is_loopback:
            return None
        wanted = _spelled((client[0], client[1]))
        remote = None if server is None else _spelled((server[0], server[1]))
    except ValueError:
        return None
    for table in tables:
        try:
            with open(table, encoding="ascii") as f:
                next(f, None)  # the header
                for line in f:
                    fields = line.split()
                    if (
                        len(fields) > 7
                        and fields[1] in wanted
                        and fields[3] == _ESTABLISHED
                        and (remote is None or fields[2] in remote)
                    ):
                        return int(fields[7])
        except (OSError, ValueError):
            continue
    return None


def same_user(client: tuple[str, int] | None, server: tuple[str, int] | None = None) -> bool:
    """Whether the loopback TCP client ``client`` (connected to ``server``) runs as this user."""
    return peer_uid(client, server=server) == os.geteuid()
