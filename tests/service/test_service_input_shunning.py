"""Shunning on one input port, through the real gate and a real loopback socket.

Truths by construction: how many datagrams of which kind the test sent, from which address,
at which (given) time; the thresholds are the module's documented constants.
"""

from __future__ import annotations

import socket
import time

import pytest

from teleweld.service._inputs import ADMITTED_STRIKES, FLOOD_STRIKES, MAX_PER_CYCLE, _Port
from teleweld.wire import seal_footswitch

KEY = bytes(range(32))


@pytest.fixture
def sockets():
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", 0))
    receiver.setblocking(False)
    receiver.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sender.bind(("127.0.0.1", 0))
    yield receiver, sender
    receiver.close()
    sender.close()


def drain(port, receiver, now):
    """Every waiting datagram through the gate (budget-sized reads): the admitted ones."""
    got = []
    time.sleep(0.05)  # loopback delivery of what was sent
    while True:
        before = port.counts["received"]
        got += list(port.messages(receiver, now))
        if port.counts["received"] - before < MAX_PER_CYCLE:
            return got


def bad_mac(seq):
    data = seal_footswitch(KEY, seq, "pedal")
    return data[:-1] + bytes([data[-1] ^ 1])


def test_an_admitted_address_flooding_bad_macs_is_shunned_until_the_second_ends(sockets):
    receiver, sender = sockets
    port = _Port("footswitch", KEY, 100.0, 20.0)
    seq = time.time_ns() // 1000
    sender.sendto(seal_footswitch(KEY, seq, "pedal"), receiver.getsockname())
    got = drain(port, receiver, 10.0)
    assert len(got) == 1  # the pedal's genuine press: its address is admitted
    port.admitted(got[0][1], "pedal")
    for k in range(ADMITTED_STRIKES + 100):
        sender.sendto(bad_mac(seq + 1 + k), receiver.getsockname())
    assert drain(port, receiver, 10.5) == []
    assert port.reasons["bad-mac"] == ADMITTED_STRIKES  # MACs checked: 200, no more
    assert port.reasons["flooding"] == 100  # the rest dropped unopened
    assert port.counts["admitted_shunned"] == 1
    sender.sendto(seal_footswitch(KEY, seq + 10**6, "pedal"), receiver.getsockname())
    assert drain(port, receiver, 10.9) == []  # still this second: even a genuine one
    sender.sendto(seal_footswitch(KEY, seq + 10**6 + 1, "pedal"), receiver.getsockname())
    assert len(drain(port, receiver, 11.6)) == 1  # a new second: heard again


def test_a_never_admitted_address_is_shunned_after_flood_strikes(sockets):
    receiver, sender = sockets
    port = _Port("footswitch", KEY, 100.0, 20.0)
    for k in range(FLOOD_STRIKES + 30):
        sender.sendto(bad_mac(k), receiver.getsockname())
    drain(port, receiver, 3.0)
    assert port.reasons["bad-mac"] == FLOOD_STRIKES and port.reasons["flooding"] == 30


def test_a_cycle_reads_at_most_its_budget(sockets):
    receiver, sender = sockets
    port = _Port("footswitch", KEY, 100.0, 20.0)
    for k in range(MAX_PER_CYCLE + 10):
        sender.sendto(b"x%d" % k, receiver.getsockname())
    time.sleep(0.05)
    list(port.messages(receiver, 0.0))
    assert port.counts["received"] == MAX_PER_CYCLE and port.counts["budget_exhausted"] == 1


def test_the_after_reply_drain_reads_only_within_a_begun_cycle_and_its_budget():
    from teleweld.cell import CycleInput
    from teleweld.service import InputSockets

    pose, foot = (
        socket.socket(socket.AF_INET, socket.SOCK_DGRAM),
        socket.socket(socket.AF_INET, socket.SOCK_DGRAM),
    )
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        for s in (pose, foot):
            s.bind(("127.0.0.1", 0))
            s.setblocking(False)
        inputs = InputSockets(pose, foot)
        for k in range(2 * MAX_PER_CYCLE):
            sender.sendto(b"x%d" % k, pose.getsockname())
        time.sleep(0.05)
        inputs.drain_after_reply(0.0)  # before any cycle: nothing read (the backlog is stale)
        assert inputs.pose["received"] == 0
        inputs.drain_before_reply(CycleInput(), 0.0)  # drops the backlog of 512 unread
        for k in range(MAX_PER_CYCLE + 50):
            sender.sendto(b"y%d" % k, pose.getsockname())
        time.sleep(0.05)
        start = inputs.pose["received"]
        inputs.drain_before_reply(CycleInput(), 0.004)
        inputs.drain_after_reply(0.004)
        inputs.drain_after_reply(0.004)  # a second call in the same cycle: its budget is spent
        assert inputs.pose["received"] - start == MAX_PER_CYCLE
        assert inputs.pose["budget_exhausted"] == 1
    finally:
        for s in (pose, foot, sender):
            s.close()
