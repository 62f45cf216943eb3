"""A fresh RSI session whose first packets queued together is no earlier session.

A KUKA counts every cycle whose reply did not arrive in time in ``<Delay D>``, from 0 at
the start of its RSI session. A robot whose session's first packet already counts more
than ``STALE_DELAY`` late replies is still in a session this service never answered: it
holds a correction the service does not know, and a zero would be a jump, so it is not
answered. But when the service reads a fresh robot's first packets only after some of them
queued (the service was busy or descheduled as RSI started, or the robot sent a catch-up
burst), the newest of them has counted every one before it as late: that is still the
session's first packet saying 0, and the robot must be served.

The robot is a forged one (the standard library's XML); the link's clock is a fake one.
Truths from the protocol: the Delay of the first packet of the session decides; a robot
whose first packet already says 300 stays unanswered however many packets queued.
"""

from __future__ import annotations

import socket
import time
import xml.etree.ElementTree as ET

import pytest

from teleweld.robot import CorrectionLimits, default_rsi_config
from teleweld.service import RsiLink

LIMITS = CorrectionLimits(total=(300, 300, 300, 15, 15, 15), step=(1, 1, 1, 0.5, 0.5, 0.5))
POSE = (445.0, 0.0, 900.0, 180.0, 0.0, 180.0)


def rob(ipoc: int, delay: int | None) -> bytes:
    root = ET.Element("Rob", {"Type": "KUKA"})
    attrs = {a: repr(float(v)) for a, v in zip("XYZABC", POSE, strict=True)}
    ET.SubElement(root, "RIst", attrs)
    ET.SubElement(root, "RSol", attrs)
    if delay is not None:  # None: a packet without the <Delay> its configuration sends
        ET.SubElement(root, "Delay", {"D": str(delay)})
    ET.SubElement(root, "IPOC").text = str(ipoc)
    return ET.tostring(root)


class Robot:
    """A robot socket and a link on a fake clock; ``burst`` queues packets, then one read."""

    def __init__(self) -> None:
        self.server = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.server.bind(("127.0.0.1", 0))
        self.now = [10**9]
        self.link = RsiLink(
            self.server, default_rsi_config(), limits=LIMITS, clock=lambda: self.now[0]
        )
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.2)

    def burst(self, packets: list[tuple[int, int | None]]):
        """Send (IPOC, Delay) packets back to back, let them queue, read and answer once."""
        for ipoc, delay in packets:
            self.sock.sendto(rob(ipoc, delay), self.server.getsockname())
        time.sleep(0.05)  # all queued before the link reads (loopback: no loss)
        self.now[0] += 4_000_000
        packet = self.link.receive(0.5)
        if packet is not None:
            self.link.reply(packet, (0.0,) * 6)
        return packet

    def replies(self) -> list[int]:
        """The IPOCs of every reply waiting at the robot."""
        got = []
        while True:
            try:
                data = self.sock.recv(65536)
            except TimeoutError:
                return got
            got.append(int(ET.fromstring(data).find("IPOC").text))

    def stale_alarms(self, packet) -> list[str]:
        return [text for _kind, text in packet.alarms if "earlier RSI session" in text]

    def close(self) -> None:
        self.server.close()
        self.sock.close()


@pytest.fixture
def robot():
    r = Robot()
    yield r
    r.close()


def test_a_fresh_robots_first_packets_read_together_are_served(robot):
    # RSI started: IPOC 1000 + 4k, and every packet after the first found no reply in
    # time (the service read none of them yet), so Delay k
    packet = robot.burst([(1000 + 4 * k, k) for k in range(40)])
    assert packet is not None and packet.sequence == 1000 + 4 * 39
    assert robot.stale_alarms(packet) == []
    assert robot.link.describe()["unanswered_stale"] == 0
    got = robot.replies()
    assert 1000 + 4 * 39 in got  # the newest packet was answered
    # and the session goes on: the next packet (Delay 40: the replies came too late for
    # the robot's queued cycles) is answered too
    packet = robot.burst([(1000 + 4 * 40, 40)])
    assert packet is not None and robot.replies() == [1000 + 4 * 40]


def test_a_robot_back_after_a_silence_with_a_queued_start_is_served(robot):
    robot.burst([(1000 + 4 * k, 0) for k in range(3)])  # locked, served
    for k in range(3, 10):
        robot.burst([(1000 + 4 * k, 0)])
    robot.replies()
    robot.now[0] += 2 * 10**9  # 2 s of silence: the robot stopped RSI, and starts again
    packet = robot.burst([(8 + 4 * k, k) for k in range(40)])
    assert packet is not None and robot.stale_alarms(packet) == []
    assert robot.link.describe()["sessions"] == 2
    assert 8 + 4 * 39 in robot.replies()


@pytest.mark.parametrize("queued", [1, 40])
def test_a_robot_whose_first_packet_counts_300_late_stays_unanswered(robot, queued):
    # the service started under a robot still in its RSI session: its first packet here
    # already counts 300 late replies (and each later one more)
    packet = robot.burst([(5000 + 4 * k, 300 + k) for k in range(queued)])
    if packet is not None:  # the handshake needs three packets; one queued is not a lock
        assert robot.stale_alarms(packet)
    assert robot.replies() == []
    assert robot.link.describe()["unanswered_stale"] >= 1


def test_a_session_that_starts_without_the_promised_delay_is_not_commanded(robot):
    # the robot's configuration (teleweld's example) sends DEF_Delay, but its packets carry
    # none: a robot still holding an earlier session's correction would look exactly like
    # this after a restart of the service, and zero (absolute) would jump it back
    packet = None
    for k in range(6):
        packet = robot.burst([(7000 + 4 * k, None)]) or packet
    assert packet is not None  # locked: it is the robot, only never commanded
    alarms = [text for _kind, text in packet.alarms if "no <Delay>" in text]
    assert alarms and "DEF_Delay" in alarms[0]
    assert robot.replies() == []
    assert robot.link.describe()["unanswered_stale"] == 6


def test_a_relative_mode_session_without_delay_is_answered():
    # relative mode: a restarted service sends changes, zero is no change, so no jump
    server = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    server.bind(("127.0.0.1", 0))
    now = [10**9]
    link = RsiLink(
        server, default_rsi_config(), limits=LIMITS, mode="relative", clock=lambda: now[0]
    )
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(0.5)
    try:
        for k in range(5):
            sock.sendto(rob(7000 + 4 * k, None), server.getsockname())
            now[0] += 4_000_000
            packet = link.receive(0.5)
            if packet is not None:
                link.reply(packet, (0.0,) * 6)
        got = [int(ET.fromstring(sock.recv(65536)).find("IPOC").text) for _ in range(5)]
    finally:
        server.close()
        sock.close()
    assert got == [7000 + 4 * k for k in range(5)]  # handshake and session, all answered
