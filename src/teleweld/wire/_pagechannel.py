"""The operator page's own channel to the service: a Unix datagram socket only its user reaches.

Without the cell's key every local process may send ``footswitch`` datagrams to the UDP
port, and a flood of them fills its bucket and its kernel buffer so that the page's HOLD
never arrives. The GUI server therefore sends its presses and holds over a second way in
that no other user can write to: an ``AF_UNIX`` datagram socket in a directory of mode
0700 owned by the service's user (``$XDG_RUNTIME_DIR/teleweld/``, else
``<tmp>/teleweld-<uid>/``), the socket itself of mode 0600, named after the service's
footswitch port so that ``teleweld gui --footswitch-port P`` finds it. The kernel also
attests each datagram's sender (``SCM_CREDENTIALS``): one from another user id is refused
(``foreign-user``) even if the file's mode were changed. Its own flood cannot fill the UDP
port's buffer or bucket, and a datagram that finds this socket's buffer full is not lost
but refused to its sender, who falls back to the UDP port.

Linux only (``SO_PASSCRED``); elsewhere :func:`bind_page_socket` raises ``OSError`` and
the cell keeps its UDP port alone.
"""

from __future__ import annotations

import errno
import os
import socket
import stat
import struct
import tempfile
from pathlib import Path

__all__ = [
    "PAGE_CHANNEL_OFF",
    "PageChannelError",
    "PageSender",
    "bind_page_socket",
    "page_socket_path",
    "receive_page",
    "remove_page_socket",
]

PAGE_CHANNEL_OFF = "off"
"""The ``page_socket`` setting that turns the page's channel off (UDP port only)."""
_CREDENTIALS = struct.Struct("iII")  # struct ucred: pid, uid, gid
_RECV_BYTES = 4096


class PageChannelError(OSError):
    """The page channel's directory or socket is not private to this user (named, with why)."""


def page_socket_path(footswitch_port: int, setting: str = "") -> Path | None:
    """Where the page's channel for the service on ``footswitch_port`` lives.

    Parameters
    ----------
    footswitch_port : int
        The service's footswitch port (as bound: an ephemeral port's number).
    setting : str
        ``""``: the default place; :data:`PAGE_CHANNEL_OFF`: no channel (None); anything
        else: that path.

    Examples
    --------
    >>> page_socket_path(49154, "/run/cell/page.sock")
    PosixPath('/run/cell/page.sock')
    >>> page_socket_path(49154, "off") is None
    True
    """
    if setting == PAGE_CHANNEL_OFF:
        return None
    if setting:
        return Path(setting)
    runtime = os.environ.get("XDG_RUNTIME_DIR", "")
    if runtime and os.path.isabs(runtime) and os.path.isdir(runtime):
        base = Path(runtime) / "teleweld"
    else:
        base = Path(tempfile.gettempdir()) / f"teleweld-{os.geteuid()}"
    return base / f"page-{footswitch_port}.sock"


def _private_directory(directory: Path, *, create: bool) -> None:
    """Make sure ``directory`` is a real directory of this user's, mode 0700 (or create it)."""
    if create:
        try:
            directory.mkdir(mode=0o700, parents=False)
        except FileExistsError:
            pass
        except FileNotFoundError:
            directory.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
            directory.mkdir(mode=0o700, exist_ok=True)
    info = os.lstat(directory)
    if not stat.S_ISDIR(info.st_mode):
        raise PageChannelError(f"page channel: {directory} is not a directory (a link?)")
    if info.st_uid != os.geteuid():
        raise PageChannelError(
            f"page channel: {directory} belongs to user id {info.st_uid}, not to this user "
            f"({os.geteuid()}): another user could read or replace the socket; remove it "
            "or set another page_socket"
        )
    if info.st_mode & 0o077:
        raise PageChannelError(
            f"page channel: {directory} has mode {stat.S_IMODE(info.st_mode):o}; it must "
            "be 700 (others could reach the socket in it)"
        )


