"""The scripted welder watches the cell: a press from outside does not throw it out of step.

A whole cell over loopback (service, robot simulator, pose simulator whose welder gets a
copy of the telemetry). A press like the operator page's is sent at about 2 s, as soon as
the cell can hand over, a time the welder did not plan (its own plan: hand over at 8 s
near the wall). A person at the box would see the cell extrapolating, move the hand back to
the middle and take back; the robot would keep welding forward. The truth: a straight-line
weld travels one way, so the robot's travel coordinate never falls back by more than the
hand's wobble and tremor (a few mm; the old scheduled welder pressed at 8 s into the page's
handover, took back at once and dragged the robot ~120 mm back along the finished seam).

The checks do not depend on when the processes start or how far their clocks drift apart
under load. The press waits for the cell's own clock (its telemetry), not for a sleep of
the test's: a child process that starts late shifts every clock but the cell's. The
welder's times are compared with the press on the welder's clock (the stream's start,
``PoseSimResult.started``). The robot's late-reply limit is raised: a loaded machine
answers some 4 ms cycles late, the robot holds its correction for them
(tests/service/test_service_cell.py checks the count), and the welder's behaviour is the
subject here. And the run ends before the welder, whose own handover is still due, brings
the hand near the wall again (see ``DURATION``).
"""

from __future__ import annotations

import itertools
import socket
import time

import numpy as np
from udp_recorder import UdpRecorder

from teleweld.security import SequenceCounter
from teleweld.service import Cell, parse_config
from teleweld.wire import decode_telemetry, seal_footswitch

FIT_WINDOW_S = 2.0
PAGE_MARGIN_S = 0.2
"""The page presses as soon as the cell can hand over: ``PAGE_MARGIN_S`` after its fit
window is full (on the cell's clock, telemetry ``t``), and again after a refusal, as an
operator would. Early, because a loaded machine stretches the cell's 4 ms cycles (its clock
then runs slow against the welder's), and the press must come before the welder's own plan
at 8 s of its clock."""
WELDER_PLAN = (8.0, 10.0)
DURATION = 11.0
"""The robot's run (the pose simulator streams 1 s longer). After the page's handover at
about 2 s the hand is back from its move 3.5 s later, 35 mm past the box middle (it travels
10 mm/s on during the 0.5 s delay and the 3 s move); its own planned handover is still due,
and it reaches the wall's warning zone (118 mm past the middle) about 8.3 s later, near
14 s: it would press then, rightly. The stream ends at 12 s, before."""
MAX_LATE = 100_000  # a late reply is a held correction; no loaded machine reaches this
BACK_STEP_MM = 10.0  # a line has no back-step of its own: wobble (1 mm RMS) and tremor only


def page_press(address: tuple[str, int]) -> float:
    """One press as the page sends it (three copies of one datagram); its monotonic time."""
    datagram = seal_footswitch(None, SequenceCounter(time.time_ns()).next(), "gui")
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sent = time.monotonic()
        for _ in range(3):
            sock.sendto(datagram, address)
    return sent


def press_when_it_can_hand_over(gui: UdpRecorder, address: tuple[str, int]) -> float:
    """The page's press, once the cell can take it (see ``PAGE_MARGIN_S``); its time."""
    running = gui.wait_for(lambda m: m["phase"] == "running")["t"]
    gui.wait_for(lambda m: m["t"] >= running + FIT_WINDOW_S + PAGE_MARGIN_S)
    for _ in range(20):
        seen = len(gui.messages)
        pressed = page_press(address)
        answer = gui.wait_for(
            lambda m: any(e["kind"] in ("refused", "state") for e in m["events"]), after=seen
        )
        if not any(e["kind"] == "refused" for e in answer["events"]):
            return pressed
        time.sleep(PAGE_MARGIN_S)
    raise AssertionError("the cell refused every press of the page")


def test_page_press_the_welder_did_not_plan_keeps_the_robot_going_forward():
    gui = UdpRecorder(decode_telemetry)  # the GUI server's stand-in
    config = parse_config(
        {
            "link": {"rsi_port": 0, "pose_port": 0, "footswitch_port": 0,
                     "telemetry_port": gui.port},
            "extrapolation": {"fit_window_s": FIT_WINDOW_S},
        },
        source="test",
    )  # fmt: skip
    try:
        cell = Cell(
            config,
            duration=DURATION,
            presses=WELDER_PLAN,
            pattern="line",
            robot_options={"max_late": MAX_LATE},
        )
        with cell:
            host, port = cell.addresses["footswitch"]
            local = "127.0.0.1" if host in ("", "0.0.0.0") else host
            pressed = press_when_it_can_hand_over(gui, (local, port))
            result = cell.wait()
    finally:
        gui.close()
    assert result.robot is not None and result.robot.stop_reason == "duration", result.robot
    welder = result.pose_source
    assert welder is not None and welder.telemetry_seen > 0
    assert welder.watched
    kinds = [action.kind for action in welder.actions]
    # it saw the handover it did not cause: it moved back, then took back; it never pressed
    # to hand over (its hand was back from the wall after 8 s and the run ends before it
    # comes near the wall again)
    assert kinds == ["reposition", "press-take-back"], welder.actions
    t_move, t_back = (action.t for action in welder.actions)
    # The move was decided after the press, before the welder's own plan. An action's t is
    # its frame's due time, at most max_behind before the moment the frame went out (the
    # welder saw the cell extrapolating at that moment, after the press).
    t_press = pressed - welder.started
    assert t_press - welder.max_behind_ms / 1e3 < t_move < WELDER_PLAN[0], (t_press, welder)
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
