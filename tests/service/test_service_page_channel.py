"""The page's HOLD in a keyless cell, against a flooder on the footswitch port (real sockets).

Without a key every local process may send plain ``footswitch`` datagrams. Here another
process floods the footswitch port as fast as Python sends (fresh sockets, sources and
seqs), which keeps the port's 256-per-cycle budget spent every cycle. The page's HOLD goes
the GUI server's real way (:class:`teleweld.gui.FootswitchSender` with the service's page
channel), the cycles are the service's own calls (:class:`~teleweld.service.InputSockets`
draining before and after the reply, :class:`~teleweld.cell.CellCycle` in between), and
time is counted in cycles. The truths: the HOLD starts in the very next cycle; from then the
correction does not change by a µm although the flood's presses and a forged press from
another socket reach the cell; the page's own press releases it in the next cycle.
"""

from __future__ import annotations

import os
import shutil
import socket
import stat
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from teleweld.cell import CellCycle, CellSettings, CycleInput, CycleOutput
from teleweld.control import ControllerParams
from teleweld.extrapolation import ExtrapolationParams
from teleweld.gui import FootswitchSender, GuiConfig
from teleweld.service import InputSockets, PageInput
from teleweld.wire import (
    EventKind,
    PageChannelError,
    PageSender,
    bind_page_socket,
    encode_footswitch,
    receive_page,
)

DT = 0.004
START = (445.0, 0.0, 892.0, 180.0, 0.0, 180.0)

FLOODER = """
import json, socket, sys, time
port, seq, sent, sock = int(sys.argv[1]), time.time_ns() // 1000, 0, None
while True:
    if sent % 40 == 0:  # a fresh address every 40: never shunned as one flooding address
        if sock is not None:
            sock.close()
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    body = {"v": 1, "type": "footswitch", "seq": seq + sent, "source": f"s{sent % 7}"}
    try:
        sock.sendto(json.dumps(body).encode(), ("127.0.0.1", port))
    except OSError:
        pass
    sent += 1
"""


def hand(k: int) -> tuple[float, ...]:
    """A hand moving at 50 mm/s along y (closed form), so that a hold is visible."""
    return (150.0, 50.0 * k * DT, 0.0, 0.0, 15.0, 0.0)


class Loop:
    """The service's cycle, driven by the test: drain, cell, drain after the reply."""

    def __init__(self, inputs: InputSockets) -> None:
        params = ControllerParams(extrapolation=ExtrapolationParams(fit_window_s=2.0))
        self.cell = CellCycle(CellSettings(controller=params))
        self.inputs, self.k = inputs, 0
        self.cycle_input, self.out = CycleInput(), CycleOutput()
        self.holds: list[tuple[int, str]] = []  # (cycle, action) of every hold event
        self.corrections: list[np.ndarray] = []

    def step(self, n: int = 1, *, pace: bool = False) -> None:
        """``n`` cycles; ``pace``: each lasts 4 ms at the least, as the robot's (the flood
        then has a real cycle's time to fill the port; nothing is timed)."""
        for _ in range(n):
            if pace:
                time.sleep(DT)
            self.k += 1
            ci, t = self.cycle_input, self.k * DT
            ci.t, ci.robot_pose = t, START
            if self.k % 5 == 0:  # the camera's 50 Hz
                ci.add_frame(t, t, hand(self.k))
            self.inputs.drain_before_reply(ci, t)
            self.cell.update(ci, self.out)
            for event in self.out.events:
                if event.kind is EventKind.HOLD:
                    self.holds.append((self.k, event.details["action"]))
            self.corrections.append(self.out.correction.copy())
            self.inputs.drain_after_reply(t)


@pytest.fixture
def sockets(tmp_path):
    pose = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    foot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for s in (pose, foot):
        s.bind(("127.0.0.1", 0))
        s.setblocking(False)
    path = tmp_path / "run" / "page-test.sock"
    page = bind_page_socket(path)
    yield pose, foot, page, path
    for s in (pose, foot, page):
        s.close()


