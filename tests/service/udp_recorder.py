"""A UDP port on loopback that keeps every datagram it gets, with its monotonic arrival.

``UdpRecorder(decode)`` binds an ephemeral loopback port (:attr:`port`) and reads it in a
thread until :meth:`close`: ``data`` and ``times`` (:func:`time.monotonic` at arrival) for
every datagram, ``messages`` for those ``decode`` took (a datagram it refuses is kept in
``data`` only). :meth:`wait_for` waits for the first message a condition holds for (the
test's clock is then the system's, not a sleep of its own).
"""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable
from typing import Any

__all__ = ["UdpRecorder"]


class UdpRecorder:
    """Record the datagrams of a loopback UDP port (see the module's docstring)."""

    def __init__(self, decode: Callable[[bytes], Any] = bytes) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.port: int = self.sock.getsockname()[1]
        self.decode = decode
        self.data: list[bytes] = []
        self.times: list[float] = []
        self.messages: list[Any] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data = self.sock.recv(65536)
            except TimeoutError:
                continue
            self.times.append(time.monotonic())
            self.data.append(data)
            try:
                self.messages.append(self.decode(data))
            except ValueError:
                continue

    def wait_for(
        self, ready: Callable[[Any], bool], *, after: int = 0, timeout: float = 120.0
    ) -> Any:
        """The first message from index ``after`` on for which ``ready(message)`` holds.

        Waits for it; ``timeout`` is a hang guard.
        """
        deadline, seen = time.monotonic() + timeout, after
        while time.monotonic() < deadline:
            for message in self.messages[seen:]:
                if ready(message):
                    return message
            seen = len(self.messages)
            time.sleep(0.005)
        raise AssertionError(f"no message for which {ready} held within {timeout:g} s")

    def close(self, linger: float = 0.1) -> None:
        """Stop reading (after ``linger`` s for datagrams still in flight) and close."""
        time.sleep(linger)
        self._stop.set()
        self._thread.join(2)
        self.sock.close()
