"""The scripted welder watches the cell: a press from outside does not throw it out of step.

A whole cell over loopback (service, robot simulator, pose simulator whose welder gets a
copy of the telemetry). A press like the operator page's is sent at 4 s, a time the welder
did not plan (its own plan: hand over at 8 s near the wall). A person at the box would see
the cell extrapolating, move the hand back to the middle and take back; the robot would
keep welding forward. The truth: a straight-line weld travels one way, so the robot's
travel coordinate never falls back by more than the hand's wobble and tremor (a few mm;
the old scheduled welder pressed at 8 s into the page's handover, took back at once and
dragged the robot ~120 mm back along the finished seam).
"""

from __future__ import annotations

import itertools
import socket
import threading
import time

import numpy as np

from teleweld.security import SequenceCounter
from teleweld.service import Cell, parse_config
from teleweld.wire import decode_telemetry, seal_footswitch

PAGE_PRESS_S = 4.0
WELDER_PLAN = (8.0, 14.0)
DURATION = 16.0
BACK_STEP_MM = 10.0  # a line has no back-step of its own: wobble (1 mm RMS) and tremor only


class Telemetry:
    """The GUI server's stand-in: keeps every decoded telemetry message."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.1)
        self.port = self.sock.getsockname()[1]
        self.messages: list[dict] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self.messages.append(decode_telemetry(self.sock.recv(65536)))
            except TimeoutError:
                continue

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2)
        self.sock.close()


def page_press(address: tuple[str, int]) -> None:
    """One press as the page sends it (three copies of one datagram)."""
    datagram = seal_footswitch(None, SequenceCounter(time.time_ns()).next(), "gui")
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        for _ in range(3):
            sock.sendto(datagram, address)


def test_page_press_the_welder_did_not_plan_keeps_the_robot_going_forward():
    gui = Telemetry()
    config = parse_config(
        {
            "link": {"rsi_port": 0, "pose_port": 0, "footswitch_port": 0,
                     "telemetry_port": gui.port},
            "extrapolation": {"fit_window_s": 2.0},
        },
        source="test",
    )  # fmt: skip
    try:
        with Cell(config, duration=DURATION, presses=WELDER_PLAN, pattern="line") as cell:
            host, port = cell.addresses["footswitch"]
            time.sleep(PAGE_PRESS_S)
            page_press(("127.0.0.1" if host in ("", "0.0.0.0") else host, port))
            result = cell.wait()
    finally:
        gui.close()
    welder = result.pose_source
    assert welder is not None and welder.telemetry_seen > 0
    assert welder.watched
    kinds = [action.kind for action in welder.actions]
    # it saw the handover it did not cause: it moved back, then took back; it never pressed
    # to hand over (its hand was in the middle of the box, not near the wall, after 8 s)
    assert kinds == ["reposition", "press-take-back"], welder.actions
    t_move, t_back = (action.t for action in welder.actions)
    assert PAGE_PRESS_S < t_move < WELDER_PLAN[0]
    assert t_back > t_move + 3.0  # the 3 s move is over before it takes back
    states = [m["state"] for m in gui.messages if m["phase"] == "running"]
    switches = [b for a, b in itertools.pairwise(states) if a != b]
    assert switches[0] == "extrapolating" and "extrapolating" not in switches[1:]
    assert states[-1] == "tracking"
    # the robot's travel coordinate (along its net motion) never falls back
    position = result.robot.poses[:, :3]
    travel = position[-1] - position[0]
    assert np.linalg.norm(travel) > 20.0  # it did weld along
    along = (position - position[0]) @ (travel / np.linalg.norm(travel))
    fall_back = float(np.max(np.maximum.accumulate(along) - along))
    assert fall_back < BACK_STEP_MM, f"the robot fell back {fall_back:.1f} mm along the seam"