def test_the_pages_hold_latches_through_a_keyless_flood_and_only_the_page_releases_it(sockets):
    pose, foot, page, path = sockets
    # keyless; the buckets' clock is the cycles' (4 ms each), not the test's wall clock
    inputs = InputSockets(pose, foot, None, page_sock=page, clock=lambda: loop.k * DT)
    loop = Loop(inputs)
    loop.step(300)  # 1.2 s tracking the moving hand
    flooder = subprocess.Popen([sys.executable, "-c", FLOODER, str(foot.getsockname()[1])])
    sender = FootswitchSender("127.0.0.1", foot.getsockname()[1], page=path)
    try:
        deadline = time.monotonic() + 60.0
        while inputs.foot["budget_exhausted"] == 0:  # the flood is on: a cycle's budget spent
            loop.step()
            assert time.monotonic() < deadline, "the flooder never filled the port"
        time.sleep(0.5)  # a robot stall: the flood queues up unread meanwhile
        k_hold = loop.k
        assert sender.press("gui", "hold") is not None  # the page's HOLD, 3 copies
        assert sender.via_page == 3 and sender.sent == 3
        exhausted = inputs.foot["budget_exhausted"]
        loop.step()
        assert inputs.foot["budget_exhausted"] == exhausted + 1  # the HOLD's cycle: flooded
        loop.step(400, pace=True)  # 1.6 s more of flood, a cycle every 4 ms at the least
    finally:
        flooder.kill()
        flooder.wait()
    assert loop.holds[:2] == [(k_hold + 1, "start"), (loop.holds[1][0], "standstill")]
    # v = 50 mm/s, a = 1000 mm/s²: standstill within v/(aT) + 1 = 14 cycles of the start
    assert loop.holds[1][0] - k_hold <= 16
    released = loop.cell.controller.releases_refused
    assert released > 0  # the flood's own presses reached the cell and released nothing
    stood = loop.corrections[loop.holds[1][0] - 1]
    for correction in loop.corrections[loop.holds[1][0] :]:
        np.testing.assert_array_equal(correction, stood)
    # the port is quiet again: a forged press from another socket, even with the page's
    # source name, is taken (counted) and refused as a release
    received = -1
    while inputs.foot["received"] != received:  # what the flood left queued, read to the end
        received = inputs.foot["received"]
        loop.step()
    loop.step(250)  # 1 s: the keyless bucket the flood emptied is full again
    released = loop.cell.controller.releases_refused
    forger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    presses = inputs.foot["presses"]
    forger.sendto(encode_footswitch(1, "gui"), foot.getsockname())
    forger.close()
    loop.step(5)
    assert inputs.foot["presses"] == presses + 1
    assert loop.cell.controller.releases_refused == released + 1
    assert loop.cell.controller.held and loop.holds[-1][1] == "standstill"
    np.testing.assert_array_equal(loop.corrections[-1], stood)
    # the page's own press releases it, in the next cycle
    k_release = loop.k
    assert sender.press("gui") is not None and sender.via_page == 6
    loop.step(5)
    assert loop.holds[-1] == (k_release + 1, "release")
    assert not loop.cell.controller.held
    loop.cell.close()
    sender.close()


def test_without_the_channel_the_page_sends_to_the_footswitch_port_as_before(tmp_path):
    foot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    foot.bind(("127.0.0.1", 0))
    foot.settimeout(5.0)
    sender = FootswitchSender("127.0.0.1", foot.getsockname()[1], page=tmp_path / "none.sock")
    seq = sender.press("gui", "hold")
    data = [foot.recv(4096) for _ in range(3)]
    assert data == [encode_footswitch(seq, "gui", "hold")] * 3
    assert sender.via_page == 0 and sender.page.failed == 3
    sender.close()
    foot.close()


def test_a_plain_keyless_press_is_unauthenticated_and_a_page_press_is_authenticated(sockets):
    pose, foot, page, path = sockets
    inputs = InputSockets(pose, foot, None, page_sock=page)
    cycle_input = CycleInput()
    inputs.drain(cycle_input, 0.0)
    udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    udp.sendto(encode_footswitch(5, "pedal"), foot.getsockname())
    udp.close()
    own = PageSender(path)
    assert own.send(encode_footswitch(5, "gui", "hold"))
    assert own.send(encode_footswitch(5, "gui", "hold"))  # a repeat: taken once
    own.close()
    time.sleep(0.05)  # loopback delivery; what is counted is exact
    inputs.drain(cycle_input, 0.004)
    assert [(s, a) for s, _, a in cycle_input.presses] == [("pedal", False)]
    assert [(s, a) for s, _, a in cycle_input.holds] == [("gui", True)]
    _, summary = inputs.summary(0, 0, 0)
    assert summary["page"]["holds"] == 1 and summary["page"]["duplicates"] == 1


def test_the_channel_refuses_a_directory_others_can_enter(tmp_path):
    directory = tmp_path / "open"
    directory.mkdir(mode=0o755)
    directory.chmod(0o755)
    with pytest.raises(PageChannelError, match=r"has mode 755; it must be 700"):
        bind_page_socket(directory / "page.sock")
    (tmp_path / "priv").mkdir(mode=0o700)
    (tmp_path / "priv" / "page.sock").write_text("not a socket")
    with pytest.raises(PageChannelError, match=r"exists and is not a socket"):
        bind_page_socket(tmp_path / "priv" / "page.sock")


def test_the_socket_is_private_and_a_stale_one_is_replaced(sockets):
    _, _, page, path = sockets
    assert stat.S_IMODE(os.lstat(path).st_mode) == 0o600
    assert stat.S_IMODE(os.lstat(path.parent).st_mode) == 0o700
    page.close()  # an earlier run ended without removing its file: nobody is bound there
    again = bind_page_socket(path)  # the stale file is replaced, the new one answers
    sender = PageSender(path)
    assert sender.send(encode_footswitch(1, "gui"))
    time.sleep(0.05)  # loopback delivery
    assert receive_page(again) == (encode_footswitch(1, "gui"), os.geteuid())
    sender.close()
    again.close()


