"""What the scripted welder sees: the telemetry copy, decoded; hostile bytes dropped."""

from __future__ import annotations

import socket
import time

import pytest

from teleweld.control import InputBox
from teleweld.service import ServiceConfig
from teleweld.service._telemetry import TelemetrySender
from teleweld.service._watch import StateWatcher
from teleweld.wire import TelemetryEncoder

POSE = [150.0, 0.0, 0.0, 0.0, 15.0, 0.0]


def telemetry(cycle: int, state: str, phase: str = "running") -> bytes:
    encoder = TelemetryEncoder(InputBox())
    return encoder.encode(cycle, cycle * 0.004, state, POSE, POSE, 50.0, False, cycle, 0, 0,
                          False, phase, None)  # fmt: skip


def bound() -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    return sock


def poll_until(watcher: StateWatcher, now: float, count: int) -> str | None:
    """Poll until ``count`` datagrams were handled (loopback delivery is not instant)."""
    deadline = time.monotonic() + 5.0
    state = watcher.poll(now)
    while watcher.seen + watcher.bad < count and time.monotonic() < deadline:
        time.sleep(0.01)
        state = watcher.poll(now)
    return state


def test_sender_copies_every_datagram_to_the_copy_port():
    main, copy = bound(), bound()
    main.settimeout(2.0)
    copy.settimeout(2.0)
    sender = TelemetrySender("127.0.0.1", main.getsockname()[1], copy_port=copy.getsockname()[1])
    try:
        assert sender.send(b"one") and sender.send(b"two")
        assert [main.recv(64), main.recv(64)] == [b"one", b"two"]
        assert [copy.recv(64), copy.recv(64)] == [b"one", b"two"]
        assert sender.sent == 2 and sender.dropped == 0 and sender.copy_dropped == 0
    finally:
        sender.close()
        main.close()
        copy.close()


def test_watcher_keeps_the_last_valid_state_and_drops_hostile_bytes():
    sock = bound()
    watcher = StateWatcher(sock, stale_s=0.5)
    address = sock.getsockname()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as out:
        for data in (
            telemetry(1, "tracking"),
            b"\xff\xfe not json",
            b'{"type": "telemetry", "v": 1, "state": "flying"}',
            telemetry(2, "extrapolating"),
            b"{" * 5000,
        ):
            out.sendto(data, address)
        assert poll_until(watcher, 10.0, 5) == "extrapolating"
        assert (watcher.seen, watcher.bad) == (2, 3)
        # stale after 0.5 s without a valid datagram: it sees nothing
        assert watcher.poll(10.4) == "extrapolating"
        assert watcher.poll(10.6) is None
        # a cell that does not run yet shows no state to act on
        out.sendto(telemetry(3, "tracking", phase="waiting-for-camera"), address)
        assert poll_until(watcher, 11.0, 6) is None
        assert watcher.seen == 3  # a valid datagram, fresh: None is for the phase
    watcher.close()


def test_copy_port_is_a_role_of_its_own():
    with pytest.raises(ValueError, match="telemetry_copy_port"):
        ServiceConfig().with_ports(telemetry_copy_port=49155)
    with pytest.raises(ValueError, match="telemetry_copy_port must be"):
        ServiceConfig().with_ports(telemetry_copy_port=70000)
