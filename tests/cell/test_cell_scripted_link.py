"""A second RobotLink, written only against the protocol, drives the service's loop.

A robot session is recorded from :class:`teleweld.service.RsiLink` over real loopback UDP
(an independent client sends RSI packets), written as a packet log, and replayed by
:class:`teleweld.cell.ScriptedLink` through the very loop that serves the real robot. The
truths come from the recorded packets: holds exactly while the robot's pose was unknown, the
late-limit alarm at the packet whose Delay reached the limit, and a correction that follows
a hand moving at a known constant speed.
"""

from __future__ import annotations

import socket

import numpy as np
import pytest

from teleweld.cell import CellCycle, CycleInput, RobotLink, ScriptedLink, write_packet_log
from teleweld.robot import DEFAULT_START_POSE, RobotSimulator, default_rsi_config
from teleweld.service import (
    CycleReporter,
    InputSockets,
    RsiLink,
    Service,
    cell_settings,
    parse_config,
)
from teleweld.service._loop import _Timing
from teleweld.wire import encode_footswitch

DT = 0.004
N = 400
NO_POSE = 3  # the first packets carry no pose
LATE_AT = 250  # the packet whose Delay reaches the limit (100), rising by one per packet
SPEED = 10.0  # mm/s of the hand in y


def record_session(path) -> list:
    server = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    server.bind(("127.0.0.1", 0))
    now = [0]  # the link's clock: the robot's packets arrive 4 ms apart
    link = RsiLink(server, default_rsi_config(), handshake=1, clock=lambda: now[0])
    robot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    robot.settimeout(5.0)
    formatter = RobotSimulator(port=server.getsockname()[1])
    packets = []
    for k in range(N):
        ipoc = 5000 + 4 * k
        if k < NO_POSE:  # with the <Delay> its configuration sends (no pose yet)
            data = f'<Rob Type="KUKA"><Delay D="0"/><IPOC>{ipoc}</IPOC></Rob>'.encode()
        else:
            data = formatter.rob_packet(ipoc, DEFAULT_START_POSE, _delay(k))
        now[0] += 4_000_000
        robot.sendto(data, server.getsockname())
        packet = link.receive(5.0)
        assert packet is not None
        link.hold(packet)
        robot.recv(65536)
        packets.append(packet)
    robot.close()
    server.close()
    assert write_packet_log(path, packets) == N
    return packets


def _delay(k: int) -> int:
    return min(max(k - (LATE_AT - 100), 0), 100)


class HandScript:
    """Stands in for the pose socket: a frame every 20 ms of a hand moving at SPEED in y."""

    def drain_before_reply(self, cycle_input: CycleInput, t_read: float) -> None:
        k = round(t_read / DT)
        if k % 5 == 0:
            cycle_input.add_frame(t_read, t_read, (150.0, SPEED * t_read, 0.0, 0.0, 15.0, 0.0))

    def drain_after_reply(self, t_read: float) -> None:
        """Nothing waits after the reply: the script's one frame was read before it."""


def test_rsi_link_records_the_robots_clock_pose_and_late_count(tmp_path):
    packets = record_session(tmp_path / "robot.jsonl")
    assert [p.t for p in packets] == pytest.approx(DT * (1 + np.arange(N)))  # IPOC in ms
    assert [p.pose is None for p in packets] == [k < NO_POSE for k in range(N)]
    assert [p.late for p in packets[NO_POSE:]] == [_delay(k) for k in range(NO_POSE, N)]
    assert len({p.sender for p in packets}) == 1  # the sender is kept with each packet


def test_a_scripted_link_drives_the_service_loop(tmp_path):
    record_session(tmp_path / "robot.jsonl")
    config = parse_config(
        {"link": {"rsi_port": 0, "pose_port": 0, "footswitch_port": 0, "telemetry": False}},
        source="test",
    )
    settings = cell_settings(config)
    with Service(config) as service:
        link = ScriptedLink(tmp_path / "robot.jsonl", on_end=service.stop)
        assert isinstance(link, RobotLink)  # it has the protocol's four methods
        cycle = CellCycle(settings)
        reporter = CycleReporter(config.box, None)
        try:
            service._serve(link, cycle, HandScript(), reporter, _Timing(N), None)
        finally:
            cycle.close()
    holds = [k for k, (_, correction) in enumerate(link.answers) if correction is None]
    assert holds == list(range(NO_POSE))  # held exactly while the robot's pose was unknown
    assert len(link.answers) == N
    late = [a for a in reporter.alarms if a["kind"] == "late-limit"]
    assert len(late) == 1
    assert late[0]["t"] == pytest.approx((LATE_AT + 1 - NO_POSE) * DT)  # cell time of that cycle
    y = np.array([c[1] for _, c in link.answers[NO_POSE:]])
    assert np.mean(np.diff(y[-100:])) / DT == pytest.approx(SPEED, rel=0.05)


class PressAfterReply(ScriptedLink):
    """The recorded session, and one footswitch press sent right after the reply to packet ``at``.

    The press reaches the service's footswitch socket while that cycle is still running
    (after its reply, before the next packet): the next cycle takes it, if there is one.
    """

    def __init__(self, path, foot_address, at: int, **options) -> None:
        super().__init__(path, **options)
        self._foot, self._at, self._sender = foot_address, at, socket.socket(type=socket.SOCK_DGRAM)

    def reply(self, packet, correction):
        clamped = super().reply(packet, correction)
        self._answered()
        return clamped

    def hold(self, packet):
        super().hold(packet)
        self._answered()

    def _answered(self):
        if len(self.answers) == self._at:
            self._sender.sendto(encode_footswitch(7, "pedal"), self._foot)


@pytest.mark.parametrize(("at", "taken"), [(N // 2, 1), (N, 0)])
def test_the_service_counts_a_press_only_when_a_cycle_takes_it(tmp_path, at, taken):
    """A press after the last reply reaches no cycle: the summary must not count it.

    Truth: by construction, a press sent after the reply to packet ``N // 2`` is taken by
    the next cycle; one sent after the reply to the last packet by none (the old loop left
    it unread in the socket).
    """
    record_session(tmp_path / "robot.jsonl")
    config = parse_config(
        {"link": {"rsi_port": 0, "pose_port": 0, "footswitch_port": 0, "telemetry": False}},
        source="test",
    )
    with Service(config) as service:
        link = PressAfterReply(
            tmp_path / "robot.jsonl", service.addresses["footswitch"], at, on_end=service.stop
        )
        cycle = CellCycle(cell_settings(config))
        inputs = InputSockets(service.pose_sock, service.foot_sock)
        try:
            service._serve(link, cycle, inputs, CycleReporter(config.box, None), _Timing(N), None)
        finally:
            cycle.close()
    assert len(link.answers) == N
    assert cycle.counters.presses + cycle.counters.presses_waiting == taken
    _, footswitch = inputs.summary(0, 0, 0)
    assert footswitch["received"] == 1  # read either way: after the reply it was sent behind
    assert footswitch["presses"] == taken
