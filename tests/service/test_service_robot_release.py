"""A robot that falls silent is named when its lock is released, and in the summary.

Truth: the robot's own UDP address (the test's socket), which locked by the handshake; after
``session_timeout_s`` of silence on the link's clock its lock is released. Before, the log
said "the robot at None is silent" (the address was read after the release) and the
summary "robot None (RKorr (cartesian))", leaving an integrator to guess which robot it was.
"""

import logging
import socket

import numpy as np

from teleweld.robot import DEFAULT_START_POSE, RobotSimulator, default_rsi_config
from teleweld.service import LatencyStats, RsiLink, ServiceSummary


def test_a_silent_robot_is_named_in_the_release_warning_and_the_summary(caplog):
    server = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    server.bind(("127.0.0.1", 0))
    now = [0]
    link = RsiLink(server, default_rsi_config(), handshake=1, clock=lambda: now[0])
    robot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    robot.bind(("127.0.0.1", 0))
    robot.settimeout(5.0)
    address = f"127.0.0.1:{robot.getsockname()[1]}"
    formatter = RobotSimulator(port=server.getsockname()[1])
    try:
        for k in range(3):
            now[0] += 4_000_000
            robot.sendto(
                formatter.rob_packet(100 + 4 * k, DEFAULT_START_POSE, 0), server.getsockname()
            )
            packet = link.receive(5.0)
            assert packet is not None
            link.hold(packet)
            robot.recv(65536)
        assert link.describe()["robot"] == address
        now[0] += 600_000_000  # over the default session timeout of 0.5 s
        with caplog.at_level(logging.WARNING, logger="teleweld.service"):
            assert link.receive(0.001) is None
    finally:
        robot.close()
        server.close()
    assert f"the robot at {address} is silent: its lock is released" in caplog.text
    facts = link.describe()
    assert facts["robot"] is None and facts["released"] == address
    nothing = LatencyStats.from_ns(np.zeros(0))
    summary = ServiceSummary(
        "duration", 1.0, 3, 3, 3, 0, 0, 0, 0, 0, 0, 0, {}, 0,
        {"received": 0, "accepted": 0, "malformed": 0, "rejected": 0},
        {"received": 0, "presses": 0, "duplicates": 0, "malformed": 0},
        {"sent": 0, "dropped": 0}, 0, False, "tracking", "running", (), (), None,
        nothing, nothing, nothing, robot=facts,
    )  # fmt: skip
    line = next(x for x in summary.lines() if x.startswith("robot "))
    assert line.startswith(f"robot {address}, silent at the end, (RKorr")