def _answers(path: Path) -> bool:
    """Whether a process is bound to the datagram socket at ``path`` (a stale one refuses)."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM) as probe:
        try:
            probe.connect(str(path))  # sends nothing; ECONNREFUSED if no one is bound
        except OSError:
            return False
    return True


def remove_page_socket(path: Path, bound: tuple[int, int]) -> bool:
    """Remove the socket file at ``path`` if it is still the one bound (its device, inode).

    ``bound`` is ``(st_dev, st_ino)`` of the file right after :func:`bind_page_socket`.
    A file replaced since -- another process's socket at the same path -- is left alone:
    removing it would cut that process's page off its channel. Returns whether the file was removed.
    """
    try:
        info = os.lstat(path)
        if (info.st_dev, info.st_ino) != bound:
            return False
        os.unlink(path)
    except OSError:
        return False
    return True


def bind_page_socket(path: Path) -> socket.socket:
    """The service's end: bound at ``path`` (mode 0600), non-blocking, with credentials on.

    A stale socket left at ``path`` by an earlier run is removed first (only a socket;
    anything else there is an error). A socket a running service is still bound to is not
    stale: removing it would leave that service's page without its channel (its HOLD
    then falls back to the floodable UDP port, and the file is gone for both once either
    service stops), so it is an error. Call after the footswitch port is bound, so that a
    second service on the same port has already failed.

    Raises
    ------
    PageChannelError
        If the directory is not this user's with mode 0700, ``path`` is not a socket, or
        another process is bound to the socket there.
    OSError
        If the socket cannot be bound, or the system has no ``SO_PASSCRED``.
    """
    _private_directory(path.parent, create=True)
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        pass
    else:
        if not stat.S_ISSOCK(info.st_mode):
            raise PageChannelError(f"page channel: {path} exists and is not a socket")
        if _answers(path):
            raise PageChannelError(
                f"page channel: {path} is in use by another running process (another "
                "teleweld serve?); stop it or set another page_socket"
            )
        os.unlink(path)
    passcred = getattr(socket, "SO_PASSCRED", None)
    if passcred is None:
        raise OSError(errno.ENOTSUP, "this system has no SO_PASSCRED: no page channel")
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, passcred, 1)
        sock.bind(str(path))  # no other user reaches it meanwhile: the directory is 0700
        os.chmod(path, 0o600)
        sock.setblocking(False)
    except OSError:
        sock.close()
        raise
    return sock


def receive_page(sock: socket.socket) -> tuple[bytes, int | None] | None:
    """One datagram waiting on the page socket and its sender's user id, or None.

    The user id is the kernel's (``SCM_CREDENTIALS``), not anything in the datagram; None
    when the datagram came without credentials (never on Linux with ``SO_PASSCRED``).
    """
    try:
        data, ancillary, _flags, _address = sock.recvmsg(
            _RECV_BYTES, socket.CMSG_SPACE(_CREDENTIALS.size)
        )
    except OSError:  # BlockingIOError (nothing waiting), InterruptedError
        return None
    uid = None
    for level, kind, payload in ancillary:
        if (
            level == socket.SOL_SOCKET
            and kind == getattr(socket, "SCM_CREDENTIALS", -1)
            and len(payload) >= _CREDENTIALS.size
        ):
            uid = _CREDENTIALS.unpack_from(payload)[1]
    return data, uid


class PageSender:
    """The GUI server's end: send to the service's page socket, if there is one of ours.

    Parameters
    ----------
    path : Path or None
        The service's page socket (:func:`page_socket_path`); None: never sends.
    """

    def __init__(self, path: Path | None) -> None:
        self.path = path
        self.sent = 0
        self.failed = 0
        self.last_error = ""
        self._sock: socket.socket | None = None
        if path is not None:
            self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
            self._sock.setblocking(False)

    def send(self, data: bytes) -> bool:
        """Send ``data``; whether it reached the service's socket.

        False: no service or no channel there, a directory not private to this user, or
        the socket's buffer full (the caller then uses the UDP port).
        """
        if self._sock is None or self.path is None:
            return False
        try:
            _private_directory(self.path.parent, create=False)
            self._sock.sendto(data, str(self.path))
        except OSError as exc:  # FileNotFoundError, ConnectionRefusedError, BlockingIOError
            self.failed += 1
            self.last_error = str(exc)
            return False
        self.sent += 1
        return True

    def close(self) -> None:
        """Close the socket."""
        if self._sock is not None:
            self._sock.close()
            self._sock = None