_AS_NOBODY = """
import os, socket, sys
os.setgid(65534); os.setuid(65534)
s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
try:
    s.sendto(b'{"v":1,"type":"footswitch","seq":9,"source":"gui"}', sys.argv[1])
    print("sent")
except OSError as exc:
    print(type(exc).__name__)
"""


@pytest.mark.skipif(os.geteuid() != 0, reason="needs root to send as another user")
def test_another_user_can_neither_reach_the_socket_nor_pass_as_the_page():
    base = Path(tempfile.mkdtemp(prefix="teleweld-page-"))
    base.chmod(0o755)  # everyone may enter the parent; the channel's own directory is 0700
    path = base / "run" / "page.sock"
    page = bind_page_socket(path)
    try:
        run = [sys.executable, "-c", _AS_NOBODY, str(path)]
        out = subprocess.run(run, capture_output=True, text=True, check=True).stdout.strip()
        assert out == "PermissionError"  # the directory's mode 0700 keeps user 65534 out
        # even with the directory and the socket opened to all, the kernel names the sender
        path.parent.chmod(0o755)
        path.chmod(0o666)
        out = subprocess.run(run, capture_output=True, text=True, check=True).stdout.strip()
        assert out == "sent"
        page_input = PageInput(page)
        cycle_input = CycleInput()
        time.sleep(0.05)  # loopback delivery
        assert page_input.take(cycle_input, 0.0, 0.0) == 0
        assert cycle_input.presses == [] and page_input.reasons == {"foreign-user": 1}
    finally:
        page.close()
        shutil.rmtree(base)


def _config(page_socket: str):
    from teleweld.service import LinkConfig, ServiceConfig

    link = LinkConfig(rsi_port=0, pose_port=0, footswitch_port=0, page_socket=page_socket)
    return ServiceConfig(link=link)


def test_the_service_binds_the_channel_named_by_its_bound_port_and_removes_it(monkeypatch):
    from teleweld.service import Service

    runtime = Path(tempfile.mkdtemp(prefix="teleweld-xdg-"))
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(runtime))
    try:
        service = Service(_config(""))
        port = service.addresses["footswitch"][1]
        assert service.page_path == runtime / "teleweld" / f"page-{port}.sock"
        assert stat.S_ISSOCK(os.lstat(service.page_path).st_mode)
        gui_side = GuiConfig(footswitch_port=port).page_path()  # the GUI's own derivation
        assert gui_side == service.page_path
        sender = PageSender(gui_side)
        assert sender.send(encode_footswitch(1, "gui", "hold"))
        sender.close()
        path = service.page_path
        service.close()
        assert not path.exists()
        off = Service(_config("off"))
        assert off.page_path is None and off.page_sock is None
        off.close()
    finally:
        shutil.rmtree(runtime)


def test_the_service_refuses_to_start_on_a_channel_directory_others_can_enter(tmp_path):
    from teleweld.service import Service

    (tmp_path / "open").mkdir()
    (tmp_path / "open").chmod(0o777)
    with pytest.raises(PageChannelError, match=r"open has mode 777; it must be 700"):
        Service(_config(str(tmp_path / "open" / "page.sock")))


def test_a_second_service_cannot_take_a_running_ones_channel_nor_remove_it(tmp_path):
    from teleweld.service import Service

    path = tmp_path / "run" / "page.sock"
    first = Service(_config(str(path)))
    try:
        with pytest.raises(PageChannelError, match=r"page.sock is in use by another running"):
            Service(_config(str(path)))  # other ports, the same page_socket
        sender = PageSender(path)  # the first service's page still reaches it
        assert sender.send(encode_footswitch(1, "gui", "hold"))
        time.sleep(0.05)  # loopback delivery
        assert receive_page(first.page_sock) == (
            encode_footswitch(1, "gui", "hold"),
            os.geteuid(),
        )
        # a socket put at the path by someone else is not the first service's to remove
        path.unlink()
        other = bind_page_socket(path)
        first.close()
        assert stat.S_ISSOCK(os.lstat(path).st_mode)
        assert sender.send(encode_footswitch(2, "gui", "hold"))
        time.sleep(0.05)
        assert receive_page(other) == (encode_footswitch(2, "gui", "hold"), os.geteuid())
        sender.close()
        other.close()
    finally:
        first.close()


def test_a_bad_page_socket_setting_is_named():
    from teleweld.service import LinkConfig

    with pytest.raises(ValueError, match=r"page_socket must be .* got 'relative/page.sock'"):
        LinkConfig(page_socket="relative/page.sock")
