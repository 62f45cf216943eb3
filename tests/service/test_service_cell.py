"""The whole cell as processes: service, robot simulator and pose simulator over loopback.

Each test runs a short cell (a few seconds, a 2 s fit window) and asserts on counts and on
the trajectory the robot simulator executed, never on timing.
"""

import json
import os
import signal
import socket
import threading
import time

import numpy as np

from teleweld.robot import DEFAULT_START_POSE
from teleweld.security import unseal
from teleweld.service import Cell, parse_config

START = np.array(DEFAULT_START_POSE)
TOTAL = np.array([300.0] * 3 + [15.0] * 3)  # the service's default correction limits
STEP = np.array([1.0] * 3 + [0.5] * 3)
RUNS_THROUGH = {"robot_options": {"max_late": 10_000}}
"""The robot simulator runs through a loaded machine's late replies: at its default limit of
100 it stopped after 3 s of such a run, before the press (or the pose source's kill) the test
is about. The stalled-service test counts them."""


class TelemetryReceiver:
    """A tiny GUI server stand-in: keeps every telemetry datagram (sealed with ``key``)."""

    def __init__(self, key=None):
        self.key = key
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.1)
        self.port = self.sock.getsockname()[1]
        self.messages = []
        self.oversize = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        while not self._stop.is_set():
            try:
                data = self.sock.recv(65536)
            except TimeoutError:
                continue
            if self.key is not None:  # a keyed service seals its telemetry
                data = unseal(self.key, "telemetry", data)
            if len(data) > 2048:
                self.oversize += 1
            self.messages.append(json.loads(data.decode("utf-8")))

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(2)
        self.sock.close()


def cell_config(telemetry_port):
    return parse_config(
        {
            "link": {"rsi_port": 0, "pose_port": 0, "footswitch_port": 0,
                     "telemetry_port": telemetry_port},
            "extrapolation": {"fit_window_s": 2.0},
        },
        source="test",
    )  # fmt: skip


def check_within_limits(robot):
    poses = robot.poses
    assert np.all(np.isfinite(poses))
    correction = poses - START
    assert np.all(np.abs(correction) <= TOTAL + 1e-9)
    assert np.all(np.abs(np.diff(correction, axis=0)) <= STEP + 1e-9)


def test_footswitch_press_over_udp_switches_to_extrapolating():
    with TelemetryReceiver() as gui:
        with Cell(
            cell_config(gui.port), duration=5.0, presses=(3.0,), pattern="line", **RUNS_THROUGH
        ) as cell:
            result = cell.wait()
    service, robot = result.service, result.robot
    assert service.footswitch["presses"] == 1  # sent 3 times, taken once
    assert service.footswitch["duplicates"] == 2
    states = [m["state"] for m in gui.messages]
    assert "extrapolating" in states
    assert states.index("extrapolating") > states.index("tracking")
    kinds = [e["kind"] for m in gui.messages for e in m["events"]]
    assert "fit" in kinds and "state" in kinds
    assert service.state == "extrapolating"
    assert gui.oversize == 0
    assert robot.malformed == 0 and robot.mismatched == 0
    check_within_limits(robot)


def test_pose_source_killed_mid_weld_raises_the_watchdog_and_the_robot_holds():
    with TelemetryReceiver() as gui:
        config = cell_config(gui.port)
        with Cell(
            config, duration=5.0, pattern="line", kill_pose_source_after=2.5, **RUNS_THROUGH
        ) as cell:
            result = cell.wait()
    service, robot = result.service, result.robot
    assert result.pose_source is None  # killed
    silent = [a for a in service.alarms if a["kind"] == "watchdog" and "silent" in a["message"]]
    assert len(silent) == 1
    assert service.watchdog
    assert gui.messages[-1]["link"]["watchdog"] is True
    assert any(m["link"]["watchdog"] is False for m in gui.messages)  # it was tracking before
    check_within_limits(robot)
    moved = np.ptp(robot.poses[: len(robot.poses) // 2, :3], axis=0).max()
    assert moved > 1.0  # the robot followed the welder before the kill
    last_second = robot.poses[-250:]
    np.testing.assert_array_equal(last_second, np.broadcast_to(last_second[0], last_second.shape))


def test_a_stalled_service_is_counted_late_like_the_robot_counts_it():
    with TelemetryReceiver() as gui:
        config = cell_config(gui.port)
        cell = Cell(config, duration=4.0, pattern="line", robot_options={"max_late": 10_000})
        with cell:
            time.sleep(1.5)
            pid = cell.service.process.pid
            os.kill(pid, signal.SIGSTOP)
            time.sleep(0.2)
            os.kill(pid, signal.SIGCONT)
            result = cell.wait()
    service, robot = result.service, result.robot
    assert robot.late >= 2  # the robot saw the stall
    assert service.robot_late == int(robot.delays[-1])  # the robot's count, as it sent it
    assert service.late == service.robot_late
    assert service.superseded >= 1  # the backlog was skipped to the newest packet
    assert service.malformed == 0
    check_within_limits(robot)


def test_with_a_key_the_cell_seals_every_datagram_and_the_press_is_taken():
    """The demo's Cell hands [auth]'s key to its pose simulator; the service takes only
    sealed datagrams, and refuses nothing of the simulator's."""
    with TelemetryReceiver(key=bytes(range(32))) as gui:
        config = parse_config(
            {
                "link": {"rsi_port": 0, "pose_port": 0, "footswitch_port": 0,
                         "telemetry_port": gui.port},
                "extrapolation": {"fit_window_s": 2.0},
                "auth": {"key": bytes(range(32)).hex()},
            },
            source="test",
        )  # fmt: skip
        with Cell(config, duration=5.0, presses=(3.0,), pattern="line", **RUNS_THROUGH) as cell:
            result = cell.wait()
    service = result.service
    assert service.pose["authenticated"] and service.footswitch["authenticated"]
    assert service.pose["admitted_from"].get("welder-sim", 0) > 100  # 50 Hz for ~5 s
    assert service.pose["refused"] == 0 and service.footswitch["refused_reasons"].keys() <= {
        "duplicate"
    }
    assert service.footswitch["presses"] == 1 and service.footswitch["duplicates"] == 2
    assert "extrapolating" in [m["state"] for m in gui.messages]
    check_within_limits(result.robot)
