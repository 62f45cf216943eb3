"""The footswitch's own limit: a person presses a few times a second, not 100.

The truth is the datagrams a real UDP socket receives: the page's sender cuts presses to
its documented 4/s (burst 3) and counts the rest, a hold is never cut, a double press
0.3 s apart arrives whole; the service's footswitch port has its own 50 datagrams/s
(burst 10) per source instead of the camera's 100/s (burst 20).
"""

from __future__ import annotations

import json
import socket

import pytest

from teleweld.cell import CycleInput
from teleweld.gui import GuiConfig
from teleweld.gui._hub import FootswitchSender
from teleweld.service import InputSockets
from teleweld.wire import encode_footswitch, seal_footswitch

KEY = bytes(range(32))


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def _receiver() -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.5)
    return sock


def _received(sock: socket.socket) -> list[dict]:
    found = []
    while True:
        try:
            found.append(json.loads(sock.recv(4096)))
        except TimeoutError:
            return found


def test_a_flood_of_presses_is_cut_at_the_page_to_the_burst_and_counted():
    sock, clock = _receiver(), Clock()
    sender = FootswitchSender(*sock.getsockname(), repeats=1, clock=clock)
    seqs = [sender.press() for _ in range(2000)]
    sent = [s for s in seqs if s is not None]
    assert len(sent) == 3 and sender.rate_limited == 1997
    assert [m["seq"] for m in _received(sock)] == sent  # only those reached the "service"
    clock.now += 0.25  # 4/s: one press back after 0.25 s
    assert sender.press() is not None and sender.press() is None
    assert sender.rate_limited == 1998
    sender.close()
    sock.close()


def test_a_double_press_0_3_s_apart_both_arrive():
    sock, clock = _receiver(), Clock()
    sender = FootswitchSender(*sock.getsockname(), repeats=1, clock=clock)
    first = sender.press()
    clock.now += 0.3
    second = sender.press()
    assert [m["seq"] for m in _received(sock)] == [first, second]
    assert sender.rate_limited == 0
    sender.close()
    sock.close()


def test_a_hold_is_never_cut():
    sock, clock = _receiver(), Clock()
    sender = FootswitchSender(*sock.getsockname(), repeats=1, clock=clock)
    for _ in range(10):
        sender.press()
    hold = sender.press(action="hold")
    assert hold is not None
    assert [m.get("action") for m in _received(sock)][-1] == "hold"
    sender.close()
    sock.close()


@pytest.mark.parametrize(("rate", "burst"), [(0.0, 3.0), (21.0, 3.0), (4.0, 0.5), (4.0, 11.0)])
def test_the_gui_refuses_a_footswitch_limit_out_of_range(rate, burst):
    with pytest.raises(ValueError, match="footswitch_rate_hz"):
        GuiConfig(footswitch_rate_hz=rate, footswitch_burst=burst)


def _inputs(clock: Clock, key=None) -> tuple[InputSockets, socket.socket, socket.socket]:
    pose, foot = _receiver(), _receiver()
    for sock in (pose, foot):
        sock.setblocking(False)
    return InputSockets(pose, foot, key, clock=clock), pose, foot


@pytest.mark.parametrize(
    ("key", "admitted"),
    [
        (KEY, 10),  # sealed: the source's own bucket, burst 10 (the camera's: 20)
        (None, 10),  # plain: all plain senders share 2 x 50/s, burst 100/10 = 10 (was 20)
    ],
)
def test_the_service_gives_the_footswitch_its_own_lower_limit(key, admitted):
    clock = Clock()
    inputs, pose, foot = _inputs(clock, key)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    inputs.drain(CycleInput(), 0.0)  # the first drain discards what queued before
    for seq in range(1, 201):  # 200 distinct presses from one source at one instant
        sender.sendto(seal_footswitch(key, seq, "pedal"), foot.getsockname())
    inputs.drain(CycleInput(), 0.004)
    assert inputs.foot["presses"] == admitted
    for sock in (sender, pose, foot):
        sock.close()


def test_a_double_press_with_its_repeats_reaches_the_service_as_two_presses():
    clock = Clock()
    inputs, pose, foot = _inputs(clock)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    cycle_input = CycleInput()
    inputs.drain(cycle_input, 0.0)
    for seq, dt in ((1, 0.0), (2, 0.3)):
        clock.now += dt
        for _ in range(3):  # the page's three copies
            sender.sendto(encode_footswitch(seq, "gui"), foot.getsockname())
        inputs.drain(cycle_input, clock.now)
    assert [source for source, _, _ in cycle_input.presses] == ["gui", "gui"]
    for sock in (sender, pose, foot):
        sock.close()


def test_a_flood_over_the_pages_websocket_is_cut_at_the_page_and_shown(fake_service):
    from fastapi.testclient import TestClient

    from teleweld.gui import create_app

    config = GuiConfig(
        http_port=0,
        telemetry_port=0,
        footswitch_port=fake_service.footswitch_port,
        pose_port=fake_service.pose_port,
        footswitch_repeats=1,
    )
    app = create_app(config)
    clock = Clock()
    app.state.footswitch._clock = clock  # a frozen clock: the page's burst is all that passes
    app.state.footswitch._bucket.last = clock.now
    with TestClient(app, base_url="http://127.0.0.1:8000") as client:
        client.headers["X-Teleweld-Token"] = app.state.page_token
        with client.websocket_connect("ws://127.0.0.1:8000/ws") as ws:
            ws.receive_json()
            for k in range(2000):
                ws.send_json({"type": "footswitch"})
                if k == 1000:
                    ws.send_json({"type": "hold"})  # amid the flood (handled in order)
            status = client.get("/api/status").json()
            while status["footswitch_rate_limited"] + status["footswitch_presses"] < 2000:
                status = client.get("/api/status").json()
    fake_service.footswitch_sock.settimeout(0.5)
    actions = []
    try:
        while True:
            actions.append(json.loads(fake_service.footswitch_sock.recv(4096)).get("action"))
    except TimeoutError:
        pass
    assert status["footswitch_presses"] == 3 and status["footswitch_rate_limited"] == 1997
    assert actions.count(None) == 3 and actions.count("hold") == 1  # the hold is never cut
