"""The pose simulator says when its time 0 was, so another process can put events on it.

Its ``started`` is a :func:`time.monotonic` reading: it lies between the call of ``run`` and
the first datagram's arrival, and a press scheduled at ``p`` s arrives no earlier than
``started + p`` (the stream sleeps until each due time, it never sends early). Lower and
upper bounds only: a slow machine moves the arrivals later, never across a bound.
"""

from __future__ import annotations

import socket
import time

import pytest
from udp_recorder import UdpRecorder

from teleweld.service import PoseSimulator
from teleweld.wire import decode_footswitch, decode_pose

PRESS_S = 0.2


@pytest.mark.parametrize("watching", [False, True], ids=["scheduled", "watching"])
def test_started_is_the_time_zero_of_the_stream_and_its_presses(watching):
    poses, presses = UdpRecorder(), UdpRecorder()
    telemetry = None
    if watching:  # a welder that watches a cell which never speaks: it presses nothing
        telemetry = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        telemetry.bind(("127.0.0.1", 0))
    simulator = PoseSimulator(
        port=poses.port,
        footswitch_port=presses.port,
        duration=0.5,
        presses=(PRESS_S,),
        pattern="line",
        telemetry=telemetry,
    )
    try:
        before = time.monotonic()
        result = simulator.run()
    finally:
        poses.close()
        presses.close()
    assert result.watched is watching
    assert before <= result.started <= poses.times[0]
    assert all(decode_pose(d).t >= 0 for d in poses.data)
    if watching:
        assert result.presses == 0 and presses.times == []
    else:
        assert result.presses == 1
        assert len(presses.times) == simulator.repeat
        assert {decode_footswitch(d).seq for d in presses.data} == {
            decode_footswitch(presses.data[0]).seq
        }
        assert presses.times[0] >= result.started + PRESS_S
