"""``[rsi] robot_address`` names the robot by the source address its packets carry.

The session compares the address of every would-be robot's packet with the configured
one, so a name (``localhost``) never matched any packet: the configured robot was counted
foreign and never answered, while ``serve --check`` called the configuration OK
(benchmarks/attack_live/dual_stack.py). A name is now refused with an error naming the
field. Behind a dual-stack socket (``rsi_host = "::"``) an IPv4 robot's packets come
from its IPv4-mapped IPv6 address (RFC 4291, 2.5.5.2: ``::ffff:a.b.c.d`` is the IPv4
host a.b.c.d), which is the configured IPv4 robot.
"""

from __future__ import annotations

import pytest

from teleweld.service import RsiSettings
from teleweld.service._robotsession import RobotSession


@pytest.mark.parametrize(
    ("text", "robot"),
    [
        ("", None),
        ("10.0.0.7", ("10.0.0.7", 0)),
        ("10.0.0.7:49152", ("10.0.0.7", 49152)),
        ("fe80::1", ("fe80::1", 0)),
        ("[fe80::1]:49152", ("fe80::1", 49152)),
        ("::ffff:10.0.0.7", ("10.0.0.7", 0)),
    ],
)
def test_a_numeric_robot_address_is_taken(text, robot):
    assert RsiSettings(robot_address=text).robot() == robot


@pytest.mark.parametrize("text", ["localhost", "kuka.local:49152", "10.0.0.7:99999", "[fe80::1"])
def test_a_robot_address_that_no_packet_can_carry_is_refused(text):
    with pytest.raises(ValueError, match="robot_address"):
        RsiSettings(robot_address=text)


def test_an_ipv4_robot_behind_a_dual_stack_socket_is_the_configured_one():
    session = RobotSession(robot=RsiSettings(robot_address="127.0.0.1").robot())
    assert session.classify(("::ffff:127.0.0.1", 5000, 0, 0)) is None  # may lock
    assert session.classify(("::ffff:127.0.0.2", 5000, 0, 0)) is False
    assert session.classify(("::1", 5000, 0, 0)) is False
    assert session.offer(("::ffff:127.0.0.1", 5000, 0, 0), 0, 0)
